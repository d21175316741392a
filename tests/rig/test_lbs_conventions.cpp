// Linear blend skinning's conventions pinned to numbers worked out by hand (not recomputed with the
// code under test): image coordinates with y down, a positive rotation turns +x towards +y (clockwise
// on screen), T(x) = R(θ)(x − c) + c + t; through handle_transform, a one-handle rig's skinned
// vertices, and its RigWarp (map and Jacobian).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

namespace anamorph {
namespace {

constexpr double kPi = std::numbers::pi;

void expect_point(const Eigen::Vector2d& got, double x, double y, double tol, const char* what) {
  EXPECT_NEAR(got.x(), x, tol) << what;
  EXPECT_NEAR(got.y(), y, tol) << what;
}

TEST(LbsConventions, HandleTransformTurnsClockwiseOnScreen) {
  RigHandle h;
  h.rest = {100, 50};
  h.rotation = kPi / 2;
  // +90°: right of the centre goes below it (y down), below goes left, left goes above, above goes right.
  expect_point(handle_transform(h, {110, 50}), 100, 60, 1e-12, "right -> below");
  expect_point(handle_transform(h, {100, 60}), 90, 50, 1e-12, "below -> left");
  expect_point(handle_transform(h, {90, 50}), 100, 40, 1e-12, "left -> above");
  expect_point(handle_transform(h, {100, 40}), 110, 50, 1e-12, "above -> right");
  expect_point(handle_transform(h, {100, 50}), 100, 50, 1e-12, "the centre stays");
  // +30°: (c.x + 10, c.y) → (c.x + 10·cos 30°, c.y + 10·sin 30°) = (108.6602540378, 55).
  h.rotation = kPi / 6;
  expect_point(handle_transform(h, {110, 50}), 108.66025403784439, 55, 1e-12, "+30 degrees");
  // −90° turns the other way: right of the centre goes above it.
  h.rotation = -kPi / 2;
  expect_point(handle_transform(h, {110, 50}), 100, 40, 1e-12, "-90 degrees");
  // Rotation about the rest position, then the translation: +90° and t = (5, −3).
  h.rotation = kPi / 2;
  h.translation = {5, -3};
  expect_point(handle_transform(h, {110, 50}), 105, 57, 1e-12, "+90 degrees then (5, -3)");
  expect_point(handle_transform(h, {100, 50}), 105, 47, 1e-12, "the centre only translates");
}

// A rig with one handle at the centre of an ellipse: every weight is 1, so the skinned mesh and the
// warp are the handle's rigid motion everywhere inside the silhouette.
Rig one_handle_rig() {
  OrbitParams cam;
  cam.width = 400;
  cam.height = 400;
  return build_rig(test::ellipse_mask(), {}, cam, {{200, 200}});
}

TEST(LbsConventions, OneRotatedHandleThroughTheRigAndItsWarp) {
  Rig rig = one_handle_rig();
  ASSERT_EQ(rig.handles.size(), 1u);
  // The hand-written numbers below assume the handle sits exactly at (200, 200).
  ASSERT_NEAR(rig.handles[0].rest.x(), 200, 1e-12);
  ASSERT_NEAR(rig.handles[0].rest.y(), 200, 1e-12);
  rig.handles[0].rotation = kPi / 2;
  rig.handles[0].translation = {5, -3};
  // Skinned vertices: the vertex at the handle moves by t only.
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  expect_point(X.row(rig.handles[0].vertex).transpose(), 205, 197, 1e-9, "handle vertex");
  // Every vertex: (x, y) → (200 − (y − 200) + 5, 200 + (x − 200) − 3) = (405 − y, x − 3).
  double worst = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double x = rig.mesh.vertices(i, 0), y = rig.mesh.vertices(i, 1);
    worst = std::max(worst, (X.row(i) - Eigen::RowVector2d(405 - y, x - 3)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-9);

  const RigWarp warp(rig);
  Eigen::Matrix2d J;
  // (c.x + 10, c.y) = (210, 200) → rotated +90° to (200, 210), then translated: (205, 207).
  expect_point(warp.map({210, 200}, &J), 205, 207, 1e-9, "warp: right of the handle");
  // Dφ = R(+90°) = [[0, −1], [1, 0]]: ∂x'/∂y = −1, ∂y'/∂x = +1.
  EXPECT_NEAR(J(0, 0), 0, 1e-9);
  EXPECT_NEAR(J(0, 1), -1, 1e-9);
  EXPECT_NEAR(J(1, 0), 1, 1e-9);
  EXPECT_NEAR(J(1, 1), 0, 1e-9);
  // (200, 190), above the handle on screen, goes to its right: (210, 200) + (5, −3).
  expect_point(warp.map({200, 190}, nullptr), 215, 197, 1e-9, "warp: above the handle");
  // The float path the field uses agrees (displacements φ(q) − q).
  const float qx[2] = {210.f, 200.f}, qy[2] = {200.f, 190.f};
  float dx[2], dy[2], jac[8];
  warp.displacement_batch(qx, qy, 2, dx, dy, jac, 2);  // jac: J00 J00 | J01 J01 | J10 J10 | J11 J11
  EXPECT_NEAR(dx[0], -5.f, 1e-3f);                     // 205 − 210
  EXPECT_NEAR(dy[0], 7.f, 1e-3f);                      // 207 − 200
  EXPECT_NEAR(dx[1], 15.f, 1e-3f);                     // 215 − 200
  EXPECT_NEAR(dy[1], 7.f, 1e-3f);                      // 197 − 190
  EXPECT_NEAR(jac[2], -1.f, 1e-5f);                    // J01 of point 0
  EXPECT_NEAR(jac[4], 1.f, 1e-5f);                     // J10 of point 0
}

TEST(LbsConventions, TranslationAloneAndNegativeAngle) {
  Rig rig = one_handle_rig();
  ASSERT_NEAR((rig.handles[0].rest - Eigen::Vector2d(200, 200)).norm(), 0, 1e-12);
  rig.handles[0].translation = {12, -7};
  RigWarp warp(rig);
  expect_point(warp.map({230, 210}, nullptr), 242, 203, 1e-9, "translation only");
  // −90° (counter-clockwise on screen): (210, 200) → (200, 190), then + (12, −7).
  rig.handles[0].rotation = -kPi / 2;
  warp.set_pose(rig);
  expect_point(warp.map({210, 200}, nullptr), 212, 183, 1e-9, "-90 degrees then (12, -7)");
}

}  // namespace
}  // namespace anamorph
