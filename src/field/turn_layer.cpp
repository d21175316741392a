// Turn layers: validation, drive angles, falloff and the double-precision map (anamorph/field/turn_layer.h,
// docs/design.md §29).
#include "anamorph/field/turn_layer.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

#include "anamorph/core/error.h"
#include "field/turn_kernel.h"

namespace anamorph {

namespace {

// [a]×, in double for the reference and in float for the kernel.
template <class S>
Eigen::Matrix<S, 3, 3> skew(const Eigen::Matrix<S, 3, 1>& a) {
  Eigen::Matrix<S, 3, 3> k;
  k << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return k;
}

// Rot(a, φ) − I by Rodrigues: exactly zero at φ = 0.
template <class S>
Eigen::Matrix<S, 3, 3> rot_minus_identity(const Eigen::Matrix<S, 3, 1>& a, std::type_identity_t<S> phi) {
  const Eigen::Matrix<S, 3, 3> k = skew(a);
  return std::sin(phi) * k + (S(1) - std::cos(phi)) * (k * k);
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

// --------------------------------------------------------------------------------- the float kernel
namespace detail {

TurnKernel make_turn_kernel(const TurnLayer& t, const OrbitView& layer_view, double blend,
                            const OrbitView& seen) {
  TurnKernel k;
  k.blend = static_cast<float>(blend);
  k.box_frame = t.box_frame.cast<float>();
  k.box_centre = t.box_centre.cast<float>();
  k.box_half = t.box_half.cast<float>();
  k.pivot = t.pivot.cast<float>();
  k.falloff2 = static_cast<float>(t.falloff * t.falloff);
  k.inv_falloff = static_cast<float>(1.0 / t.falloff);
  const Eigen::Vector2d ang = turn_angles(t, layer_view, seen);
  k.fixed_axis = t.axis.has_value();
  if (k.fixed_axis) {
    k.alpha = static_cast<float>(ang[0] + ang[1]);
    k.axis_a = t.axis->cast<float>();
    k.in_rmi = rot_minus_identity(k.axis_a, k.blend * k.alpha);
  } else {
    k.alpha = static_cast<float>(ang[0]);
    k.beta = static_cast<float>(ang[1]);
    k.axis_a = Eigen::Vector3f(0, 1, 0);
    k.axis_b = Eigen::Vector3d(-std::cos(layer_view.azimuth), 0, std::sin(layer_view.azimuth)).cast<float>();
    const Eigen::Matrix3f ry = rot_minus_identity(k.axis_a, k.blend * k.alpha);
    const Eigen::Matrix3f rp = rot_minus_identity(k.axis_b, k.blend * k.beta);
    k.in_rmi = ry + rp + ry * rp;
  }
  return k;
}

// A turn layer on a block (design §29), point by point: T(x) = x + (R(σ) − I)(x − p), J ← DT·J. Points
// beyond the falloff (s = 0) are left as they are, bit for bit; inside the box R(σ) = R(w) is the
// kernel's; only the shell between needs its own sines.
void run_turn_kernel(const TurnKernel& k, size_t n, size_t b, bool jac, float* px, float* J) {
  const Eigen::Matrix3f I = Eigen::Matrix3f::Identity();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f x(px[i], px[b + i], px[2 * b + i]);
    const Eigen::Vector3f q = k.box_frame * (x - k.box_centre);
    const Eigen::Vector3f e = (q.cwiseAbs() - k.box_half).cwiseMax(0.f);
    const float d2 = e.squaredNorm();
    if (d2 >= k.falloff2) continue;  // s = 0: T = identity, DT = I
    Eigen::Matrix3f rmi, dt = I;
    if (d2 == 0.f) {
      rmi = k.in_rmi;
      dt = I + rmi;  // ∇s = 0 inside the box
    } else {
      const float t = std::sqrt(d2) * k.inv_falloff;
      const float sig = k.blend * (1.f - t * t * (3.f - 2.f * t));
      Eigen::Matrix3f dr;
      if (k.fixed_axis) {
        rmi = rot_minus_identity(k.axis_a, sig * k.alpha);
        dr = k.alpha * skew(k.axis_a) * (I + rmi);
      } else {
        const Eigen::Matrix3f ry = rot_minus_identity(k.axis_a, sig * k.alpha);
        const Eigen::Matrix3f rp = rot_minus_identity(k.axis_b, sig * k.beta);
        rmi = ry + rp + ry * rp;
        dr = k.alpha * skew(k.axis_a) * (I + rmi) + k.beta * (I + ry) * skew(k.axis_b) * (I + rp);
      }
      if (jac) {
        Eigen::Vector3f g;
        const float c = -6.f * (1.f - t) * k.inv_falloff * k.inv_falloff;
        for (int a = 0; a < 3; ++a) g[a] = c * (q[a] < 0 ? -e[a] : e[a]);
        const Eigen::Vector3f grad = k.blend * (k.box_frame.transpose() * g);
        dt = I + rmi + (dr * (x - k.pivot)) * grad.transpose();
      }
    }
    const Eigen::Vector3f y = x + rmi * (x - k.pivot);
    px[i] = y.x();
    px[b + i] = y.y();
    px[2 * b + i] = y.z();
    if (jac) {
      Eigen::Matrix3f jo;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) jo(r, c) = J[(3 * r + c) * b + i];
      const Eigen::Matrix3f jn = dt * jo;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) J[(3 * r + c) * b + i] = jn(r, c);
    }
  }
}

}  // namespace detail

}  // namespace anamorph
