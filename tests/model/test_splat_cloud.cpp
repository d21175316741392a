// Derived splat quantities: covariance from scale/rotation, SH degree-0 colour, quaternion normalising.
#include <gtest/gtest.h>

#include "anamorph/model/splat_cloud.h"

using namespace anamorph;

TEST(SplatCloud, CovarianceIsRSSRt) {
  SplatCloud s;
  s.resize(1, 0);
  s.positions.setZero();
  s.log_scales.row(0) << std::log(2.f), std::log(0.5f), 0.f;
  // Unnormalised quaternion of a 90° turn about Z, scaled by 3 as real files do.
  s.rotations.row(0) << 3.f * std::sqrt(0.5f), 0.f, 0.f, 3.f * std::sqrt(0.5f);
  const Eigen::Matrix3f c = s.covariance(0);
  EXPECT_NEAR(c(0, 0), 0.25f, 1e-5f);
  EXPECT_NEAR(c(1, 1), 4.f, 1e-5f);
  EXPECT_NEAR(c(2, 2), 1.f, 1e-5f);
  EXPECT_NEAR(c(0, 1), 0.f, 1e-5f);
}

TEST(SplatCloud, ZeroQuaternionIsIdentity) {
  SplatCloud s;
  s.resize(1, 0);
  s.rotations.setZero();
  EXPECT_TRUE(s.unit_rotation(0).isApprox(Eigen::Quaternionf::Identity()));
}

TEST(SplatCloud, DegreeZeroColour) {
  SplatCloud s;
  s.resize(1, 0);
  s.sh_dc.row(0) << 1.f, 0.f, -10.f;
  const Eigen::Vector3f c = s.color(0, Eigen::Vector3f::UnitZ());
  EXPECT_NEAR(c.x(), 0.5f + kShC0, 1e-6f);
  EXPECT_NEAR(c.y(), 0.5f, 1e-6f);
  EXPECT_EQ(c.z(), 0.f);  // clamped
  EXPECT_NEAR(s.opacity(0), 1.f / (1.f + std::exp(-s.opacity_logits[0])), 1e-6f);
}

TEST(SplatCloud, ShBasisIsOrthonormalOnSphere) {
  // Monte-Carlo-free check: integrate products over a Fibonacci sphere; ∫ Y_i Y_j = δ_ij.
  const int n = 20000;
  Eigen::Matrix<double, 16, 16> g = Eigen::Matrix<double, 16, 16>::Zero();
  for (int k = 0; k < n; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / n;
    const double r = std::sqrt(1 - z * z), phi = k * 2.399963229728653;
    float b[16];
    eval_sh_basis(3, Eigen::Vector3f(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z)), b);
    for (int i = 0; i < 16; ++i)
      for (int j = 0; j < 16; ++j) g(i, j) += double(b[i]) * b[j];
  }
  g *= 4.0 * 3.14159265358979 / n;
  EXPECT_NEAR((g - Eigen::Matrix<double, 16, 16>::Identity()).cwiseAbs().maxCoeff(), 0.0, 2e-3);
}
