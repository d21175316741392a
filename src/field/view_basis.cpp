// View basis functions (see anamorph/field/view_basis.h).
#include "anamorph/field/view_basis.h"

#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

double basis_sigma_from_width_deg(double width_deg, const char* what) {
  if (!std::isfinite(width_deg) || !(width_deg > 0.0))
    throw InputError(std::string(what) + " must be a finite angle above 0 degrees, got " +
                     std::to_string(width_deg));
  const double w = deg_to_rad(width_deg);
  return 1.0 / (2.0 * w * w);
}

void validate_basis(const ViewBasis& b) {
  basis_sigma_from_width_deg(b.width_azimuth_deg, "view basis azimuth width");
  if (b.kind == BasisKind::kSeparable)
    basis_sigma_from_width_deg(b.width_polar_deg, "view basis polar width");
}

Eigen::Vector3d orbit_direction(const OrbitView& v) {
  const double ce = std::cos(v.polar);
  return {ce * std::sin(v.azimuth), std::sin(v.polar), ce * std::cos(v.azimuth)};
}

double view_angle(const OrbitView& a, const OrbitView& b) {
  const Eigen::Vector3d da = orbit_direction(a), db = orbit_direction(b);
  // atan2 of |a×b| and a·b is accurate for small and large angles alike.
  return std::atan2(da.cross(db).norm(), da.dot(db));
}

double basis_weight(const ViewBasis& b, const OrbitView& key, const OrbitView& v) {
  if (b.kind == BasisKind::kGeodesic) {
    const double s = basis_sigma_from_width_deg(b.width_azimuth_deg, "view basis width");
    const double a = view_angle(key, v);
    return std::exp(-s * a * a);
  }
  const double s1 = basis_sigma_from_width_deg(b.width_azimuth_deg, "view basis azimuth width");
  const double s2 = basis_sigma_from_width_deg(b.width_polar_deg, "view basis polar width");
  const double dt = wrap_angle(v.azimuth - key.azimuth);
  const double de = wrap_angle(v.polar - key.polar);
  return std::exp(-s1 * dt * dt - s2 * de * de);
}

}  // namespace anamorph
