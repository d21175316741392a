// SH rotation in the 3DGS basis and the polar rotation of Jacobians.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <random>

#include "anamorph/apply/sh_rotation.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {
namespace {

Eigen::Matrix3f random_rotation(std::mt19937& rng) {
  std::normal_distribution<float> n;
  Eigen::Quaternionf q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

// Colour of SH coefficients (dc, rest) in direction d, as the rasteriser computes it (unclamped).
Eigen::Vector3f sh_color(int degree, const Eigen::Vector3f& dc, const std::vector<float>& rest,
                         const Eigen::Vector3f& d) {
  float b[16];
  eval_sh_basis(degree, d, b);
  Eigen::Vector3f c = b[0] * dc;
  for (int k = 1; k < sh_coeff_count(degree); ++k)
    for (int ch = 0; ch < 3; ++ch) c[ch] += b[k] * rest[3 * (k - 1) + ch];
  return c;
}

TEST(ShRotation, RotatedColourInDEqualsOriginalInRtD) {
  std::mt19937 rng(42);
  std::normal_distribution<float> n;
  for (int degree = 1; degree <= 3; ++degree)
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Matrix3f R = random_rotation(rng);
      const int k = 3 * (sh_coeff_count(degree) - 1);
      std::vector<float> in(k), out(k);
      for (float& x : in) x = n(rng);
      const Eigen::Vector3f dc(n(rng), n(rng), n(rng));
      rotate_sh_coefficients(R, degree, in.data(), out.data());
      for (int s = 0; s < 20; ++s) {
        const Eigen::Vector3f d = Eigen::Vector3f(n(rng), n(rng), n(rng)).normalized();
        const Eigen::Vector3f got = sh_color(degree, dc, out, d);
        const Eigen::Vector3f want = sh_color(degree, dc, in, R.transpose() * d);
        EXPECT_LT((got - want).norm(), 2e-5f) << "degree " << degree;
      }
      // A rotation preserves each band's energy.
      float e_in = 0, e_out = 0;
      for (int i = 0; i < k; ++i) {
        e_in += in[i] * in[i];
        e_out += out[i] * out[i];
      }
      EXPECT_NEAR(e_in, e_out, 1e-4f * e_in);
    }
}

TEST(ShRotation, IdentityLeavesCoefficientsUnchanged) {
  std::mt19937 rng(1);
  std::normal_distribution<float> n;
  std::vector<float> in(45), out(45);
  for (float& x : in) x = n(rng);
  rotate_sh_coefficients(Eigen::Matrix3f::Identity(), 3, in.data(), out.data());
  for (int i = 0; i < 45; ++i) EXPECT_NEAR(out[i], in[i], 2e-6f);
}

TEST(ShRotation, ComposesLikeRotations) {
  std::mt19937 rng(3);
  std::normal_distribution<float> n;
  const Eigen::Matrix3f A = random_rotation(rng), B = random_rotation(rng);
  std::vector<float> in(45), t(45), ab(45), direct(45);
  for (float& x : in) x = n(rng);
  rotate_sh_coefficients(B, 3, in.data(), t.data());
  rotate_sh_coefficients(A, 3, t.data(), ab.data());
  rotate_sh_coefficients(A * B, 3, in.data(), direct.data());
  for (int i = 0; i < 45; ++i) EXPECT_NEAR(ab[i], direct[i], 5e-5f);
}

TEST(PolarRotation, RecoversRotationOfRotatedStretch) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix3d R = Eigen::Quaterniond(random_rotation(rng).cast<double>()).normalized().toRotationMatrix();
    std::uniform_real_distribution<double> u(0.3, 3.0);
    const Eigen::Matrix3d Q0 = Eigen::Quaterniond(random_rotation(rng).cast<double>()).normalized().toRotationMatrix();
    const Eigen::Matrix3d S = Q0 * Eigen::Vector3d(u(rng), u(rng), u(rng)).asDiagonal() * Q0.transpose();
    const Eigen::Matrix3d Q = polar_rotation(R * S);
    EXPECT_LT((Q - R).norm(), 1e-9);
    EXPECT_NEAR(Q.determinant(), 1.0, 1e-12);
  }
  // A reflection (fold-over): still a proper rotation.
  const Eigen::Matrix3d F = Eigen::Vector3d(1, 1, -0.5).asDiagonal();
  const Eigen::Matrix3d Q = polar_rotation(F);
  EXPECT_NEAR(Q.determinant(), 1.0, 1e-12);
  EXPECT_LT((Q.transpose() * Q - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

}  // namespace
}  // namespace anamorph

namespace anamorph {
namespace {

TEST(PolarRotation, FloatVersionAgreesWithDouble) {
  std::mt19937 rng(12);
  std::normal_distribution<double> g;
  for (int t = 0; t < 100; ++t) {
    Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
    for (int k = 0; k < 9; ++k) J.data()[k] += 0.4 * g(rng);
    if (J.determinant() <= 0.05) continue;
    const Eigen::Matrix3d Qd = polar_rotation(J);
    const Eigen::Matrix3f Qf = polar_rotation_float(Eigen::Matrix3f(J.cast<float>()));
    EXPECT_LT((Qf.cast<double>() - Qd).cwiseAbs().maxCoeff(), 2e-5);
    // Q is the closest rotation: Qᵀ J is symmetric positive definite.
    const Eigen::Matrix3d S = Qd.transpose() * J;
    EXPECT_LT((S - S.transpose()).norm(), 1e-9);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (S + S.transpose())).eigenvalues().minCoeff(), 0.0);
  }
}

}  // namespace
}  // namespace anamorph

namespace anamorph {
namespace {

// Strong, very anisotropic stretches (the Newton scaling must still converge to the exact polar
// factor, in double and in float).
TEST(PolarRotation, StrongAnisotropicStretchRecoversTheRotation) {
  std::mt19937 rng(31);
  std::normal_distribution<double> g;
  int tested = 0;
  for (int t = 0; t < 50; ++t) {
    const Eigen::Matrix3d Q0 =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    const Eigen::Matrix3d U =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    const double s0 = std::exp(3.0 * g(rng)), s1 = std::exp(3.0 * g(rng)), s2 = std::exp(3.0 * g(rng));
    const double smax = std::max({s0, s1, s2}), smin = std::min({s0, s1, s2});
    if (smax / smin > 1e4) continue;  // keep float conditioning meaningful
    const Eigen::Matrix3d S = U * Eigen::Vector3d(s0, s1, s2).asDiagonal() * U.transpose();
    const Eigen::Matrix3d J = Q0 * S;
    const Eigen::Matrix3d Qd = polar_rotation(J);
    EXPECT_LT((Qd - Q0).cwiseAbs().maxCoeff(), 1e-9) << "trial " << t;
    const Eigen::Matrix3f Qf = polar_rotation_float(Eigen::Matrix3f(J.cast<float>()));
    // Float rounding of J alone moves Q by ~1e-7·cond(J).
    EXPECT_LT((Qf.cast<double>() - Q0).cwiseAbs().maxCoeff(), 1e-6 * smax / smin + 2e-5) << "trial " << t;
    EXPECT_NEAR(Qf.determinant(), 1.f, 1e-5f);
    ++tested;
  }
  EXPECT_GE(tested, 15);
}

}  // namespace
}  // namespace anamorph
