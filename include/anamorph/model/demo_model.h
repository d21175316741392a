// The bundled demo model, made in code (no download): "Bun", a cartoon bunny built from smooth closed
// primitives — head, two tall ears with pink insides, a muzzle with a glossy nose, eyes, a cream
// belly, arms, legs and a round tail — each part its own colour. The same object comes as a triangle
// mesh (vertex colours) or as Gaussian splats sampled on its visible outer surface, with
// view-dependent colour (a gloss highlight on nose and eyes, a soft rim on the fur) in SH degree 1–3.
//
// Frame: Y up, the bunny faces +Z (the project's "front"), centred at the origin (bounding-box
// centre), 2 units tall (feet at y = −1, ear tips at y = +1). "Left"/"right" are the bunny's own:
// its left side is +X.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "anamorph/model/mesh.h"
#include "anamorph/model/model.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

struct DemoOptions {
  int mesh_resolution = 48;     // segments around each part (rings: half as many); 8..1024
  size_t splat_count = 300000;  // exact number of Gaussians in make_demo_splats; 1..50,000,000
  int sh_degree = 3;            // SH degree of the splats, 0..3 (0: no view-dependent colour)
  uint64_t seed = 1;            // same seed, same splats (bit for bit, any thread count)
};

// One closed, consistently oriented (counter-clockwise seen from outside) triangle mesh per part,
// named ("head", "left_ear", "nose", ...), with per-vertex RGBA colours and unit normals.
// Throws InputError for options out of range.
std::vector<TriMesh> make_demo_parts(const DemoOptions& options = {});

// All parts in one TriMesh (parts are vertex-disjoint, so each stays closed).
TriMesh make_demo_mesh(const DemoOptions& options = {});

// Gaussians on the visible outer surface of the same parts (samples inside another part are
// dropped): flat discs tangent to the surface (two axes ≈ the sample spacing, the normal axis 5 % of
// it), opacity 0.95, f_dc from the part colour ((c − 0.5)/SH_C0), view-dependent SH up to
// options.sh_degree. Parallel (TBB), deterministic from the seed.
SplatCloud make_demo_splats(const DemoOptions& options = {});

// The demo as a Model: splats when `splats` is set, else the mesh. source_path is "".
Model make_demo_model(bool splats, const DemoOptions& options = {});

// Named points on the demo's surface, for placing handles in demo edits: "nose_tip", "left_ear_tip",
// "right_ear_tip", "left_hand", "right_hand", "left_foot", "right_foot", "tail", "head_top",
// "chin", "belly", "left_eye", "right_eye". Positions in the frame above; normal is the outward unit
// surface normal there. They do not depend on DemoOptions.
struct FeaturePoint {
  std::string name;
  Eigen::Vector3f position;
  Eigen::Vector3f normal;
};
std::vector<FeaturePoint> demo_feature_points();
// One of the above by name; throws InputError naming the unknown point and listing the known ones.
FeaturePoint demo_feature_point(std::string_view name);

}  // namespace anamorph
