// One layer of a view-dependent deformation field: a 2D warp authored from one camera, lifted to 3D
// and faded in and out by a basis function of the current view (paper §3.1–3.2).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>

#include "anamorph/core/camera.h"
#include "anamorph/core/warp2d.h"
#include "anamorph/field/lift.h"
#include "anamorph/field/turn_layer.h"
#include "anamorph/field/view_basis.h"

namespace anamorph {

struct FieldLayer {
  std::string name;
  bool enabled = true;                 // a disabled layer is skipped (weight 0)
  std::shared_ptr<const Warp2D> warp;  // φ_k in the pixels of `camera`; never null in a field
  Camera camera;                       // the camera the layer was authored from
  OrbitView view;                      // its orbit view v_k, radians (the basis is centred here)
  ViewBasis basis;                     // widths in degrees
  LayerDepth depth;                    // where along the camera's z the layer acts
  // The orbit target of `camera`, world: B_k measures the viewing camera's direction about this point
  // (anamorph/field/field_view.h). None: B_k takes the field view's orbit view as given.
  std::optional<Eigen::Vector3d> target = std::nullopt;
  // A turn layer (anamorph/field/turn_layer.h, docs/design.md §29): the part turns toward the camera;
  // `warp` and `depth` are then unused (the warp is kept non-null, the identity), `camera`, `view`,
  // `basis` and `target` keep their meaning.
  std::optional<TurnLayer> turn = std::nullopt;
};

// Throws InputError naming the layer and the problem: null warp, camera with non-positive or
// non-finite intrinsics or a non-rotation R, non-finite view or target, bad basis widths or depth settings.
void validate_layer(const FieldLayer& layer);

}  // namespace anamorph
