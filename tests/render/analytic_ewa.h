// The analytic 2D covariance of a projected Gaussian (EWA), computed in double from scratch — the
// independent reference the render tests compare the CPU projection and the GPU footprints against.
#pragma once

#include <Eigen/Core>

#include "anamorph/core/camera.h"

namespace anamorph::test {

// Σ₂ = J W Σ Wᵀ Jᵀ + 0.3·I: quaternion (w, x, y, z; normalised here) → matrix by the textbook formula,
// scales s (linear), perspective Jacobian J at the mean μ (world).
inline Eigen::Matrix2d analytic_cov2d(const Camera& cam, const Eigen::Vector3d& mu, const Eigen::Vector3d& s,
                                      Eigen::Vector4d q) {
  q.normalize();
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix3d R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), 2 * (x * y + w * z),
      1 - 2 * (x * x + z * z), 2 * (y * z - w * x), 2 * (x * z - w * y), 2 * (y * z + w * x),
      1 - 2 * (x * x + y * y);
  const Eigen::Matrix3d sigma = R * s.cwiseAbs2().asDiagonal() * R.transpose();
  const Eigen::Vector3d p = cam.R * mu + cam.t;
  Eigen::Matrix<double, 2, 3> J;
  J << cam.fx / p.z(), 0, -cam.fx * p.x() / (p.z() * p.z()), 0, cam.fy / p.z(),
      -cam.fy * p.y() / (p.z() * p.z());
  return J * cam.R * sigma * cam.R.transpose() * J.transpose() + 0.3 * Eigen::Matrix2d::Identity();
}

}  // namespace anamorph::test
