// Authoring a turn layer (docs/design.md §29) from a part selected in one view: the part's 3D box from
// the model's points seen inside the selection (and the selected pixels' surface points), its pivot,
// and the project layer that stores it. GL-free: the caller renders the selection and the depth image.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/field/turn_layer.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/model/model.h"
#include "anamorph/project/project.h"

namespace anamorph {
struct LayerRequest;  // anamorph/project/pipeline.h
}  // namespace anamorph

namespace anamorph {

struct TurnRequest {
  std::string name;                      // "" → "turn N"
  OrbitView view;                        // the layer's view (radians)
  OrbitParams camera;                    // its orbit camera (its target is the layer's target)
  ViewBasis basis;                       // B_k's widths (used when !always_on)
  std::optional<Eigen::Vector3d> pivot;  // none: the point of the part's box nearest the model's centroid
  std::optional<Eigen::Vector3d> axis;   // fixed axis (normalised here); none: yaw and pitch
  double gain_azimuth = 1.0, gain_elevation = 1.0;
  Eigen::Vector2d limit_azimuth_deg{-180.0, 180.0}, limit_elevation_deg{-90.0, 90.0};
  double falloff = 0.0;  // world units; 0: a quarter of the part's box's largest extent
  bool always_on = true;
  // On a skinned character (docs/design.md §30): the clip and time the layer is authored at ("" = the
  // rest pose) and its anchor joint ("" = the root), as LayerRequest's.
  std::string clip;
  double time = 0.0;
  std::string anchor;
};

// The part's points: the model's points (splat centres, mesh vertices) that project into the mask
// (> 127) at camera depths in depth_range, and the surface points of the mask's pixels (depth: the
// half-opacity depth image of the camera, NaN = background; may be empty).
std::vector<Eigen::Vector3d> part_points(const Model& seen, const Camera& camera, const Image& mask,
                                         const Eigen::Vector2d& depth_range, const std::vector<float>& depth);

// The turn layer of a part: its box in the camera's frame around `points` (≥ 1), falloff and pivot as
// requested (centroid: of `model_points`). Throws InputError naming the bad value (gain NaN, limits
// inverted, falloff ≤ 0, zero axis, no points).
TurnLayer make_turn(const TurnRequest& request, const Camera& camera,
                    const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& model_centroid);

// The project layer: a rig with the view and camera only (no mesh, no handles), the turn, and the
// request's pose and anchor.
ProjectLayer turn_project_layer(const TurnRequest& request, const TurnLayer& turn, size_t layer_count);

// The turn layer of the part `mask` (1 channel of the request's camera size; pixels > 127) of `seen`, the
// model as the new layer is authored on (layer_scene of anamorph/project/layer_part.h: on a character,
// posed at the request's clip and time): part_points at camera depths in `depth_range` with `depth` (the
// camera's half-opacity depth image, may be empty), the pivot from the centroid of seen's points,
// make_turn and turn_project_layer. `part_count`, when given, gets the number of part points. Throws
// InputError as make_turn does and when the selection holds no point of the model.
ProjectLayer author_turn_layer(const TurnRequest& request, const Model& seen, const Image& mask,
                               const Eigen::Vector2d& depth_range, const std::vector<float>& depth,
                               size_t layer_count, size_t* part_count = nullptr);

// Where a turn layer is authored, as layer_scene and the part selection take it (a LayerRequest with the
// request's view, camera, clip, time and anchor; the rest default).
LayerRequest turn_layer_place(const TurnRequest& request);

// "pivot p, box c ± h, falloff f, gains g, limits …": one line for the CLI and the studio.
std::string describe_turn(const TurnLayer& turn);

}  // namespace anamorph
