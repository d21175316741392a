// View-dependent basis functions B_k(v): how strongly a layer authored at key view v_k acts when the
// model is seen from view v (paper Eq. 8, corrected in docs/design.md §3).
//  - Separable (the paper): B(v) = exp(−σ1·Δθ² − σ2·Δη²), Δ wrapped periodically to [−π, π].
//  - Geodesic: B(v) = exp(−σ·angle(v, v_k)²), angle between the two orbit directions; free of the
//    azimuth singularity at the poles.
// The user sets angular widths in DEGREES ("how far from its view an edit still acts"):
// σ = 1/(2·w²) with w in radians, so B = exp(−½) ≈ 0.61 one width away.
#pragma once

#include <Eigen/Core>

#include "anamorph/core/camera.h"

namespace anamorph {

enum class BasisKind { kSeparable, kGeodesic };

struct ViewBasis {
  BasisKind kind = BasisKind::kSeparable;
  double width_azimuth_deg = 15.0;  // w_θ, degrees, > 0 (the geodesic basis uses this width)
  double width_polar_deg = 15.0;    // w_η, degrees, > 0 (separable basis only)
};

// σ = 1/(2 w²), w in radians, from a width in degrees. Throws InputError for w ≤ 0, NaN or ∞;
// `what` names the width in the message.
double basis_sigma_from_width_deg(double width_deg, const char* what = "basis width");

// Throws InputError if the widths are not finite and positive.
void validate_basis(const ViewBasis& basis);

// B_k(v) ∈ (0, 1], 1 at v = key. Validates the basis.
double basis_weight(const ViewBasis& basis, const OrbitView& key, const OrbitView& v);

// Unit vector from the orbit target towards the eye for view v (camera.h conventions):
// (cos η·sin θ, sin η, cos η·cos θ).
Eigen::Vector3d orbit_direction(const OrbitView& v);

// Angle in radians between the orbit directions of two views, in [0, π].
double view_angle(const OrbitView& a, const OrbitView& b);

}  // namespace anamorph
