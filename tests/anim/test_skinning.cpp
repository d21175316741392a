// Linear blend skinning against hand-computed poses and the glTF 2.0 sampler definitions.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "anamorph/anim/skinning.h"
#include "anamorph/core/error.h"
#include "skin_test_helpers.h"

namespace anamorph {
namespace {

constexpr double kPi = std::numbers::pi;

// Two joints: "root" at the origin, "tip" one unit up; the clip bends the tip 90° about +z in 1 s.
Character bend() {
  Character c;
  c.skeleton.joints = {Joint{.name = "root"}, Joint{.name = "tip", .parent = 0, .translation = {0, 1, 0}}};
  c.skeleton.inverse_bind = {Eigen::Matrix4d::Identity(), test::translation({0, -1, 0})};
  const double h = std::sin(kPi / 4);
  const ClipChannel ch{.joint = 1,
                       .path = ClipPath::kRotation,
                       .interpolation = ClipInterpolation::kLinear,
                       .times = {0.0, 1.0},
                       .values = {0, 0, 0, 1, 0, 0, h, h}};
  c.clips.push_back(Clip{.name = "bend", .channels = {ch}});
  return c;
}

TriMesh bend_mesh() {
  TriMesh m;
  m.vertices.resize(3, 3);
  m.vertices << 0, 2, 0, 0, 1.5f, 0, 0.1f, 0, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  m.skin = test::empty_skin(3);
  m.skin.joints(0, 0) = 1;
  m.skin.weights(0, 0) = 1.f;  // the tip only
  m.skin.joints(1, 0) = 0;
  m.skin.joints(1, 1) = 1;
  m.skin.weights(1, 0) = 0.5f;
  m.skin.weights(1, 1) = 0.5f;  // half and half
  m.skin.weights(2, 0) = 1.f;   // the root only
  return m;
}

TEST(Skinning, TwoJointBendMatchesHandComputedPose) {
  const Character c = bend();
  const TriMesh m = bend_mesh();
  // Rest pose (and t = 0 of the clip): the bind mesh itself.
  for (const Clip* clip : {static_cast<const Clip*>(nullptr), &c.clips[0]}) {
    const TriMesh p = pose_mesh(m, c, clip, 0.0);
    EXPECT_LT((p.vertices - m.vertices).cwiseAbs().maxCoeff(), 1e-6f);
  }
  // t = 1 (a key): the tip turned 90° about (0,1,0); the half-weighted vertex halfway.
  TriMesh p = pose_mesh(m, c, &c.clips[0], 1.0);
  EXPECT_NEAR(p.vertices(0, 0), -1.f, 1e-6f);
  EXPECT_NEAR(p.vertices(0, 1), 1.f, 1e-6f);
  EXPECT_NEAR(p.vertices(1, 0), -0.25f, 1e-6f);
  EXPECT_NEAR(p.vertices(1, 1), 1.25f, 1e-6f);
  EXPECT_NEAR(p.vertices(2, 0), 0.1f, 1e-7f);
  // t = 0.5: slerp gives exactly 45°.
  p = pose_mesh(m, c, &c.clips[0], 0.5);
  EXPECT_NEAR(p.vertices(0, 0), -std::sin(kPi / 4), 1e-6);
  EXPECT_NEAR(p.vertices(0, 1), 1 + std::cos(kPi / 4), 1e-6);
  // Past the end: clamped to the last key.
  const TriMesh late = pose_mesh(m, c, &c.clips[0], 7.0);
  EXPECT_NEAR(late.vertices(0, 0), -1.f, 1e-6f);
  // Joint frames: the tip's frame maps its own +y to model −x at t = 1.
  const auto world = pose_joints(c.skeleton, &c.clips[0], 1.0);
  EXPECT_LT((world[1].topLeftCorner<3, 3>() * Eigen::Vector3d::UnitY() + Eigen::Vector3d::UnitX()).norm(),
            1e-12);
  EXPECT_LT((world[1].topRightCorner<3, 1>() - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
}

TEST(Skinning, UnskinnedMeshComesBackUnchanged) {
  TriMesh m = bend_mesh();
  m.skin = {};
  const TriMesh p = pose_mesh(m, bend(), &bend().clips[0], 1.0);
  EXPECT_EQ(p.vertices, m.vertices);
}

ClipChannel channel(ClipPath path, ClipInterpolation interp, std::vector<double> times,
                    std::vector<double> values) {
  return ClipChannel{.joint = 0,
                     .path = path,
                     .interpolation = interp,
                     .times = std::move(times),
                     .values = std::move(values)};
}

TEST(Skinning, SamplersFollowGltf) {
  // STEP holds the previous key's value; before the first key the first, after the last the last.
  const auto step =
      channel(ClipPath::kTranslation, ClipInterpolation::kStep, {1, 2, 4}, {1, 0, 0, 2, 0, 0, 3, 0, 0});
  EXPECT_EQ(sample_channel(step, 0.0)[0], 1.0);
  EXPECT_EQ(sample_channel(step, 1.5)[0], 1.0);
  EXPECT_EQ(sample_channel(step, 2.0)[0], 2.0);
  EXPECT_EQ(sample_channel(step, 3.99)[0], 2.0);
  EXPECT_EQ(sample_channel(step, 9.0)[0], 3.0);
  // LINEAR translation: (1 − s)·a + s·b.
  const auto lin = channel(ClipPath::kScale, ClipInterpolation::kLinear, {0, 2}, {1, 2, 3, 3, 2, 1});
  EXPECT_NEAR(sample_channel(lin, 0.5)[0], 1.5, 1e-15);
  EXPECT_NEAR(sample_channel(lin, 0.5)[2], 2.5, 1e-15);
  // LINEAR rotation: slerp, along the shorter arc (the second key stored as −q).
  const double h = std::sin(kPi / 4);
  const auto rot =
      channel(ClipPath::kRotation, ClipInterpolation::kLinear, {0, 1}, {0, 0, 0, 1, 0, -h, 0, -h});
  const Eigen::Vector4d q = sample_channel(rot, 0.5);  // 45° about +y
  EXPECT_NEAR(std::abs(q[1]), std::sin(kPi / 8), 1e-12);
  EXPECT_NEAR(std::abs(q[3]), std::cos(kPi / 8), 1e-12);
  EXPECT_GT(q[1] * q[3], 0.0);
  // A third of the way: 30°, not the normalised lerp's angle.
  const Eigen::Vector4d q3 = sample_channel(rot, 1.0 / 3.0);
  EXPECT_NEAR(2 * std::atan2(std::abs(q3[1]), std::abs(q3[3])), kPi / 6, 1e-12);
  // CUBICSPLINE (in, value, out per key): p(s) = (2s³−3s²+1)v0 + td(s³−2s²+s)b0 + (−2s³+3s²)v1 + td(s³−s²)a1.
  const auto cub = channel(ClipPath::kTranslation, ClipInterpolation::kCubicSpline, {1, 3},
                           {9, 9, 9, 0, 0, 0, 1, 0, 0, /**/ 0, 0, 0, 1, 0, 0, 9, 9, 9});
  const double s = 0.25, td = 2.0;
  const double expect = td * (s * s * s - 2 * s * s + s) * 1.0 + (-2 * s * s * s + 3 * s * s) * 1.0;
  EXPECT_NEAR(sample_channel(cub, 1.5)[0], expect, 1e-14);
  EXPECT_NEAR(sample_channel(cub, 1.5)[1], 0.0, 1e-14);
  EXPECT_EQ(sample_channel(cub, 3.0)[0], 1.0);  // the value, not a tangent
  EXPECT_EQ(sample_channel(cub, 0.0)[0], 0.0);
  // Cubic rotations come back unit.
  const auto cubr = channel(ClipPath::kRotation, ClipInterpolation::kCubicSpline, {0, 1},
                            {0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, /**/ 0, 0, 0, 0, 0, h, 0, h, 0, 0, 0, 0});
  EXPECT_NEAR(sample_channel(cubr, 0.5).norm(), 1.0, 1e-14);
  // Clip duration: the last key over all channels.
  const Clip clip{.name = "c", .channels = {step, lin}};
  EXPECT_EQ(clip.duration(), 4.0);
}

TEST(Skinning, BlendOfIdentitySkinningIsIdentity) {
  const Character c = bend();
  TriMesh m = bend_mesh();
  // Rest pose: every S_j = I, so every blend is I (weights sum to 1).
  const auto s = skinning_matrices(c.skeleton, pose_joints(c.skeleton, nullptr, 0.0));
  std::vector<float> m12;
  blend_transforms(m.skin, s, m12);
  ASSERT_EQ(m12.size(), 36u);
  for (size_t v = 0; v < 3; ++v)
    for (int e = 0; e < 12; ++e)
      EXPECT_NEAR(m12[v * 12 + static_cast<size_t>(e)], (e % 5 == 0) ? 1.f : 0.f, 1e-7f);
  // An out-of-range joint is an error, not a read past the end.
  m.skin.joints(2, 0) = 5;
  EXPECT_THROW(blend_transforms(m.skin, s, m12), InputError);
}

TEST(Skinning, NormalsAreOrthogonalToPosedTangents) {
  // A non-uniformly scaled, rotated joint blended with a translated one: the per-vertex map is affine,
  // the posed normal must be orthogonal to every posed tangent (finite differences of the map).
  Character c;
  c.skeleton.joints = {
      Joint{.name = "a",
            .rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
            .scale = {2.0, 0.5, 1.3}},
      Joint{.name = "b", .translation = {0.3, -0.2, 0.9}}};
  TriMesh m;
  m.vertices.resize(1, 3);
  m.vertices << 0.2f, -0.4f, 0.7f;
  m.faces.resize(0, 3);
  m.normals.resize(1, 3);
  const Eigen::Vector3f n0 = Eigen::Vector3f(0.3f, 0.8f, -0.5f).normalized();
  m.normals.row(0) = n0.transpose();
  m.skin = test::empty_skin(1);
  m.skin.joints(0, 1) = 1;
  m.skin.weights(0, 0) = 0.6f;
  m.skin.weights(0, 1) = 0.4f;
  const TriMesh p = pose_mesh(m, c, nullptr, 0.0);
  const Eigen::Vector3f n = p.normals.row(0).transpose();
  EXPECT_NEAR(n.norm(), 1.f, 1e-6f);
  // Tangents of the bind surface and their images by central differences of the skinning map.
  const Eigen::Vector3f t1 = n0.unitOrthogonal(), t2 = n0.cross(t1);
  const double h = 1e-3;
  for (const Eigen::Vector3f& t : {t1, t2}) {
    TriMesh plus = m, minus = m;
    plus.vertices.row(0) += static_cast<float>(h) * t.transpose();
    minus.vertices.row(0) -= static_cast<float>(h) * t.transpose();
    const Eigen::Vector3f d =
        (pose_mesh(plus, c, nullptr, 0.0).vertices.row(0) - pose_mesh(minus, c, nullptr, 0.0).vertices.row(0))
            .transpose() /
        static_cast<float>(2 * h);
    EXPECT_NEAR(n.dot(d.normalized()), 0.f, 1e-3f);
  }
  // And it points to the same side as the linear part maps the bind normal.
  const auto s = skinning_matrices(c.skeleton, pose_joints(c.skeleton, nullptr, 0.0));
  const Eigen::Matrix3d a = 0.6 * s[0].topLeftCorner<3, 3>() + 0.4 * s[1].topLeftCorner<3, 3>();
  EXPECT_GT(n.cast<double>().dot(a.inverse().transpose() * n0.cast<double>()), 0.0);
}

}  // namespace
}  // namespace anamorph

namespace anamorph {
namespace {

TEST(Skinning, LookUpsByName) {
  const Character c = bend();
  EXPECT_EQ(c.skeleton.find("tip"), 1);
  EXPECT_EQ(c.skeleton.find("nose"), -1);
  EXPECT_EQ(c.find_clip("bend"), 0);
  EXPECT_EQ(c.find_clip("walk"), -1);
  EXPECT_FALSE(c.empty());
  EXPECT_TRUE(Character{}.empty());
  EXPECT_EQ(c.clips[0].duration(), 1.0);
}

}  // namespace
}  // namespace anamorph
