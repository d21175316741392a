// Orbit camera conventions: optical axis → image centre, azimuth 90° sees the +X side, round trips.
#include <gtest/gtest.h>

#include <numbers>

#include "anamorph/core/camera.h"
#include "anamorph/core/error.h"

using namespace anamorph;

TEST(Camera, OpticalAxisProjectsToImageCentre) {
  const OrbitParams p{.target = {0.3, -0.2, 0.5}, .radius = 2.5, .width = 640, .height = 480};
  for (double az : {-170.0, -45.0, 0.0, 30.0, 90.0, 180.0})
    for (double el : {-80.0, -20.0, 0.0, 45.0, 89.0}) {
      const Camera c = make_orbit_camera({deg_to_rad(az), deg_to_rad(el)}, p);
      const Eigen::Vector2d uv = c.project(p.target);
      EXPECT_NEAR(uv.x(), 320.0, 1e-9);
      EXPECT_NEAR(uv.y(), 240.0, 1e-9);
      EXPECT_NEAR((c.eye() - p.target).norm(), 2.5, 1e-12);
      EXPECT_NEAR(c.to_camera(p.target).z(), 2.5, 1e-12);
      EXPECT_NEAR((c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
      EXPECT_NEAR(c.R.determinant(), 1.0, 1e-12);
    }
}

TEST(Camera, AzimuthZeroSeesFrontAndNinetySeesSide) {
  const OrbitParams p{.radius = 3.0};
  const Camera front = make_orbit_camera({0.0, 0.0}, p);
  EXPECT_NEAR((front.eye() - Eigen::Vector3d(0, 0, 3)).norm(), 0.0, 1e-12);
  const Camera side = make_orbit_camera({std::numbers::pi / 2, 0.0}, p);
  EXPECT_NEAR((side.eye() - Eigen::Vector3d(3, 0, 0)).norm(), 0.0, 1e-12);
  // From the side the +Z (front) of the model lies on the image's left: camera x = right = −Z.
  EXPECT_LT(side.project(Eigen::Vector3d(0, 0, 0.5)).x(), 200.0);
  // Y is up in the world and down in the image.
  EXPECT_LT(front.project(Eigen::Vector3d(0, 0.5, 0)).y(), 200.0);
  EXPECT_GT(front.project(Eigen::Vector3d(0.5, 0, 0)).x(), 200.0);
  const Camera top = make_orbit_camera({0.0, std::numbers::pi / 2}, p);
  EXPECT_NEAR((top.eye() - Eigen::Vector3d(0, 3, 0)).norm(), 0.0, 1e-12);
}

TEST(Camera, UnprojectInvertsProject) {
  const Camera c = make_orbit_camera({0.7, 0.3}, OrbitParams{});
  const Eigen::Vector3d pc(0.2, -0.1, 2.2);
  const Eigen::Vector2d uv = c.project_camera(pc);
  EXPECT_NEAR((c.unproject(uv, pc.z()) - pc).norm(), 0.0, 1e-12);
  const Eigen::Vector3d pw(0.1, 0.4, -0.3);
  EXPECT_NEAR((c.to_world(c.to_camera(pw)) - pw).norm(), 0.0, 1e-12);
}

TEST(Camera, FieldOfViewSetsFocalLength) {
  const Camera c = make_orbit_camera({}, OrbitParams{.fov_y = deg_to_rad(90.0), .width = 400, .height = 300});
  EXPECT_NEAR(c.fy, 150.0, 1e-9);
  EXPECT_NEAR(c.fx, 150.0, 1e-9);
}

TEST(Camera, RejectsBadParameters) {
  EXPECT_THROW(make_orbit_camera({}, OrbitParams{.radius = 0.0}), InputError);
  EXPECT_THROW(make_orbit_camera({}, OrbitParams{.width = 0}), InputError);
  EXPECT_THROW(make_orbit_camera({}, OrbitParams{.fov_y = 0.0}), InputError);
  EXPECT_THROW(make_orbit_camera({std::nan(""), 0.0}, OrbitParams{}), InputError);
  EXPECT_THROW(make_orbit_camera({0.0, 2.0}, OrbitParams{}), InputError);
}

TEST(Camera, WrapAngle) {
  EXPECT_NEAR(wrap_angle(3 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(-std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5 - 4 * std::numbers::pi), 0.5, 1e-12);
}
