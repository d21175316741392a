// A layer's own camera in the field: B_k follows the viewing camera's direction about the layer's
// target (anamorph/field/field_view.h), the lift uses the layer's camera, and a layer authored from a
// camera INSIDE the scene is finite everywhere, the identity behind and near its camera, continuous
// across its near plane, and still exact at its key view for the points in front.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/field_view.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

std::shared_ptr<const Warp2D> bump() {
  return std::make_shared<BumpWarp>(Eigen::Vector2d(200, 200), 100.0, Eigen::Vector2d(25, -10));
}

// A strong warp everywhere in the image plane (no fall-off): a 6° turn about the centre and a shift.
std::shared_ptr<const Warp2D> turn_and_shift() {
  const double a = deg_to_rad(6.0);
  Eigen::Matrix2d A;
  A << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  const Eigen::Vector2d c(200, 200);
  return std::make_shared<AffineWarp>(A, c - A * c + Eigen::Vector2d(12, -7));
}

// A layer authored about `target` from `radius` at view (az, el), degrees.
FieldLayer layer_about(std::shared_ptr<const Warp2D> warp, const Eigen::Vector3d& target, double radius,
                       double az, double el, BasisKind kind = BasisKind::kSeparable) {
  OrbitParams p = test::test_orbit();
  p.target = target;
  p.radius = radius;
  FieldLayer l;
  l.name = "about";
  l.warp = std::move(warp);
  l.view = {deg_to_rad(az), deg_to_rad(el)};
  l.camera = make_orbit_camera(l.view, p);
  l.target = target;
  l.basis.kind = kind;
  return l;
}

TEST(FieldView, OrbitViewOfInvertsOrbitDirection) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> az(-3.1, 3.1), el(-1.5, 1.5), s(0.1, 20.0);
  for (int i = 0; i < 200; ++i) {
    const OrbitView v{az(rng), el(rng)};
    const OrbitView w = orbit_view_of(s(rng) * orbit_direction(v));
    EXPECT_NEAR(wrap_angle(w.azimuth - v.azimuth), 0.0, 1e-12);
    EXPECT_NEAR(w.polar, v.polar, 1e-12);
  }
  EXPECT_NEAR(orbit_view_of({0, 2, 0}).polar, deg_to_rad(90.0), 1e-15);
}

// A camera that orbits the layer's own target: the weights are those of the bare orbit view, bit for
// bit (so every project made before targets existed evaluates as it did).
TEST(FieldCamera, OrbitAboutTheLayersOwnTargetIsTheOrbitViewExactly) {
  const Eigen::Vector3d t(0.7, -0.2, 1.3);
  DeformationField f;
  f.add_layer(layer_about(bump(), t, 3.0, 20, 10));
  f.add_layer(layer_about(bump(), t, 3.0, -40, -5, BasisKind::kGeodesic));
  OrbitParams p = test::test_orbit();
  p.target = t;
  for (const double r : {0.2, 3.0, 40.0}) {
    p.radius = r;
    for (double az = -180; az < 180; az += 7.5) {
      const OrbitView v{wrap_angle(deg_to_rad(az)), deg_to_rad(0.3 * az)};
      const std::vector<double> bare = f.weights(v), seen = f.weights(FieldView(v, p));
      EXPECT_EQ(bare, seen) << az;
    }
  }
}

// A camera that orbits another point but stands where the layer's camera stood: the layer acts fully
// (B = 1) and the field there is the layer's lift Φ_k, made with the layer's own camera. Turned about
// the layer's target by an angle α, the geodesic weight is exp(−α²/(2w²)).
TEST(FieldCamera, WeightsFollowTheCameraAboutTheLayersTarget) {
  const Eigen::Vector3d t(0.5, 0.2, -0.3);
  const FieldLayer l = layer_about(bump(), t, 3.0, 35, 15, BasisKind::kGeodesic);
  DeformationField f;
  f.add_layer(l);
  const Eigen::Vector3d key_eye = l.camera.eye();
  OrbitParams about_origin = test::test_orbit();
  about_origin.target = Eigen::Vector3d::Zero();
  about_origin.radius = key_eye.norm();
  const OrbitView seen = orbit_view_of(key_eye);  // this camera's own orbit view, about the origin
  EXPECT_NEAR(f.weights(FieldView(seen, about_origin))[0], 1.0, 1e-12);
  EXPECT_LT(f.weights(seen)[0], 0.9);  // the bare orbit view is measured as if about the layer's target
  // The field at that camera is the layer's lift.
  for (const Eigen::Vector3d& p : test::random_ball(200, 1.0, 5)) {
    const Eigen::Vector3d want = lift_world(*l.warp, l.camera, l.depth, p, nullptr);
    EXPECT_LT((f.evaluate_point(p, FieldView(seen, about_origin), nullptr) - want).norm(), 1e-9);
  }
  // Turning the eye about the layer's target by α (about an axis through the target, normal to the
  // key direction) gives exp(−α²/(2w²)), whatever the distance, while the camera's own orbit view
  // (about the origin) has turned by another angle.
  const double w = deg_to_rad(l.basis.width_azimuth_deg);
  const Eigen::Vector3d axis = (key_eye - t).cross(Eigen::Vector3d(0.3, 1, -0.2)).normalized();
  for (const double a_deg : {5.0, 10.0, 20.0, 40.0})
    for (const double scale : {0.3, 1.0, 4.0}) {
      const double a = deg_to_rad(a_deg);
      const Eigen::Vector3d eye = t + scale * (Eigen::AngleAxisd(a, axis) * (key_eye - t));
      const double b = f.weights(FieldView(orbit_view_of(eye), eye))[0];
      EXPECT_NEAR(b, std::exp(-a * a / (2 * w * w)), 1e-9) << a_deg << " " << scale;
      EXPECT_GT(std::abs(view_angle(orbit_view_of(eye), seen) - a), 1e-3) << a_deg << " " << scale;
    }
  // The eye's position must be finite.
  EXPECT_THROW(f.active_layers(FieldView(seen, Eigen::Vector3d(0, NAN, 0))), InputError);
  EXPECT_THROW(
      f.evaluate_point(Eigen::Vector3d::Zero(), FieldView(seen, Eigen::Vector3d(INFINITY, 0, 0)), nullptr),
      InputError);
}

// A layer authored from a camera inside a scene (a room of points 4 units wide, the camera 0.5 from its
// centre): what lies behind the camera or nearer than its near plane is left alone, the field is
// continuous across the near plane and finite everywhere, and at the key view the points in front
// project exactly where the 2D warp sends them.
TEST(FieldCamera, LayerAuthoredFromInsideTheScene) {
  const FieldLayer l = layer_about(turn_and_shift(), Eigen::Vector3d::Zero(), 0.5, 30, 10);
  DeformationField f;
  f.add_layer(l);
  const Camera& cam = l.camera;
  const double near = l.depth.min_depth, ramp_end = l.depth.min_depth + l.depth.min_depth_falloff;

  // The room: uniform points in [-2, 2]³ around the camera, plus the eye itself and points on the
  // camera's plane and just either side of it.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 20000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  const Eigen::Vector3d eye = cam.eye();
  pts.push_back(eye);
  for (const double z : {0.0, 1e-12, -1e-12, near, near * (1 + 1e-9), ramp_end})
    for (const double x : {0.0, 0.3, -1.7}) pts.push_back(cam.to_world(Eigen::Vector3d(x, 0.5 * x, z)));
  size_t behind = 0, in_front = 0;
  RowPoints3f rows(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i)
    rows.row(static_cast<Eigen::Index>(i)) = pts[i].cast<float>().transpose();
  RowPoints3f out;
  std::vector<float> jac;
  f.evaluate(rows, l.view, out, &jac);
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    ASSERT_TRUE(out.row(r).allFinite()) << i;
    for (int e = 0; e < 9; ++e) ASSERT_TRUE(std::isfinite(jac[9 * i + static_cast<size_t>(e)])) << i;
    Eigen::Matrix3d J;
    const Eigen::Vector3d ref = f.evaluate_point(pts[i], l.view, &J);
    ASSERT_TRUE(ref.allFinite() && J.allFinite()) << i;
    const double z = cam.to_camera(pts[i]).z();
    if (z <= near) {  // behind the camera or nearer than its near plane: exactly the identity
      ++behind;
      EXPECT_EQ(ref, pts[i]) << i;
      EXPECT_EQ(J, Eigen::Matrix3d::Identity()) << i;
      EXPECT_EQ(out.row(r), rows.row(r)) << i;
    } else if (z > ramp_end) {  // in front: at the key view the point lands where φ sends its pixel
      ++in_front;
      const Eigen::Vector2d want = l.warp->map(cam.project(pts[i]), nullptr);
      EXPECT_LT((cam.project(ref) - want).norm(), 1e-6) << i;
      EXPECT_NEAR(cam.to_camera(ref).z(), z, 1e-9) << i;  // in its own depth plane
    }
  }
  EXPECT_GT(behind, 5000u);  // the camera stands inside: a good part of the room is behind it
  EXPECT_GT(in_front, 5000u);

  // Continuity across the near plane, along camera rays at several lateral offsets: no jump between
  // samples 1e-6 apart in depth beyond what the Jacobian allows, while the layer does act beyond.
  const double h = 1e-6;
  for (const Eigen::Vector2d& lateral :
       {Eigen::Vector2d(0.3, -0.2), Eigen::Vector2d(-1.5, 0.9), Eigen::Vector2d(0, 0)}) {
    double worst = 0, max_j = 0;
    Eigen::Vector3d prev =
        f.evaluate_point(cam.to_world({lateral.x(), lateral.y(), -0.005}), l.view, nullptr);
    for (double z = -0.005 + h; z < 2 * ramp_end; z += h) {
      Eigen::Matrix3d J;
      const Eigen::Vector3d p = cam.to_world({lateral.x(), lateral.y(), z});
      const Eigen::Vector3d q = f.evaluate_point(p, l.view, &J);
      worst = std::max(worst, (q - prev).norm());
      max_j = std::max(max_j, J.norm());
      prev = q;
    }
    EXPECT_LT(worst, 1.01 * max_j * h + 1e-12) << lateral.transpose();
    EXPECT_LT(max_j, 1e3) << lateral.transpose();  // bounded: no singular projection near z = 0
    const Eigen::Vector3d beyond = cam.to_world({lateral.x(), lateral.y(), 2 * ramp_end});
    EXPECT_GT((f.evaluate_point(beyond, l.view, nullptr) - beyond).norm(), 1e-4) << lateral.transpose();
  }
}

}  // namespace
}  // namespace anamorph
