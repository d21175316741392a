// Shared fixtures of the field tests: orbit layers, random clouds, finite differences.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/field_layer.h"

namespace anamorph::test {

inline OrbitParams test_orbit() {
  OrbitParams p;
  p.radius = 3.0;
  p.width = 400;
  p.height = 400;
  return p;
}

inline FieldLayer orbit_layer(std::shared_ptr<const Warp2D> warp, double az_deg, double el_deg,
                              double width_deg = 15.0, const char* name = "layer") {
  FieldLayer l;
  l.name = name;
  l.warp = std::move(warp);
  l.view = {deg_to_rad(az_deg), deg_to_rad(el_deg)};
  l.camera = make_orbit_camera(l.view, test_orbit());
  l.basis.width_azimuth_deg = width_deg;
  l.basis.width_polar_deg = width_deg;
  return l;
}

// Uniform points in a ball of radius r about the origin.
inline std::vector<Eigen::Vector3d> random_ball(size_t n, double r, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  while (pts.size() < n) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    if (p.squaredNorm() <= 1.0) pts.push_back(r * p);
  }
  return pts;
}

// Central finite-difference Jacobian of f at p.
inline Eigen::Matrix3d fd_jacobian(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& f,
                                   const Eigen::Vector3d& p, double h = 1e-5) {
  Eigen::Matrix3d j;
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e[c] = h;
    j.col(c) = (f(p + e) - f(p - e)) / (2 * h);
  }
  return j;
}

inline double rel_err(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).norm() / std::max(1.0, b.norm());
}

}  // namespace anamorph::test
