// The per-frame splat path (SplatDeformer): μ', Σ' = JΣJᵀ and the SH frame rotation agree with the
// double-precision field (evaluate_point) and the scalar polar rotation, including fold-overs, rotations
// near 180°, odd block tails and the identity view.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstring>
#include <memory>
#include <random>

#include "anamorph/apply/apply_splats.h"
#include "anamorph/apply/splat_deformer.h"
#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/model/sh_rotation.h"
#include "apply_test_helpers.h"

namespace anamorph {
namespace {

using test::layer;

Eigen::Matrix3d quat_matrix(const float* q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
}

// Checks every splat of `c` against the double reference; returns how many had a non-trivial J.
int check_against_reference(const DeformationField& field, const OrbitView& v, const SplatCloud& c,
                            double cov_tol, double rot_tol) {
  const SplatDeformer d(c);
  DeformedSplatGeometry g;
  d.update(field, v, g);
  EXPECT_EQ(g.positions.rows(), static_cast<Eigen::Index>(c.size()));
  EXPECT_EQ(g.cov6.size(), 6 * c.size());
  EXPECT_EQ(g.sh_rotation.size(), 4 * c.size());
  int moved = 0;
  for (size_t k = 0; k < c.size(); ++k) {
    const size_t i = d.order()[k];  // output row k is input splat i
    const auto r = static_cast<Eigen::Index>(i);
    const auto ro = static_cast<Eigen::Index>(k);
    Eigen::Matrix3d J;
    const Eigen::Vector3d mu = c.positions.row(r).transpose().cast<double>();
    const Eigen::Vector3d p = field.evaluate_point(mu, v, &J);
    EXPECT_LT((g.positions.row(ro).transpose().cast<double>() - p).norm(), 2e-5) << "splat " << i;
    const Eigen::Matrix3d S = J * c.covariance(i).cast<double>() * J.transpose();
    const float* s = g.cov6.data() + 6 * k;
    const double got[6] = {s[0], s[1], s[2], s[3], s[4], s[5]};
    const double want[6] = {S(0, 0), S(0, 1), S(0, 2), S(1, 1), S(1, 2), S(2, 2)};
    for (int e = 0; e < 6; ++e)
      EXPECT_NEAR(got[e], want[e], cov_tol * S.norm()) << "splat " << i << " entry " << e;
    const float* q = g.sh_rotation.data() + 4 * k;
    EXPECT_NEAR(Eigen::Vector4d(q[0], q[1], q[2], q[3]).norm(), 1.0, 1e-5);
    EXPECT_GE(q[0], 0.f);
    const Eigen::Matrix3d R = polar_rotation(J);
    EXPECT_LT((quat_matrix(q) - R).cwiseAbs().maxCoeff(), rot_tol) << "splat " << i;
    if ((J - Eigen::Matrix3d::Identity()).norm() > 1e-2) ++moved;
  }
  return moved;
}

TEST(SplatDeformer, MatchesDoubleReferenceWithStackedLayers) {
  DeformationField field;
  field.add_layer(layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.8), 0));
  field.add_layer(layer(std::make_shared<RadialBulgeWarp>(Eigen::Vector2d(210, 190), 90.0, 0.5), 10));
  field.add_layer(
      layer(std::make_shared<BumpWarp>(Eigen::Vector2d(190, 210), 60.0, Eigen::Vector2d(25, -10)), 6));
  // 1,003 splats: blocks of 512 and a tail that is not a multiple of 8.
  const SplatCloud c = test::random_cloud(1003, 0, 3);
  const int moved = check_against_reference(field, {deg_to_rad(5), 0.1}, c, 2e-5, 2e-4);
  EXPECT_GT(moved, 300);  // the test is not vacuous
}

// What the field does not interpret (extra per-splat properties, other PLY elements, comments)
// leaves deform_splats unchanged, and reorder keeps the elements and comments as they are.
TEST(SplatDeformer, ExtrasElementsAndCommentsPassThroughUnchanged) {
  DeformationField field;
  field.add_layer(layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.8), 0));
  SplatCloud c = test::random_cloud(600, 0, 5);
  ExtraProperty mask{"view_dependent", "uchar", {}};
  for (size_t i = 0; i < c.size(); ++i) mask.bytes.push_back(static_cast<uint8_t>(i * 13));
  c.extras.push_back(mask);
  c.ply_comments = {"comment kept"};
  c.extra_elements.push_back({"camera", 1, {{"fx", "float", ""}}, {0, 0, 0x80, 0x3f}});
  c.extra_elements_before = 1;
  for (bool copy_static : {true, false}) {
    SplatCloud out;
    deform_splats(field, {deg_to_rad(5), 0.1}, c, out, {.copy_static = copy_static});
    ASSERT_EQ(out.extras.size(), 1u);
    EXPECT_EQ(out.extras[0].bytes, mask.bytes);
    EXPECT_EQ(out.ply_comments, c.ply_comments);
    ASSERT_EQ(out.extra_elements.size(), 1u);
    EXPECT_EQ(out.extra_elements[0].bytes, c.extra_elements[0].bytes);
    EXPECT_EQ(out.extra_elements_before, 1u);
    EXPECT_NE(out.positions, c.positions);
  }
  const SplatCloud r = SplatDeformer(c).reorder(c);
  EXPECT_EQ(r.ply_comments, c.ply_comments);
  ASSERT_EQ(r.extra_elements.size(), 1u);
  EXPECT_EQ(r.extra_elements[0].bytes, c.extra_elements[0].bytes);
}

TEST(SplatDeformer, LargeRotationsAndFoldOvers) {
  // An image-plane rotation by 170° about the principal point (the rotation branch of the quaternion
  // far from w) and a reflection (det < 0: the SVD branch of the polar rotation).
  const double a = deg_to_rad(170.0);
  Eigen::Matrix2d rot;
  rot << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  const Eigen::Vector2d c(200, 200);
  DeformationField f1;
  f1.add_layer(layer(std::make_shared<AffineWarp>(rot, c - rot * c), 0));
  const SplatCloud cloud = test::random_cloud(203, 0, 5);
  EXPECT_GT(check_against_reference(f1, {0.0, 0.0}, cloud, 2e-5, 2e-4), 150);

  Eigen::Matrix2d flip;
  flip << -1.3, 0.2, 0.1, 0.8;  // distinct singular values: the closest rotation is unique
  DeformationField f2;
  f2.add_layer(layer(std::make_shared<AffineWarp>(flip, c - flip * c), 0));
  EXPECT_GT(check_against_reference(f2, {0.0, 0.0}, cloud, 2e-5, 2e-4), 150);
}

TEST(SplatDeformer, IdentityViewGivesRestGeometry) {
  DeformationField field;
  field.add_layer(layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.8), 0, 10));
  const SplatCloud c = test::random_cloud(50, 0, 7);
  const SplatDeformer d(c);
  DeformedSplatGeometry g;
  d.update(field, {deg_to_rad(180), 0.0}, g);
  EXPECT_TRUE(g.identity);
  for (size_t k = 0; k < c.size(); ++k) {
    const size_t i = d.order()[k];
    EXPECT_EQ(g.positions.row(static_cast<Eigen::Index>(k)), c.positions.row(static_cast<Eigen::Index>(i)));
    const Eigen::Matrix3f S = c.covariance(i);
    const float* s = g.cov6.data() + 6 * k;
    EXPECT_EQ(s[0], S(0, 0));
    EXPECT_EQ(s[4], S(1, 2));
    EXPECT_EQ(g.sh_rotation[4 * k], 1.f);
    EXPECT_EQ(g.sh_rotation[4 * k + 3], 0.f);
  }
  // Without SH rotation the buffer stays empty; buffers are reused across frames.
  d.update(field, {deg_to_rad(2), 0.0}, g, false);
  EXPECT_FALSE(g.identity);
  EXPECT_TRUE(g.sh_rotation.empty());
}

TEST(SplatDeformer, CovariancesEqualTheStatelessFunction) {
  DeformationField field;
  field.add_layer(layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.8), 0));
  const SplatCloud c = test::random_cloud(300, 0, 9);
  const OrbitView v{deg_to_rad(3), 0.0};
  RowMatrix3f pos;
  std::vector<float> cov;
  deform_splat_covariances(field, v, c, pos, cov);
  DeformedSplatGeometry g;
  const SplatDeformer d(c);
  d.update(field, v, g, false);
  for (size_t k = 0; k < c.size(); ++k) {
    const size_t i = d.order()[k];
    EXPECT_EQ(pos.row(static_cast<Eigen::Index>(i)), g.positions.row(static_cast<Eigen::Index>(k)));
    for (int e = 0; e < 6; ++e) EXPECT_EQ(cov[6 * i + e], g.cov6[6 * k + e]);
  }
}

TEST(SplatDeformer, ReorderIsAPermutationOfEveryArrayAndSpatiallyCoherent) {
  SplatCloud c = test::random_cloud(4000, 0, 12);
  c.sh_degree = 1;
  c.sh_rest = RowMatrixXf::Random(4000, 9);
  c.normals = RowMatrix3f::Random(4000, 3);
  ExtraProperty ex{"id", "int", std::vector<uint8_t>(4000 * 4)};
  for (int i = 0; i < 4000; ++i) std::memcpy(ex.bytes.data() + 4 * i, &i, 4);
  c.extras.push_back(ex);
  const SplatDeformer d(c);
  const SplatCloud r = d.reorder(c);
  std::vector<bool> seen(c.size(), false);
  double step_sorted = 0, step_input = 0;
  for (size_t k = 0; k < c.size(); ++k) {
    const size_t i = d.order()[k];
    ASSERT_LT(i, c.size());
    EXPECT_FALSE(seen[i]);
    seen[i] = true;
    const auto a = static_cast<Eigen::Index>(k), b = static_cast<Eigen::Index>(i);
    EXPECT_EQ(r.positions.row(a), c.positions.row(b));
    EXPECT_EQ(r.rotations.row(a), c.rotations.row(b));
    EXPECT_EQ(r.log_scales.row(a), c.log_scales.row(b));
    EXPECT_EQ(r.sh_rest.row(a), c.sh_rest.row(b));
    EXPECT_EQ(r.normals.row(a), c.normals.row(b));
    EXPECT_EQ(r.opacity_logits[a], c.opacity_logits[b]);
    int id;
    std::memcpy(&id, r.extras[0].bytes.data() + 4 * k, 4);
    EXPECT_EQ(static_cast<size_t>(id), i);
    if (k > 0) {
      step_sorted += (r.positions.row(a) - r.positions.row(a - 1)).norm();
      step_input += (c.positions.row(a) - c.positions.row(a - 1)).norm();
    }
  }
  EXPECT_LT(step_sorted, 0.25 * step_input);  // neighbours in the order are neighbours in space
  EXPECT_THROW(d.reorder(test::random_cloud(3, 0, 1)), InputError);
}

TEST(SplatDeformer, BadSplatsGetNaNCovarianceAndBadCentresThrow) {
  SplatCloud c = test::random_cloud(20, 0, 2);
  c.log_scales(4, 1) = std::numeric_limits<float>::quiet_NaN();
  const SplatDeformer d(c);
  for (size_t k = 0; k < d.size(); ++k) {
    float s[6];
    d.rest_covariance(k, s);
    EXPECT_EQ(std::isnan(s[0]), d.order()[k] == 4) << "row " << k;
  }
  DeformationField field;
  field.add_layer(layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.8), 0));
  c.positions(7, 2) = std::numeric_limits<float>::infinity();
  const SplatDeformer bad(c);
  DeformedSplatGeometry g;
  EXPECT_THROW(bad.update(field, {0.0, 0.0}, g), InputError);
}

}  // namespace
}  // namespace anamorph
