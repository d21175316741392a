// Turn layers: validation, drive angles, falloff and the double-precision map (anamorph/field/turn_layer.h,
// docs/design.md §29).
#include "anamorph/field/turn_layer.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d k;
  k << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return k;
}

// Rot(a, φ) − I by Rodrigues: exactly zero at φ = 0.
Eigen::Matrix3d rot_minus_identity(const Eigen::Vector3d& a, double phi) {
  const Eigen::Matrix3d k = skew(a);
  return std::sin(phi) * k + (1.0 - std::cos(phi)) * (k * k);
}

}  // namespace

void validate_turn(const TurnLayer& t, const std::string& who) {
  if (!t.pivot.allFinite()) throw InputError(who + "the pivot must be finite");
  if (t.axis && (!t.axis->allFinite() || std::abs(t.axis->norm() - 1.0) > 1e-6))
    throw InputError(who + "the axis must be a finite unit vector");
  if (!std::isfinite(t.gain_azimuth) || !std::isfinite(t.gain_elevation))
    throw InputError(who + "the gains must be finite numbers");
  if (!std::isfinite(t.min_azimuth) || !std::isfinite(t.max_azimuth) || t.min_azimuth > t.max_azimuth)
    throw InputError(who + "the azimuth limits must be finite with min <= max");
  if (!std::isfinite(t.min_elevation) || !std::isfinite(t.max_elevation) || t.min_elevation > t.max_elevation)
    throw InputError(who + "the elevation limits must be finite with min <= max");
  if (!t.box_centre.allFinite() || !t.box_frame.allFinite() || !t.box_half.allFinite())
    throw InputError(who + "the part's box must be finite");
  if ((t.box_frame.transpose() * t.box_frame - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      t.box_frame.determinant() < 0)
    throw InputError(who + "the part's box frame must be a rotation matrix");
  if ((t.box_half.array() < 0).any()) throw InputError(who + "the part's box half extents must be >= 0");
  if (!(t.falloff > 0) || !std::isfinite(t.falloff))
    throw InputError(who + "the falloff must be a positive number, got " + std::to_string(t.falloff));
}

Eigen::Vector2d turn_angles(const TurnLayer& t, const OrbitView& k, const OrbitView& v) {
  const double a =
      std::clamp(t.gain_azimuth * wrap_angle(v.azimuth - k.azimuth), t.min_azimuth, t.max_azimuth);
  const double b = std::clamp(t.gain_elevation * (v.polar - k.polar), t.min_elevation, t.max_elevation);
  return {a, b};
}

double turn_falloff(const TurnLayer& t, const Eigen::Vector3d& x, Eigen::Vector3d* grad) {
  const Eigen::Vector3d q = t.box_frame * (x - t.box_centre);
  Eigen::Vector3d e;
  for (int i = 0; i < 3; ++i) e[i] = std::max(std::abs(q[i]) - t.box_half[i], 0.0);
  const double tt = std::min(e.norm() / t.falloff, 1.0);
  if (grad) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    if (tt < 1.0)
      for (int i = 0; i < 3; ++i)
        g[i] = -6.0 * (1.0 - tt) * (q[i] < 0 ? -e[i] : e[i]) / (t.falloff * t.falloff);
    *grad = t.box_frame.transpose() * g;
  }
  return 1.0 - tt * tt * (3.0 - 2.0 * tt);
}

Eigen::Vector3d turn_map(const TurnLayer& t, const OrbitView& k, const Eigen::Vector2d& ang, double w,
                         const Eigen::Vector3d& x, Eigen::Matrix3d* jac) {
  Eigen::Vector3d grad;
  const double s = turn_falloff(t, x, jac ? &grad : nullptr);
  const double sigma = w * s;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d rmi, dr;
  if (t.axis) {
    const double phi = ang[0] + ang[1];
    rmi = rot_minus_identity(*t.axis, sigma * phi);
    if (jac) dr = phi * skew(*t.axis) * (I + rmi);
  } else {
    const Eigen::Vector3d y(0, 1, 0), ap(-std::cos(k.azimuth), 0, std::sin(k.azimuth));
    const Eigen::Matrix3d ry = rot_minus_identity(y, sigma * ang[0]);
    const Eigen::Matrix3d rp = rot_minus_identity(ap, sigma * ang[1]);
    rmi = ry + rp + ry * rp;
    if (jac) dr = ang[0] * skew(y) * (I + rmi) + ang[1] * (I + ry) * skew(ap) * (I + rp);
  }
  const Eigen::Vector3d r = x - t.pivot;
  if (jac) *jac = I + rmi + (dr * r) * (w * grad).transpose();
  return x + rmi * r;
}

}  // namespace anamorph
