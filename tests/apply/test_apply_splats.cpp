// Applying fields to splats and meshes: μ' = f(μ), Σ' = JΣJᵀ (checked by Monte Carlo), eigen
// re-expression, SH follow the rotation, untouched splats bit-exact, mesh normals.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <memory>
#include <numbers>
#include <random>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "apply_test_helpers.h"

namespace anamorph {
namespace {

using test::layer;

std::shared_ptr<const Warp2D> swirl() {
  return std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.7);
}

TEST(ApplySplats, CovarianceMatchesMonteCarloPushForward) {
  DeformationField field;
  field.add_layer(layer(swirl(), 0));
  field.add_layer(layer(std::make_shared<RadialBulgeWarp>(Eigen::Vector2d(210, 190), 90.0, 0.4), 10));
  const OrbitView v{deg_to_rad(4), 0.0};
  SplatCloud c = test::random_cloud(6, 0, 11, 0.01f);
  const SplatCloud out = deform_splats(field, v, c);
  std::mt19937 rng(99);
  std::normal_distribution<double> g;
  const int samples = 40000;
  for (size_t i = 0; i < c.size(); ++i) {
    const Eigen::Matrix3d sigma = c.covariance(i).cast<double>();
    const Eigen::Matrix3d L = sigma.llt().matrixL();
    const Eigen::Vector3d mu = c.positions.row(static_cast<Eigen::Index>(i)).transpose().cast<double>();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d m2 = Eigen::Matrix3d::Zero();
    for (int s = 0; s < samples; ++s) {
      const Eigen::Vector3d y =
          field.evaluate_point(mu + L * Eigen::Vector3d(g(rng), g(rng), g(rng)), v, nullptr);
      mean += y;
      m2 += y * y.transpose();
    }
    mean /= samples;
    const Eigen::Matrix3d mc = m2 / samples - mean * mean.transpose();
    const Eigen::Matrix3d got = out.covariance(i).cast<double>();
    // Statistical error ~ sqrt(2/N)·|Σ| ≈ 0.7 %; the field is nearly linear over 0.01.
    EXPECT_LT((got - mc).norm(), 0.03 * mc.norm()) << "splat " << i;
    // And the deformation is not trivial: Σ' differs from Σ by much more than that.
    EXPECT_GT((got - sigma).norm(), 0.1 * sigma.norm());
    // Mean: statistical error sqrt(tr Σ'/N) plus a small second-order bias of the curved field.
    EXPECT_LT((mean - out.positions.row(static_cast<Eigen::Index>(i)).transpose().cast<double>()).norm(),
              4.0 * std::sqrt(mc.trace() / samples) + 5e-5);
  }
}

TEST(ApplySplats, EigenReexpressionIsExactAndProper) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  for (int t = 0; t < 200; ++t) {
    Eigen::Matrix3d M;
    for (int k = 0; k < 9; ++k) M.data()[k] = g(rng);
    M.col(2) *= 1e-3;  // a flat splat
    const Eigen::Matrix3d sigma = M * M.transpose();
    Eigen::Vector3f ls;
    Eigen::Vector4f q;
    covariance_to_log_scale_rotation(sigma, 1e-12, ls, q);
    EXPECT_NEAR(q.norm(), 1.f, 1e-5f);
    const Eigen::Matrix3d R = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
    const Eigen::Vector3d s = ls.cast<double>().array().exp();
    const Eigen::Matrix3d back = R * s.array().square().matrix().asDiagonal() * R.transpose();
    EXPECT_LT((back - sigma).norm(), 2e-6 * sigma.norm());
    // That bound is looser than the thin axis itself (its variance is ≈ 1e-6·|Σ| or less), so each
    // principal axis's variance is checked against its own size (floored at 1e-12 of the largest, as
    // asked): a flat splat must stay as thin. The absolute term is the float quaternion's rounding
    // (δ ≈ 1e-7 rad moves δ²·λmax into the thin axis).
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(sigma);
    const double lmax = es.eigenvalues()[2];
    ASSERT_LT(es.eigenvalues()[0], 1e-5 * lmax);  // the case this test is about
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d u = es.eigenvectors().col(k);
      const double want = std::max(es.eigenvalues()[k], 1e-12 * lmax);
      EXPECT_NEAR(u.dot(back * u), want, 1e-4 * want + 1e-13 * lmax) << "trial " << t << " axis " << k;
    }
  }
  // Degenerate: a rank-1 covariance gets floored, finite log scales.
  Eigen::Vector3f ls;
  Eigen::Vector4f q;
  covariance_to_log_scale_rotation(Eigen::Vector3d(1, 0, 0) * Eigen::RowVector3d(1, 0, 0), 1e-12, ls, q);
  EXPECT_TRUE(ls.allFinite());
  // One axis of length 1 (log 0) along x, the thinnest floored at √1e-12; the other, at a double
  // eigenvalue 0, comes out of the closed-form eigensolver at ≈ 6e-5 (σ relative to the long axis),
  // still far below what a render shows.
  int longest = 0;
  EXPECT_NEAR(ls.maxCoeff(&longest), 0.f, 1e-6f);
  EXPECT_NEAR(ls.minCoeff(), 0.5f * std::log(1e-12f), 1e-3f);
  for (int k = 0; k < 3; ++k)
    if (k != longest) {
      EXPECT_LT(ls[k], std::log(1e-4f)) << "axis " << k;
    }
  const Eigen::Matrix3f Rq = Eigen::Quaternionf(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  EXPECT_NEAR(std::abs(Rq(0, longest)), 1.f, 1e-5f);  // the long axis is x
}

TEST(ApplySplats, ColoursFollowARigidRotation) {
  // φ = rotation of the image about its centre by α ⇒ Φ = rotation of the camera frame about the
  // optical axis by α, a rigid 3D rotation R: a splat must show in direction Rd the colour it showed in d.
  const double alpha = 0.6;
  Eigen::Matrix2d rot;
  rot << std::cos(alpha), -std::sin(alpha), std::sin(alpha), std::cos(alpha);
  const Eigen::Vector2d c(200, 200);
  auto l = layer(std::make_shared<AffineWarp>(rot, c - rot * c), 0);
  DeformationField field;
  field.add_layer(l);
  const Eigen::Matrix3d Rcam = l.camera.R;
  Eigen::Matrix3d Rz = Eigen::Matrix3d::Identity();
  Rz.topLeftCorner<2, 2>() = rot;
  const Eigen::Matrix3f Rw = (Rcam.transpose() * Rz * Rcam).cast<float>();
  for (int degree = 1; degree <= 3; ++degree) {
    const SplatCloud in = test::random_cloud(50, degree, 7 + degree);
    const SplatCloud out = deform_splats(field, l.view, in);
    SplatApplyOptions no_sh;
    no_sh.rotate_sh = false;
    const SplatCloud out_plain = deform_splats(field, l.view, in, no_sh);
    std::mt19937 rng(3);
    std::normal_distribution<float> g;
    double worst = 0, worst_plain = 0;
    for (size_t i = 0; i < in.size(); ++i) {
      const Eigen::Vector3f d = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
      const Eigen::Vector3f want = in.color(i, Rw.transpose() * d);
      worst = std::max(worst, double((out.color(i, d) - want).norm()));
      worst_plain = std::max(worst_plain, double((out_plain.color(i, d) - want).norm()));
    }
    EXPECT_LT(worst, 1e-4) << "degree " << degree;
    EXPECT_GT(worst_plain, 1e-2) << "without SH rotation colours must be off (else the test is vacuous)";
  }
}

TEST(ApplySplats, UntouchedSplatsAreBitExactAndInputUnchanged) {
  DeformationField field;
  field.add_layer(layer(swirl(), 0, 15));
  const SplatCloud in = test::random_cloud(100, 3, 21);
  const SplatCloud copy = in;
  SplatCloud out;
  deform_splats(field, {deg_to_rad(150), 0.0}, in, out);  // far away: no active layer
  EXPECT_EQ(out.positions, in.positions);
  EXPECT_EQ(out.log_scales, in.log_scales);
  EXPECT_EQ(out.rotations, in.rotations);
  EXPECT_EQ(out.sh_rest, in.sh_rest);
  EXPECT_EQ(out.opacity_logits, in.opacity_logits);
  // Reuse: a second frame into the same output does not reallocate.
  const float* before = out.positions.data();
  deform_splats(field, {0.0, 0.0}, in, out);
  EXPECT_EQ(out.positions.data(), before);
  EXPECT_NE(out.positions, in.positions);
  EXPECT_EQ(in.positions, copy.positions);
  EXPECT_EQ(in.sh_rest, copy.sh_rest);
  // Positions agree with the field itself.
  RowPoints3f p;
  field.evaluate(in.positions, {0.0, 0.0}, p);
  EXPECT_EQ(p, out.positions);
  // Covariance-only path agrees with the decomposed output.
  RowMatrix3f pos;
  std::vector<float> cov6;
  deform_splat_covariances(field, {0.0, 0.0}, in, pos, cov6);
  for (size_t i = 0; i < in.size(); ++i) {
    const Eigen::Matrix3f s = out.covariance(i);
    EXPECT_NEAR(cov6[6 * i + 1], s(0, 1), 1e-5f * s.norm());
    EXPECT_NEAR(cov6[6 * i + 5], s(2, 2), 1e-5f * s.norm());
  }
  EXPECT_THROW(deform_splats(field, {0.0, 0.0}, out, out), InputError);
  SplatCloud broken = in;
  broken.log_scales.resize(10, 3);  // fewer rows than splats: must not be read out of bounds
  EXPECT_THROW(deform_splats(field, {0.0, 0.0}, broken, out), InputError);
  broken = in;
  broken.sh_rest.resize(100, 3);  // degree 3 says 45 columns
  EXPECT_THROW(deform_splats(field, {0.0, 0.0}, broken, out), InputError);
}

TEST(ApplyMesh, VerticesAndNormals) {
  // A unit-ish cube-like triangle fan with normals; the deformed normal ∝ J⁻ᵀn, perpendicular to
  // deformed tangent vectors J·t for every t ⟂ n.
  DeformationField field;
  field.add_layer(layer(std::make_shared<RadialBulgeWarp>(Eigen::Vector2d(200, 200), 100.0, 0.5), 0));
  TriMesh m;
  m.vertices.resize(200, 3);
  m.normals.resize(200, 3);
  std::mt19937 rng(8);
  std::normal_distribution<float> g;
  for (int i = 0; i < 200; ++i) {
    m.vertices.row(i) = 0.3f * Eigen::RowVector3f(g(rng), g(rng), g(rng));
    m.normals.row(i) = Eigen::RowVector3f(g(rng), g(rng), g(rng)).normalized();
  }
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  const TriMesh out = deform_mesh(field, {0.0, 0.0}, m);
  ASSERT_EQ(out.faces, m.faces);
  std::vector<float> jac;
  RowPoints3f p;
  field.evaluate(m.vertices, {0.0, 0.0}, p, &jac);
  EXPECT_EQ(p, out.vertices);
  double moved = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3f n = m.normals.row(i).transpose(), n2 = out.normals.row(i).transpose();
    EXPECT_NEAR(n2.norm(), 1.f, 1e-5f);
    const Eigen::Matrix3f J = Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(&jac[9 * i]);
    const Eigen::Vector3f t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    EXPECT_NEAR(n2.dot((J * t1).normalized()), 0.f, 1e-5f);
    EXPECT_NEAR(n2.dot((J * t2).normalized()), 0.f, 1e-5f);
    EXPECT_GT(n2.dot(J * n), 0.f);  // same side
    moved += (n2 - n).norm();
  }
  EXPECT_GT(moved / 200, 0.01);
  TriMesh bad = m;
  bad.normals.resize(5, 3);
  TriMesh bad_out;
  EXPECT_THROW(deform_mesh(field, {0.0, 0.0}, bad, bad_out), InputError);
}

}  // namespace
}  // namespace anamorph
