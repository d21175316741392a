// Automatic VDG identity views (see anamorph/field/vdg_identity_views.h).
#include "anamorph/field/vdg_identity_views.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

// A key view's ellipse: its direction, the tangent frame (east = growing azimuth, north = growing
// elevation) and the two radii in radians.
struct Ellipse {
  Eigen::Vector3d d, east, north;
  double r_east, r_north;
};

Ellipse ellipse_of(const OrbitView& key, const ViewBasis& basis) {
  validate_basis(basis);
  const double wt = basis.width_azimuth_deg;
  const double wp = basis.kind == BasisKind::kGeodesic ? wt : basis.width_polar_deg;
  const double cap = deg_to_rad(kVdgMaxRingDeg);
  Ellipse e;
  const double st = std::sin(key.azimuth), ct = std::cos(key.azimuth);
  const double sp = std::sin(key.polar), cp = std::cos(key.polar);
  e.d = orbit_direction(key);
  e.east = Eigen::Vector3d(ct, 0.0, -st);
  e.north = Eigen::Vector3d(-sp * st, cp, -sp * ct);
  e.r_east = std::min(deg_to_rad(kVdgFadeWidths * wt), cap);
  e.r_north = std::min(deg_to_rad(kVdgFadeWidths * wp), cap);
  return e;
}

// (geodesic offset / ellipse radius)² of u from the key: < 1 strictly inside the ellipse.
double ellipse_radius2(const Ellipse& e, const Eigen::Vector3d& u) {
  const double s = std::atan2(e.d.cross(u).norm(), e.d.dot(u));
  if (s < 1e-12) return 0.0;
  const Eigen::Vector3d t = (u - u.dot(e.d) * e.d).normalized();
  const double x = s * t.dot(e.east) / e.r_east, y = s * t.dot(e.north) / e.r_north;
  return x * x + y * y;
}

}  // namespace

std::vector<OrbitView> vdg_auto_identity_views(const std::vector<OrbitView>& keys,
                                               const std::vector<ViewBasis>& bases) {
  if (keys.size() != bases.size())
    throw InputError("VDG identity views: " + std::to_string(keys.size()) + " key views but " +
                     std::to_string(bases.size()) + " bases");
  std::vector<Ellipse> ellipses;
  for (size_t i = 0; i < keys.size(); ++i) {
    if (!std::isfinite(keys[i].azimuth) || !std::isfinite(keys[i].polar))
      throw InputError("VDG identity views: key view " + std::to_string(i) + " has non-finite angles");
    ellipses.push_back(ellipse_of(keys[i], bases[i]));
  }
  std::vector<OrbitView> out;
  for (size_t i = 0; i < ellipses.size(); ++i) {
    const Ellipse& e = ellipses[i];
    for (int j = 0; j < kVdgRingViews; ++j) {
      const double phi = 2.0 * std::numbers::pi * j / kVdgRingViews;
      const double x = e.r_east * std::cos(phi), y = e.r_north * std::sin(phi);
      const double s = std::hypot(x, y);
      const Eigen::Vector3d u = std::cos(s) * e.d + std::sin(s) * (x * e.east + y * e.north) / s;
      bool inside_other = false;
      for (size_t k = 0; k < ellipses.size() && !inside_other; ++k)
        inside_other = k != i && ellipse_radius2(ellipses[k], u) < 1.0 - 1e-9;
      if (inside_other) continue;
      out.push_back({std::atan2(u.x(), u.z()), std::asin(std::clamp(u.y(), -1.0, 1.0))});
    }
  }
  return out;
}

}  // namespace anamorph
