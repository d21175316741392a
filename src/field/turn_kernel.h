// The float kernel of a turn layer (docs/design.md §29) for DeformationField's block evaluation: its
// data, made once per evaluation, and its pass over a block of points. Internal to the field module (it
// lives under src/); the double reference is turn_map (anamorph/field/turn_layer.h).
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "anamorph/core/camera.h"
#include "anamorph/field/turn_layer.h"

namespace anamorph::detail {

// A turn layer's box, pivot, drive angles (α, β; σ multiplies them per point), axes, and R(w) − I, the
// rotation inside the box.
struct TurnKernel {
  Eigen::Matrix3f box_frame, in_rmi;
  Eigen::Vector3f box_centre, box_half, pivot, axis_a, axis_b;
  float blend = 0, falloff2 = 1, inv_falloff = 1, alpha = 0, beta = 0;
  bool fixed_axis = false;
};

// The kernel of `turn` (layer view `layer_view`) at weight `blend`, seen from `seen` (the view about the
// layer's target).
TurnKernel make_turn_kernel(const TurnLayer& turn, const OrbitView& layer_view, double blend,
                            const OrbitView& seen);

// The layer on a block of n points, SoA with stride b: px holds x, y, z (b each), J the 9 Jacobian
// entries row-major (b each; read and written only when jac).
void run_turn_kernel(const TurnKernel& k, size_t n, size_t b, bool jac, float* px, float* J);

}  // namespace anamorph::detail
