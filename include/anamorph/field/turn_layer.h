// Turn layers (docs/design.md §29): a selected part of the model turns rigidly about a pivot toward the
// viewing camera, by angles driven by the camera's azimuth and elevation relative to the layer's view,
// blended into the rest of the model by a smooth 3D falloff around the part.
//
// With v_k = (θ_k, η_k) the layer's orbit view and v = (θ, η) the viewing camera's direction about the
// layer's target (FieldView::about), the drive angles are
//   α = clamp(gain_azimuth · wrap(θ − θ_k), min_azimuth, max_azimuth)     (wrap to (−π, π])
//   β = clamp(gain_elevation · (η − η_k), min_elevation, max_elevation).
// The part's falloff s(x) ∈ [0, 1] is 1 inside a box (centre c, rotation F world → box, half extents h)
// and falls to 0 over a distance `falloff` outside it:
//   q = F(x − c), e_i = max(|q_i| − h_i, 0), t = min(|e| / falloff, 1), s = 1 − t²(3 − 2t).
// With σ = w·s(x) (w = 1 for an always-on layer, B_k(v) otherwise) the layer maps
//   T(x) = x + (R(σ) − I)(x − p),    p = pivot,
//   R(σ) = Rot(Y, σα)·Rot(a_p, σβ),   a_p = (−cos θ_k, 0, sin θ_k) (minus the layer camera's right axis),
//   or, with a fixed axis a:  R(σ) = Rot(a, σ(α + β)).
// Rot(a, φ) − I = sin φ·[a]× + (1 − cos φ)·[a]×² (Rodrigues), so T is exactly x where s = 0.
// Gain 1 and no limit turn the part's direction d_k = orbit_direction(v_k) onto orbit_direction(v).
// Its Jacobian is exact: DT = R(σ) + (dR/dσ)(x − p)·(w ∇s)ᵀ, with
//   dR/dσ = α[Y]×·R(σ) + β·Rot(Y, σα)[a_p]×Rot(a_p, σβ)   (fixed axis: (α + β)[a]×·R(σ)),
//   ∇s = Fᵀ g, g_i = −6(1 − t)·sign(q_i)·e_i / falloff²  (0 where t ≥ 1).
// In the stack a turn layer composes as D_k = T(D_{k−1}), J_k = DT(D_{k−1})·J_{k−1}: its weight turns
// the angle, not the displacement. Composition mode only.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "anamorph/core/camera.h"

namespace anamorph {

struct TurnLayer {
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();  // world
  std::optional<Eigen::Vector3d> axis;              // unit, world; none: yaw about +Y, pitch about a_p
  double gain_azimuth = 1.0, gain_elevation = 1.0;  // finite
  // Limits of α and β, radians (min ≤ max; finite).
  double min_azimuth = -3.141592653589793, max_azimuth = 3.141592653589793;
  double min_elevation = -1.5707963267948966, max_elevation = 1.5707963267948966;
  // The part's box: centre (world), rotation world → box (rows: the box axes), half extents (≥ 0).
  Eigen::Vector3d box_centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d box_frame = Eigen::Matrix3d::Identity();
  Eigen::Vector3d box_half = Eigen::Vector3d::Zero();
  double falloff = 0.1;   // world units, > 0
  bool always_on = true;  // w = 1; false: w = B_k(v)
};

// Throws InputError (prefixed by `who`) for non-finite values, inverted limits, a zero or non-finite
// axis, a frame that is not a rotation, negative half extents, a falloff ≤ 0.
void validate_turn(const TurnLayer& turn, const std::string& who = "turn layer: ");

// The drive angles (α, β) of a layer at orbit view v_k when seen from v (both about the layer's target).
Eigen::Vector2d turn_angles(const TurnLayer& turn, const OrbitView& layer_view, const OrbitView& v);

// s(x) and, when grad is given, ∇s (world).
double turn_falloff(const TurnLayer& turn, const Eigen::Vector3d& x, Eigen::Vector3d* grad = nullptr);

// T(x) for drive angles `angles` and weight w (double-precision reference); jac (3×3) may be null.
Eigen::Vector3d turn_map(const TurnLayer& turn, const OrbitView& layer_view, const Eigen::Vector2d& angles,
                         double w, const Eigen::Vector3d& x, Eigen::Matrix3d* jac = nullptr);

}  // namespace anamorph
