// Lift of 2D warps to 3D: full Jacobian vs finite differences, identity, alignment, depth gate.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/grid_affine_warp.h"
#include "anamorph/field/lift.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

using test::fd_jacobian;
using test::rel_err;

std::vector<std::shared_ptr<const Warp2D>> smooth_warps() {
  Eigen::Matrix2d a;
  a << 1.1, 0.2, -0.15, 0.9;
  return {std::make_shared<AffineWarp>(a, Eigen::Vector2d(12.0, -7.0)),
          std::make_shared<RadialBulgeWarp>(Eigen::Vector2d(210, 190), 80.0, 0.4),
          std::make_shared<SwirlWarp>(Eigen::Vector2d(190, 205), 90.0, 0.8),
          std::make_shared<BumpWarp>(Eigen::Vector2d(200, 200), 70.0, Eigen::Vector2d(25, -18))};
}

TEST(Warp2D, AnalyticJacobiansMatchFiniteDifferences) {
  for (const auto& w : smooth_warps())
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector2d q(120 + 9.3 * i, 300 - 7.7 * i);
      Eigen::Matrix2d j, fd;
      w->map(q, &j);
      const double h = 1e-4;
      for (int c = 0; c < 2; ++c) {
        Eigen::Vector2d e = Eigen::Vector2d::Zero();
        e[c] = h;
        fd.col(c) = (w->map(q + e, nullptr) - w->map(q - e, nullptr)) / (2 * h);
      }
      EXPECT_LT((j - fd).norm(), 1e-7) << "q=" << q.transpose();
      // map_batch agrees with map
      double out[2], jb[4];
      w->map_batch(q.data(), 1, out, jb);
      const Eigen::Vector2d m = w->map(q, nullptr);
      EXPECT_DOUBLE_EQ(out[0], m.x());
      EXPECT_DOUBLE_EQ(jb[1], j(0, 1));
    }
}

TEST(Warp2D, LocalWarpsAreIdentityFarAway) {
  const BumpWarp bump({200, 200}, 30.0, {40, 40});
  const SwirlWarp swirl({200, 200}, 30.0, 1.0);
  const Eigen::Vector2d far(200 + 400, 200);
  EXPECT_LT((bump.map(far, nullptr) - far).norm(), 1e-12);
  EXPECT_LT((swirl.map(far, nullptr) - far).norm(), 1e-12);
}

TEST(GridAffineWarp, ReproducesTabulatedMapAndIsContinuous) {
  const SwirlWarp swirl({200, 200}, 80.0, 0.6);
  const auto grid = GridAffineWarp::from_function(
      0, 0, 4.0, 100, 100, [&](const Eigen::Vector2d& q) { return swirl.map(q, nullptr); });
  // Exact at vertices (up to the float table), close in between (piecewise-linear interpolation).
  EXPECT_LT((grid.map({40, 44}, nullptr) - swirl.map({40, 44}, nullptr)).norm(), 1e-4);
  EXPECT_LT((grid.map({201.3, 198.7}, nullptr) - swirl.map({201.3, 198.7}, nullptr)).norm(), 0.05);
  // Continuous across a diagonal, a cell edge and the domain border; Jacobian = the triangle's A.
  for (const Eigen::Vector2d& q : {Eigen::Vector2d(202, 202), Eigen::Vector2d(204, 201.3),
                                   Eigen::Vector2d(400, 150), Eigen::Vector2d(0, 0)}) {
    const Eigen::Vector2d e(1e-7, 3e-8);
    EXPECT_LT((grid.map(q + e, nullptr) - grid.map(q - e, nullptr)).norm(), 1e-4) << q.transpose();
  }
  Eigen::Matrix2d j;
  const Eigen::Vector2d q(201.1, 203.7);
  grid.map(q, &j);
  const Eigen::Vector2d d(1e-3, -2e-3);
  EXPECT_LT((grid.map(q + d, nullptr) - grid.map(q, nullptr) - j * d).norm(), 1e-10);
  // Outside the domain: translation of the clamped point's displacement, Jacobian consistent.
  const Eigen::Vector2d o(450, 210);
  grid.map(o, &j);
  EXPECT_LT((grid.map(o + d, nullptr) - grid.map(o, nullptr) - j * d).norm(), 1e-10);
  EXPECT_THROW(GridAffineWarp(0, 0, 0.0, 2, 2, std::vector<double>(18, 0.0)), InputError);
  EXPECT_THROW(GridAffineWarp(0, 0, 1.0, 2, 2, std::vector<double>(5, 0.0)), InputError);
}

TEST(Lift, JacobianMatchesFiniteDifferences) {
  const Camera cam = make_orbit_camera({0.3, 0.2}, test::test_orbit());
  const auto pts = test::random_ball(40, 0.9, 7);
  for (const auto& w : smooth_warps())
    for (const auto& pw : pts) {
      const Eigen::Vector3d pc = cam.to_camera(pw);
      Eigen::Matrix3d j;
      lift_camera_ungated(*w, cam, pc, &j);
      const Eigen::Matrix3d fd =
          fd_jacobian([&](const Eigen::Vector3d& x) { return lift_camera_ungated(*w, cam, x, nullptr); }, pc);
      EXPECT_LT(rel_err(j, fd), 1e-6);
      // World form
      Eigen::Matrix3d jw;
      LayerDepth depth;
      lift_world(*w, cam, depth, pw, &jw);
      const Eigen::Matrix3d fdw =
          fd_jacobian([&](const Eigen::Vector3d& x) { return lift_world(*w, cam, depth, x, nullptr); }, pw);
      EXPECT_LT(rel_err(jw, fdw), 1e-6);
    }
}

TEST(Lift, DepthTermsAreNotDropped) {
  // A translation φ(q) = q + t has Dφ = I, yet Φ moves points by z·t/f: ∂Φ/∂z ≠ e_z.
  const Camera cam = make_orbit_camera({0.0, 0.0}, test::test_orbit());
  const AffineWarp shift(Eigen::Matrix2d::Identity(), Eigen::Vector2d(20, 0));
  Eigen::Matrix3d j;
  lift_camera_ungated(shift, cam, {0.1, 0.2, 3.0}, &j);
  EXPECT_NEAR(j(0, 2), 20.0 / cam.fx, 1e-12);
}

TEST(Lift, IdentityWarpGivesIdentity) {
  const Camera cam = make_orbit_camera({-1.0, 0.4}, test::test_orbit());
  const AffineWarp id(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
  LayerDepth depth;
  for (const auto& p : test::random_ball(50, 1.0, 3)) {
    Eigen::Matrix3d j;
    const Eigen::Vector3d out = lift_world(id, cam, depth, p, &j);
    EXPECT_LT((out - p).norm(), 1e-12);
    EXPECT_LT((j - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(Lift, ProjectsOntoWarpedPixel) {
  const Camera cam = make_orbit_camera({0.7, -0.3}, test::test_orbit());
  LayerDepth depth;
  for (const auto& w : smooth_warps())
    for (const auto& p : test::random_ball(50, 1.0, 11)) {
      const Eigen::Vector2d target = w->map(cam.project(p), nullptr);
      EXPECT_LT((cam.project(lift_world(*w, cam, depth, p, nullptr)) - target).norm(), 1e-9);
      // Depth is kept.
      EXPECT_NEAR(cam.to_camera(lift_world(*w, cam, depth, p, nullptr)).z(), cam.to_camera(p).z(), 1e-12);
    }
}

TEST(Lift, DepthGateIsContinuousAndInJacobian) {
  const Camera cam = make_orbit_camera({0.0, 0.0}, test::test_orbit());
  const BumpWarp bump({200, 200}, 150.0, {30, 10});
  LayerDepth depth;
  depth.use_range = true;
  depth.near = 2.8;
  depth.far = 3.1;
  depth.falloff = 0.2;
  // Points inside, in both ramps, outside and near / behind the camera.
  for (double z : {2.9, 2.7, 3.2, 3.25, 2.65, 3.5, 2.0, 0.5, 0.005, -1.0}) {
    const Eigen::Vector3d pc(0.05, -0.04, z);
    Eigen::Matrix3d j;
    const Eigen::Vector3d out = lift_camera(bump, cam, depth, pc, &j);
    const Eigen::Matrix3d fd = fd_jacobian(
        [&](const Eigen::Vector3d& x) { return lift_camera(bump, cam, depth, x, nullptr); }, pc, 1e-6);
    EXPECT_LT(rel_err(j, fd), 1e-6) << "z=" << z;
    if (z < 2.6 || z > 3.3) {
      EXPECT_EQ(out, pc) << "outside the range a point is left alone";
    }
  }
  // The gate is 1 inside, 0 outside, C¹ at the ramp ends.
  EXPECT_DOUBLE_EQ(depth_gate(depth, 2.95), 1.0);
  EXPECT_DOUBLE_EQ(depth_gate(depth, 3.31), 0.0);
  double dg = 1;
  EXPECT_NEAR(depth_gate(depth, 2.8 - 1e-9, &dg), 1.0, 1e-8);
  EXPECT_NEAR(dg, 0.0, 1e-6);
  // Near the camera: g → 0 as z → min_depth, so Φ − p → 0 continuously.
  LayerDepth clip;
  const Eigen::Vector3d near_pt(0.001, 0.0, clip.min_depth + 1e-6);
  EXPECT_LT((lift_camera(bump, cam, clip, near_pt, nullptr) - near_pt).norm(), 1e-9);
}

TEST(Lift, BadDepthSettingsThrow) {
  LayerDepth d;
  d.min_depth = 0.0;
  EXPECT_THROW(validate_depth(d), InputError);
  d = {};
  d.use_range = true;
  d.near = 2;
  d.far = 1;
  EXPECT_THROW(validate_depth(d), InputError);
  d.far = 3;
  d.falloff = -1;
  EXPECT_THROW(validate_depth(d), InputError);
  d.falloff = std::nan("");
  EXPECT_THROW(validate_depth(d), InputError);
}

}  // namespace
}  // namespace anamorph
