// Up axes: turning a model to Y-up and back. "-y" is undone bit for bit; colours follow the rotation
// (colour in d after = colour in Rᵀd before), covariances are RΣRᵀ, meshes and normals turn too.
#include <gtest/gtest.h>

#include <random>

#include "anamorph/core/error.h"
#include "anamorph/model/up_axis.h"

namespace anamorph {
namespace {

Model random_model(unsigned seed) {
  Model m;
  SplatCloud& c = m.splats;
  const size_t n = 200;
  c.resize(n, 3, true);
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    c.positions.row(r) << g(rng), g(rng), g(rng);
    c.log_scales.row(r) << g(rng) - 3, g(rng) - 3, g(rng) - 3;
    c.rotations.row(r) << 2 * g(rng), g(rng), g(rng), g(rng);
    c.opacity_logits[r] = g(rng);
    c.sh_dc.row(r) << g(rng), g(rng), g(rng);
    for (Eigen::Index k = 0; k < c.sh_rest.cols(); ++k) c.sh_rest(r, k) = 0.3f * g(rng);
    c.normals.row(r) = Eigen::RowVector3f(g(rng), g(rng), g(rng)).normalized();
  }
  TriMesh t;
  t.vertices = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>::Random(5, 3);
  t.normals = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>::Random(5, 3);
  t.faces.resize(1, 3);
  t.faces << 0, 1, 2;
  m.meshes.push_back(t);
  return m;
}

TEST(Orient, ParsesAndNames) {
  EXPECT_EQ(parse_up_axis("-Y"), UpAxis::kMinusY);
  EXPECT_EQ(parse_up_axis("y"), UpAxis::kPlusY);
  EXPECT_EQ(parse_up_axis("+z"), UpAxis::kPlusZ);
  EXPECT_EQ(up_axis_name(UpAxis::kMinusY), "-y");
  EXPECT_THROW(parse_up_axis("x"), InputError);
  for (UpAxis u : {UpAxis::kPlusY, UpAxis::kMinusY, UpAxis::kPlusZ}) {
    const Eigen::Matrix3f r = up_axis_rotation(u);
    EXPECT_LT((r * r.transpose() - Eigen::Matrix3f::Identity()).norm(), 1e-7f);
    EXPECT_FLOAT_EQ(r.determinant(), 1.f);
  }
  // The file's up direction becomes +Y.
  EXPECT_EQ(up_axis_rotation(UpAxis::kMinusY) * Eigen::Vector3f(0, -1, 0), Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(up_axis_rotation(UpAxis::kPlusZ) * Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, 1, 0));
}

TEST(Orient, MinusYRoundTripIsBitExact) {
  const Model a = random_model(1);
  Model b = a;
  to_y_up(b, UpAxis::kMinusY);
  EXPECT_NE(b.splats.positions, a.splats.positions);
  from_y_up(b, UpAxis::kMinusY);
  EXPECT_EQ(b.splats.positions, a.splats.positions);
  EXPECT_EQ(b.splats.rotations, a.splats.rotations);
  EXPECT_EQ(b.splats.sh_rest, a.splats.sh_rest);
  EXPECT_EQ(b.splats.normals, a.splats.normals);
  EXPECT_EQ(b.splats.log_scales, a.splats.log_scales);
  EXPECT_EQ(b.meshes[0].vertices, a.meshes[0].vertices);
  EXPECT_EQ(b.meshes[0].normals, a.meshes[0].normals);
}

TEST(Orient, ColoursCovariancesAndPointsFollowTheRotation) {
  std::mt19937 rng(4);
  std::normal_distribution<float> g;
  for (UpAxis u : {UpAxis::kMinusY, UpAxis::kPlusZ}) {
    const Eigen::Matrix3f R = up_axis_rotation(u);
    const Model a = random_model(2);
    Model b = a;
    to_y_up(b, u);
    for (size_t i = 0; i < a.splats.size(); i += 7) {
      const auto r = static_cast<Eigen::Index>(i);
      EXPECT_LT((b.splats.positions.row(r).transpose() - R * a.splats.positions.row(r).transpose()).norm(),
                1e-6f);
      EXPECT_LT((b.splats.covariance(i) - R * a.splats.covariance(i) * R.transpose()).norm(),
                1e-5f * a.splats.covariance(i).norm());
      EXPECT_FLOAT_EQ(b.splats.rotations.row(r).norm(),
                      a.splats.rotations.row(r).norm());  // stored length kept
      const Eigen::Vector3f d = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
      EXPECT_LT((b.splats.color(i, d) - a.splats.color(i, R.transpose() * d)).norm(), 1e-5f)
          << up_axis_name(u);
    }
    Model c = b;
    from_y_up(c, u);
    EXPECT_LT((c.splats.sh_rest - a.splats.sh_rest).cwiseAbs().maxCoeff(), 1e-5f);
    EXPECT_LT((c.meshes[0].vertices - a.meshes[0].vertices).cwiseAbs().maxCoeff(), 1e-6f);
  }
}

}  // namespace
}  // namespace anamorph
