// A 2D rig: the quality mesh of a model's silhouette seen from one view, its handles with their
// transforms, and the bounded biharmonic weights that blend them (linear blend skinning).
//
// Units: positions and translations in px (image coordinates of the rig's view, x right, y down,
// pixel centres at +0.5), rotations in radians (positive turns +x towards +y, i.e. clockwise on screen),
// the view (azimuth, polar) in radians as in anamorph/core/camera.h.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/rig/bbw.h"
#include "anamorph/rig/region.h"
#include "anamorph/rig/silhouette.h"
#include "anamorph/rig/triangulate.h"

namespace anamorph {

// Handle j: T_j(x) = R(θ_j)(x − c_j) + c_j + t_j.
struct RigHandle {
  Eigen::Vector2d rest = Eigen::Vector2d::Zero();         // c_j, px (= the position of its vertex)
  int vertex = -1;                                        // index into Rig::mesh.vertices
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();  // t_j, px
  double rotation = 0.0;                                  // θ_j, radians
};

struct RigOptions {
  SilhouetteOptions silhouette;
  MeshOptions mesh;
  BbwOptions bbw;
  RegionRequest region;  // restrict the rig to a region of the view (empty: the whole silhouette)
};

struct Rig {
  OrbitView view;            // the view the rig was built for (radians)
  OrbitParams camera;        // orbit camera parameters; camera.width × camera.height is the mask size, px
  Silhouette silhouette;     // simplified outlines (kept so handles can be added later)
  MeshOptions mesh_options;  // options the mesh was built with (reused when handles are added)
  RigMesh mesh;
  std::vector<RigHandle> handles;
  // #V × #H, rows sum to 1 (0 columns when there are no handles). A rig cut to a region
  // (silhouette.region) has one more, implicit handle, the identity, fixed on the region's border:
  // its weight 1 − Σ_j w_vj is left out, so rows sum to ≤ 1 and are 0 on the border.
  Eigen::MatrixXd weights;
};

// Builds a rig from a coverage mask (1 channel, 0..255, camera.width × camera.height) and the handle
// points (px; inserted as vertices, see triangulate_silhouette; the handles start with identity
// transforms). With options.region, the region is resolved on this mask (resolve_region) and the rig
// is cut to it (triangulate_silhouette); handle points must then lie inside it, off its border.
// Throws InputError (see extract_silhouette, resolve_region, triangulate_silhouette, BbwSolver) and
// when the mask size differs from the camera's image size.
Rig build_rig(const Image& mask, const OrbitView& view, const OrbitParams& camera,
              const std::vector<Eigen::Vector2d>& handle_points, const RigOptions& options = {});

// Adds handles at the given points: re-triangulates with every handle (old and new) inserted, re-solves
// the weights (seeded coarse-to-fine, see solve_weights), keeps the old handles' transforms (a handle
// that was snapped to a vertex is snapped again to the new mesh's nearest vertex, so its rest position
// may shift by a fraction of a triangle). Returns the indices of the new handles in rig.handles.
// Throws InputError for a point within 0.5 px of an existing handle or outside the image.
std::vector<int> add_handles(Rig& rig, const std::vector<Eigen::Vector2d>& points,
                             const BbwOptions& bbw = {});

// Recomputes the weights for the current mesh and handles (#H ≥ 1; with no handles: #V × 0). Meshes
// above 800 vertices seed the active sets from the weights of 4× coarser meshes of the same silhouette
// (recursively), so far fewer active-set iterations are needed (docs/performance.md); the optimum is
// the same.
void solve_weights(Rig& rig, const BbwOptions& bbw = {});

// T_j(x) for handle h.
Eigen::Vector2d handle_transform(const RigHandle& h, const Eigen::Vector2d& x);

// Deformed vertex positions x'_v = Σ_j w_vj T_j(x_v) (+ (1 − Σ_j w_vj) x_v for a rig cut to a region),
// #V × 2 px (the rest positions when there are no handles).
Eigen::MatrixX2d deformed_vertices(const Rig& rig);

// Rig triangles whose deformed Jacobian has det ≤ 0 (folded over or collapsed), indices into
// rig.mesh.triangles.
std::vector<int> folded_triangles(const Rig& rig);

// Checks the rig's internal consistency (sizes, indices, finiteness); throws FormatError naming `what`.
void validate_rig(const Rig& rig, const std::string& what);

}  // namespace anamorph
