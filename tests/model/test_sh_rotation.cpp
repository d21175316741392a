// SH rotation in the 3DGS basis and the polar rotation of Jacobians.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <numbers>
#include <random>
#include <vector>

#include "anamorph/model/sh_rotation.h"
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
    const Eigen::Matrix3d R =
        Eigen::Quaterniond(random_rotation(rng).cast<double>()).normalized().toRotationMatrix();
    std::uniform_real_distribution<double> u(0.3, 3.0);
    const Eigen::Matrix3d Q0 =
        Eigen::Quaterniond(random_rotation(rng).cast<double>()).normalized().toRotationMatrix();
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
    EXPECT_GT(
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(0.5 * (S + S.transpose())).eigenvalues().minCoeff(),
        0.0);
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

namespace anamorph {
namespace {

// The reference 3DGS rasteriser's colour (computeColorFromSH in diff-gaussian-rasterization's
// forward.cu), written out here by hand with its constants and sign pattern: d is the unit direction
// from the camera to the splat, sh[k] the k-th coefficient of one channel; +0.5, clamped at 0.
constexpr double kRefC0 = 0.28209479177387814;
constexpr double kRefC1 = 0.4886025119029199;
constexpr double kRefC2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                              -1.0925484305920792, 0.5462742152960396};
constexpr double kRefC3[7] = {-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154,
                              -0.4570457994644658, 1.445305721320277, -0.5900435899266435};

double reference_sh_sum(int degree, const Eigen::Vector3d& d, const double* sh) {
  const double x = d.x(), y = d.y(), z = d.z();
  double r = kRefC0 * sh[0];
  if (degree > 0) r = r - kRefC1 * y * sh[1] + kRefC1 * z * sh[2] - kRefC1 * x * sh[3];
  if (degree > 1) {
    const double xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
    r = r + kRefC2[0] * xy * sh[4] + kRefC2[1] * yz * sh[5] + kRefC2[2] * (2.0 * zz - xx - yy) * sh[6] +
        kRefC2[3] * xz * sh[7] + kRefC2[4] * (xx - yy) * sh[8];
    if (degree > 2)
      r = r + kRefC3[0] * y * (3.0 * xx - yy) * sh[9] + kRefC3[1] * xy * z * sh[10] +
          kRefC3[2] * y * (4.0 * zz - xx - yy) * sh[11] +
          kRefC3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy) * sh[12] +
          kRefC3[4] * x * (4.0 * zz - xx - yy) * sh[13] + kRefC3[5] * z * (xx - yy) * sh[14] +
          kRefC3[6] * x * (xx - 3.0 * yy) * sh[15];
  }
  return r;
}

// One channel's coefficients (dc, rest) in the reference's order, from the sh_rest layout.
std::vector<double> channel(float dc, const std::vector<float>& rest, int degree, int ch) {
  std::vector<double> sh(16, 0.0);
  sh[0] = dc;
  for (int k = 1; k < sh_coeff_count(degree); ++k)
    sh[static_cast<size_t>(k)] = rest[static_cast<size_t>(3 * (k - 1) + ch)];
  return sh;
}

TEST(ShConventions, BasisMatchesTheReferenceRasteriser) {
  std::mt19937 rng(17);
  std::normal_distribution<double> g;
  for (int degree = 0; degree <= 3; ++degree)
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector3d d = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      float basis[16];
      eval_sh_basis(degree, d.cast<float>(), basis);
      for (int k = 0; k < sh_coeff_count(degree); ++k) {
        double e[16] = {};
        e[k] = 1.0;  // the k-th basis function alone
        EXPECT_NEAR(basis[k], reference_sh_sum(degree, d, e), 2e-7) << "degree " << degree << " k " << k;
      }
    }
  // And a whole splat's colour (SplatCloud::color: sum + 0.5, clamped at 0) in the same direction sense.
  SplatCloud c;
  c.resize(1, 3, false);
  std::vector<float> rest(45);
  for (float& v : rest) v = static_cast<float>(0.4 * g(rng));
  for (int k = 0; k < 45; ++k) c.sh_rest(0, k) = rest[static_cast<size_t>(k)];
  c.sh_dc.row(0) << 0.3f, -1.9f, 0.1f;  // the green channel is clamped at 0 for most directions
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d d = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3f got = c.color(0, d.cast<float>());
    for (int ch = 0; ch < 3; ++ch) {
      const std::vector<double> sh = channel(c.sh_dc(0, ch), rest, 3, ch);
      EXPECT_NEAR(got[ch], std::max(0.0, reference_sh_sum(3, d, sh.data()) + 0.5), 1e-6) << "channel " << ch;
    }
  }
}

// Band 1, coefficients [1, 2, 3] in 3DGS order (the coefficients of −y, z, −x), rotated by +90° about
// each axis. "+90° about A" is the right-handed rotation R = AngleAxis(+π/2, A) (about Z it takes +x
// to +y, about Y +z to +x, about X +y to +z), applied to the splat (rotate_sh_coefficients(R, …):
// the rotated splat shows in direction R·d what the original showed in d). The published vectors:
// Z → [3, 2, −1], Y → [1, 3, −2], X → [2, −1, 3]. (The inverse rotation would give [−3, 2, 1] about Z.)
TEST(ShConventions, Band1NinetyDegreeRotationsMatchPublishedVectors) {
  struct Case {
    Eigen::Vector3f axis;
    float want[3];
  };
  const Case cases[] = {{Eigen::Vector3f::UnitZ(), {3, 2, -1}},
                        {Eigen::Vector3f::UnitY(), {1, 3, -2}},
                        {Eigen::Vector3f::UnitX(), {2, -1, 3}}};
  const float channel_scale[3] = {1.f, -2.f, 0.5f};  // each channel its own multiple, to catch mixing
  for (const Case& c : cases) {
    const Eigen::Matrix3f R =
        Eigen::AngleAxisf(static_cast<float>(std::numbers::pi / 2), c.axis).toRotationMatrix();
    float in[9], out[9];
    for (int k = 0; k < 3; ++k)
      for (int ch = 0; ch < 3; ++ch) in[3 * k + ch] = static_cast<float>(k + 1) * channel_scale[ch];
    rotate_sh_coefficients(R, 1, in, out);
    for (int k = 0; k < 3; ++k)
      for (int ch = 0; ch < 3; ++ch)
        EXPECT_NEAR(out[3 * k + ch], c.want[k] * channel_scale[ch], 1e-6f)
            << "axis (" << c.axis.transpose() << ") coefficient " << k << " channel " << ch;
  }
}

// The convention itself, with the reference basis above (not eval_sh_basis): the rotated
// coefficients seen along R·d give the original's colour along d, for every band.
TEST(ShConventions, RotatedCoefficientsAlongRdEqualOriginalAlongD) {
  std::mt19937 rng(23);
  std::normal_distribution<float> g;
  for (int degree = 1; degree <= 3; ++degree)
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Matrix3f R =
          Eigen::Quaternionf(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
      const int k = 3 * (sh_coeff_count(degree) - 1);
      std::vector<float> in(static_cast<size_t>(k)), out(static_cast<size_t>(k));
      for (float& v : in) v = g(rng);
      rotate_sh_coefficients(R, degree, in.data(), out.data());
      for (int s = 0; s < 10; ++s) {
        const Eigen::Vector3d d = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
        const Eigen::Vector3d rd = R.cast<double>() * d;
        for (int ch = 0; ch < 3; ++ch) {
          const std::vector<double> a = channel(0.f, in, degree, ch), b = channel(0.f, out, degree, ch);
          EXPECT_NEAR(reference_sh_sum(degree, rd, b.data()), reference_sh_sum(degree, d, a.data()), 2e-5)
              << "degree " << degree << " channel " << ch;
        }
      }
    }
}

}  // namespace
}  // namespace anamorph
