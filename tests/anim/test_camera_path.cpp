// Camera poses and path interpolation: orbit poses are make_orbit_camera's bit for bit, look-at poses
// agree with it, keys are hit exactly, smooth paths have continuous velocity, step paths step.
#include <gtest/gtest.h>

#include <cmath>

#include "anamorph/anim/camera_path.h"
#include "anamorph/core/error.h"

using namespace anamorph;

namespace {

void expect_same_camera(const Camera& a, const Camera& b, double tol) {
  EXPECT_LE((a.R - b.R).cwiseAbs().maxCoeff(), tol);
  EXPECT_LE((a.t - b.t).cwiseAbs().maxCoeff(), tol);
  EXPECT_NEAR(a.fx, b.fx, tol * std::max(1.0, b.fx));
  EXPECT_NEAR(a.fy, b.fy, tol * std::max(1.0, b.fy));
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
}

OrbitParams params() {
  OrbitParams p;
  p.target = {0.1, 0.2, -0.3};
  p.radius = 2.5;
  p.fov_y = deg_to_rad(40.0);
  p.width = 120;
  p.height = 90;
  return p;
}

}  // namespace

TEST(CameraPose, OrbitPoseIsTheOrbitCameraBitForBit) {
  for (const OrbitView v : {OrbitView{0.3, 0.2}, OrbitView{-2.0, -0.7}, OrbitView{3.1, 1.5707963267948966}}) {
    const Camera want = make_orbit_camera(v, params());
    const Camera got = camera_at(orbit_pose(v, params()), params().width, params().height);
    EXPECT_EQ(got.R, want.R);
    EXPECT_EQ(got.t, want.t);
    EXPECT_EQ(got.fx, want.fx);
    EXPECT_EQ(got.fy, want.fy);
    expect_same_camera(got, want, 0.0);
  }
}

TEST(CameraPose, LookAtWithUpYIsTheOrbitCamera) {
  for (const OrbitView v : {OrbitView{0.3, 0.2}, OrbitView{-2.0, -0.7}, OrbitView{1.0, 0.0}}) {
    const OrbitParams p = params();
    const Camera want = make_orbit_camera(v, p);
    const CameraPose pose = look_at_pose(want.eye(), p.target, {0, 1, 0}, p.fov_y);
    expect_same_camera(camera_at(pose, p.width, p.height), want, 1e-9);
  }
  EXPECT_THROW(look_at_pose({1, 1, 1}, {1, 1, 1}, {0, 1, 0}, 0.5), InputError);
  // Straight down along up: still a rotation.
  const CameraPose down = look_at_pose({0, 3, 0}, {0, 0, 0}, {0, 1, 0}, 0.5);
  EXPECT_NEAR(down.rotation.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((down.rotation.row(2).transpose() - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, 1e-12);
}

namespace {

// Keys around the origin, unevenly spaced in time and space, looking at moving targets.
CameraPath smooth_path() {
  CameraPath path;
  path.source = "'test'";
  const double times[] = {0.0, 0.7, 1.1, 2.5, 3.0};
  const Eigen::Vector3d eyes[] = {{3, 0.5, 0}, {2, 1, 2}, {0, 0.2, 3}, {-2.5, 1.5, 1}, {-3, 0.4, -0.5}};
  for (int i = 0; i < 5; ++i)
    path.keys.push_back(
        {times[i], look_at_pose(eyes[i], Eigen::Vector3d(0.1 * i, 0, 0), {0, 1, 0}, deg_to_rad(40 + 5 * i))});
  path.fps = 10;
  return path;
}

}  // namespace

TEST(CameraPath, KeysAreHitExactly) {
  for (auto mode : {PathInterpolation::kSmooth, PathInterpolation::kLinear, PathInterpolation::kStep}) {
    CameraPath path = smooth_path();
    path.interpolation = mode;
    validate_camera_path(path);
    for (const CameraKey& k : path.keys) {
      const CameraPose p = path.pose_at(k.t);
      EXPECT_EQ(p.eye, k.pose.eye);
      EXPECT_EQ(p.rotation, k.pose.rotation);
      EXPECT_EQ(p.fov_y, k.pose.fov_y);
    }
    // Clamped outside the keys' span.
    EXPECT_EQ(path.pose_at(-1).eye, path.keys.front().pose.eye);
    EXPECT_EQ(path.pose_at(99).eye, path.keys.back().pose.eye);
  }
}

TEST(CameraPath, SmoothIsC1AndLooksAtItsTarget) {
  const CameraPath path = smooth_path();
  const double h = 1e-5;
  for (size_t i = 1; i + 1 < path.keys.size(); ++i) {
    const double t = path.keys[i].t;
    const Eigen::Vector3d left = (path.pose_at(t).eye - path.pose_at(t - h).eye) / h;
    const Eigen::Vector3d right = (path.pose_at(t + h).eye - path.pose_at(t).eye) / h;
    EXPECT_LT((left - right).norm(), 1e-3 * std::max(1.0, left.norm())) << "key " << i;
    EXPECT_GT(left.norm(), 0.1);
  }
  // Between keys: a rotation looking at the interpolated target; the fov is linear.
  for (double t = 0.05; t < 3.0; t += 0.1) {
    const CameraPose p = path.pose_at(t);
    ASSERT_TRUE(p.target);
    EXPECT_NEAR(p.rotation.determinant(), 1.0, 1e-9);
    const Eigen::Vector3d f = (*p.target - p.eye).normalized();
    EXPECT_LT((p.rotation.row(2).transpose() - f).norm(), 1e-9);
    EXPECT_GT(p.fov_y, deg_to_rad(40) - 1e-12);
    EXPECT_LT(p.fov_y, deg_to_rad(60) + 1e-12);
  }
}

TEST(CameraPath, SmoothThroughCollinearEvenKeysIsTheLine) {
  CameraPath path;
  for (int i = 0; i < 4; ++i)
    path.keys.push_back({double(i), look_at_pose({double(i), 0, 5}, {double(i), 0, 0}, {0, 1, 0}, 0.7)});
  for (double t = 0; t <= 3; t += 0.125) {
    const CameraPose p = path.pose_at(t);
    EXPECT_NEAR(p.eye.x(), t, 1e-12);
    EXPECT_NEAR(p.eye.y(), 0, 1e-12);
    EXPECT_NEAR(p.eye.z(), 5, 1e-12);
  }
}

TEST(CameraPath, StepHoldsEachKey) {
  CameraPath path = smooth_path();
  path.interpolation = PathInterpolation::kStep;
  EXPECT_EQ(path.pose_at(0.69).eye, path.keys[0].pose.eye);
  EXPECT_EQ(path.pose_at(0.7).eye, path.keys[1].pose.eye);
  EXPECT_EQ(path.pose_at(1.0).eye, path.keys[1].pose.eye);
  EXPECT_EQ(path.pose_at(2.99).rotation, path.keys[3].pose.rotation);
}

TEST(CameraPath, LinearSlerpsTheRotation) {
  CameraPath path;
  path.interpolation = PathInterpolation::kLinear;
  path.keys.push_back({0.0, look_at_pose({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0.7)});
  path.keys.push_back({1.0, look_at_pose({3, 0, 0}, {0, 0, 0}, {0, 1, 0}, 0.9)});
  const CameraPose mid = path.pose_at(0.5);
  EXPECT_NEAR((mid.eye - Eigen::Vector3d(1.5, 0, 1.5)).norm(), 0, 1e-12);
  EXPECT_NEAR(mid.fov_y, 0.8, 1e-12);
  // Halfway between looking down −z and down −x: looking down −(x + z)/√2.
  EXPECT_LT((mid.rotation.row(2).transpose() - Eigen::Vector3d(-1, 0, -1).normalized()).norm(), 1e-12);
}

TEST(CameraPath, FrameCountAndTimes) {
  CameraPath path = smooth_path();  // last key at 3 s, 10 fps
  EXPECT_EQ(path.frame_count(), 31);
  EXPECT_DOUBLE_EQ(path.frame_time(12), 1.2);
  path.frames = 5;
  EXPECT_EQ(path.frame_count(), 5);
  CameraPath still;
  still.keys.push_back({0.0, look_at_pose({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 0.7)});
  EXPECT_EQ(still.frame_count(), 1);
  EXPECT_EQ(still.pose_at(0.3).eye, still.keys[0].pose.eye);  // a one-key path is a still
}

TEST(CameraPath, ValidationNamesTheKey) {
  auto message = [](const CameraPath& p) {
    try {
      validate_camera_path(p);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CameraPath p = smooth_path();
  EXPECT_EQ(message(p), "");
  p.keys[2].t = 0.5;
  EXPECT_NE(message(p).find("'test': key 2: times must increase"), std::string::npos) << message(p);
}

TEST(CameraPath, ValidationRefusesBadPoses) {
  auto fails_with = [](CameraPath p, const std::string& what) {
    try {
      validate_camera_path(p);
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no error, expected " << what;
  };
  CameraPath p = smooth_path();
  CameraPath empty = p;
  empty.keys.clear();
  fails_with(empty, "'test': no frames");
  CameraPath scaled = p;
  scaled.keys[1].pose.rotation *= 1.1;
  fails_with(scaled, "key 1: camera rotation is not rigid");
  CameraPath mirrored = p;
  mirrored.keys[3].pose.rotation.row(0) *= -1;
  fails_with(mirrored, "key 3: camera rotation is not rigid");
  CameraPath nan = p;
  nan.keys[4].pose.eye.x() = std::nan("");
  fails_with(nan, "key 4: camera is not finite");
  CameraPath wide = p;
  wide.keys[0].pose.fov_y = deg_to_rad(180);
  fails_with(wide, "key 0: field of view must lie in (0, 180)");
}
