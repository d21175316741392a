// Closed-form 2D warps (see anamorph/field/analytic_warps.h).
#include "anamorph/field/analytic_warps.h"

#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

double checked_inv_r2(double r, const char* what) {
  if (!std::isfinite(r) || !(r > 0.0))
    throw InputError(std::string(what) + ": radius must be finite and > 0 px, got " + std::to_string(r));
  return 1.0 / (r * r);
}

void check_finite(bool ok, const char* what) {
  if (!ok) throw InputError(std::string(what) + ": parameters must be finite");
}

inline void store(double* out, double* jac, size_t i, double ux, double uy, double j00, double j01,
                  double j10, double j11) {
  out[2 * i] = ux;
  out[2 * i + 1] = uy;
  if (jac) {
    jac[4 * i] = j00;
    jac[4 * i + 1] = j01;
    jac[4 * i + 2] = j10;
    jac[4 * i + 3] = j11;
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------- affine
AffineWarp::AffineWarp(const Eigen::Matrix2d& a, const Eigen::Vector2d& b) : a_(a), b_(b) {
  check_finite(a.allFinite() && b.allFinite(), "affine warp");
}

Eigen::Vector2d AffineWarp::map(const Eigen::Vector2d& q, Eigen::Matrix2d* j) const {
  if (j) *j = a_;
  return a_ * q + b_;
}

void AffineWarp::map_batch(const double* q, size_t n, double* out, double* jac) const {
  const double a00 = a_(0, 0), a01 = a_(0, 1), a10 = a_(1, 0), a11 = a_(1, 1), b0 = b_.x(), b1 = b_.y();
  for (size_t i = 0; i < n; ++i) {
    const double x = q[2 * i], y = q[2 * i + 1];
    store(out, jac, i, a00 * x + a01 * y + b0, a10 * x + a11 * y + b1, a00, a01, a10, a11);
  }
}

// ---------------------------------------------------------------------------------------------- bulge
RadialBulgeWarp::RadialBulgeWarp(const Eigen::Vector2d& c, double r, double s)
    : c_(c), inv_r2_(checked_inv_r2(r, "radial bulge warp")), s_(s) {
  check_finite(c.allFinite() && std::isfinite(s), "radial bulge warp");
}

Eigen::Vector2d RadialBulgeWarp::map(const Eigen::Vector2d& q, Eigen::Matrix2d* j) const {
  return map_via_batch(q, j);
}

void RadialBulgeWarp::map_batch(const double* q, size_t n, double* out, double* jac) const {
  for (size_t i = 0; i < n; ++i) {
    const double dx = q[2 * i] - c_.x(), dy = q[2 * i + 1] - c_.y();
    const double e = s_ * std::exp(-(dx * dx + dy * dy) * inv_r2_);
    // φ = q + e·d;  Dφ = (1 + e) I + d ∇eᵀ with ∇e = −2 e d / r².
    const double k = -2.0 * e * inv_r2_;
    store(out, jac, i, q[2 * i] + e * dx, q[2 * i + 1] + e * dy, 1.0 + e + k * dx * dx, k * dx * dy,
          k * dx * dy, 1.0 + e + k * dy * dy);
  }
}

// ---------------------------------------------------------------------------------------------- swirl
SwirlWarp::SwirlWarp(const Eigen::Vector2d& c, double r, double angle)
    : c_(c), inv_r2_(checked_inv_r2(r, "swirl warp")), angle_(angle) {
  check_finite(c.allFinite() && std::isfinite(angle), "swirl warp");
}

Eigen::Vector2d SwirlWarp::map(const Eigen::Vector2d& q, Eigen::Matrix2d* j) const {
  return map_via_batch(q, j);
}

void SwirlWarp::map_batch(const double* q, size_t n, double* out, double* jac) const {
  for (size_t i = 0; i < n; ++i) {
    const double dx = q[2 * i] - c_.x(), dy = q[2 * i + 1] - c_.y();
    const double a = angle_ * std::exp(-(dx * dx + dy * dy) * inv_r2_);
    const double ca = std::cos(a), sa = std::sin(a);
    const double rx = ca * dx - sa * dy, ry = sa * dx + ca * dy;  // Rot(a) d
    // Dφ = Rot(a) + (dRot/da · d) ∇aᵀ, dRot/da · d = (−ry, rx), ∇a = −2 a d / r².
    const double k = -2.0 * a * inv_r2_;
    const double gx = k * dx, gy = k * dy;
    store(out, jac, i, c_.x() + rx, c_.y() + ry, ca - ry * gx, -sa - ry * gy, sa + rx * gx, ca + rx * gy);
  }
}

// ----------------------------------------------------------------------------------------------- bump
BumpWarp::BumpWarp(const Eigen::Vector2d& c, double r, const Eigen::Vector2d& t)
    : c_(c), t_(t), inv_r2_(checked_inv_r2(r, "bump warp")) {
  check_finite(c.allFinite() && t.allFinite(), "bump warp");
}

Eigen::Vector2d BumpWarp::map(const Eigen::Vector2d& q, Eigen::Matrix2d* j) const {
  return map_via_batch(q, j);
}

void BumpWarp::map_batch(const double* q, size_t n, double* out, double* jac) const {
  for (size_t i = 0; i < n; ++i) {
    const double dx = q[2 * i] - c_.x(), dy = q[2 * i + 1] - c_.y();
    const double e = std::exp(-(dx * dx + dy * dy) * inv_r2_);
    const double k = -2.0 * e * inv_r2_;  // ∇e = k d
    store(out, jac, i, q[2 * i] + t_.x() * e, q[2 * i + 1] + t_.y() * e, 1.0 + t_.x() * k * dx,
          t_.x() * k * dy, t_.y() * k * dx, 1.0 + t_.y() * k * dy);
  }
}

}  // namespace anamorph
