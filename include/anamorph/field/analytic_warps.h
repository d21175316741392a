// Closed-form 2D warps (pixels → pixels) for scripting, tests and benchmarks. Every one is defined
// and smooth on all of R² and implements map_batch without a virtual call per point.
//  - AffineWarp:        φ(q) = A q + b.
//  - RadialBulgeWarp:   φ(q) = q + s·(q − c)·exp(−|q − c|²/r²)   (s > 0 bulges, s < 0 pinches).
//  - SwirlWarp:         φ(q) = c + Rot(α·exp(−|q − c|²/r²))·(q − c)   (α in radians).
//  - BumpWarp:          φ(q) = q + t·exp(−|q − c|²/r²)   (a localised drag, identity far away).
// The last three are the identity far from their centre (|q − c| ≫ r).
#pragma once

#include <Eigen/Core>

#include "anamorph/core/warp2d.h"

namespace anamorph {

class AffineWarp final : public Warp2D {
 public:
  AffineWarp(const Eigen::Matrix2d& a, const Eigen::Vector2d& b);  // throws InputError on non-finite
  Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const override;
  void map_batch(const double* q, size_t n, double* out, double* jac) const override;

 private:
  Eigen::Matrix2d a_;
  Eigen::Vector2d b_;
};

// Shared parameters of the radial warps: centre c (px) and radius r (px, > 0).
class RadialBulgeWarp final : public Warp2D {
 public:
  RadialBulgeWarp(const Eigen::Vector2d& centre, double radius_px, double strength);
  Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const override;
  void map_batch(const double* q, size_t n, double* out, double* jac) const override;

 private:
  Eigen::Vector2d c_;
  double inv_r2_, s_;
};

class SwirlWarp final : public Warp2D {
 public:
  SwirlWarp(const Eigen::Vector2d& centre, double radius_px, double angle_rad);
  Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const override;
  void map_batch(const double* q, size_t n, double* out, double* jac) const override;

 private:
  Eigen::Vector2d c_;
  double inv_r2_, angle_;
};

class BumpWarp final : public Warp2D {
 public:
  BumpWarp(const Eigen::Vector2d& centre, double radius_px, const Eigen::Vector2d& translation_px);
  Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const override;
  void map_batch(const double* q, size_t n, double* out, double* jac) const override;

 private:
  Eigen::Vector2d c_, t_;
  double inv_r2_;
};

}  // namespace anamorph
