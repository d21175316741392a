// The view a field is evaluated at (see anamorph/field/field_view.h).
#include "anamorph/field/field_view.h"

#include <algorithm>
#include <cmath>

#include "anamorph/field/view_basis.h"

namespace anamorph {

FieldView::FieldView(const OrbitView& v, const OrbitParams& params)
    : view(v), eye(params.target + params.radius * orbit_direction(v)) {}

OrbitView FieldView::about(const std::optional<Eigen::Vector3d>& target) const {
  if (!eye || !target) return view;
  const Eigen::Vector3d d = *eye - *target;
  const double n = d.norm();
  if (!(n > 1e-12 * std::max(1.0, eye->norm()))) return view;
  // On the orbit view's own ray (to round-off): the orbit view exactly.
  if ((d / n - orbit_direction(view)).norm() < 1e-9) return view;
  return orbit_view_of(d);
}

OrbitView orbit_view_of(const Eigen::Vector3d& d) {
  const Eigen::Vector3d u = d.normalized();
  const double horizontal = std::hypot(u.x(), u.z());
  return {wrap_angle(horizontal > 0 ? std::atan2(u.x(), u.z()) : 0.0), std::atan2(u.y(), horizontal)};
}

}  // namespace anamorph
