// Mirrored layers (anamorph/project/mirror.h): the mirror image of a layer through a plane deforms the
// mirror image of the model as the mirror image of the original deformation — D'(S p) = S D(p), seen
// from the reflected view — and has no weight at the original view; the model's reflection plane is
// found by principal axes and reflective ICP.
//
// The rig is built on a mask painted here (an asymmetric blob: a disc and an off-centre ellipse), so
// that a wrong flip or a missed reflection of any part of the rig shows; the GL renderer is not needed.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "anamorph/core/error.h"
#include "anamorph/field/field_view.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/mirror.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/rig_warp.h"

using namespace anamorph;

namespace {

constexpr int kW = 220, kH = 180;

Image blob_mask() {
  Image m(kW, kH, 1, 0);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double dx = x + 0.5 - 100, dy = y + 0.5 - 95;
      const double ex = (x + 0.5 - 150) / 30.0, ey = (y + 0.5 - 60) / 18.0;
      if (dx * dx + dy * dy < 45 * 45 || ex * ex + ey * ey < 1.0) *m.pixel(x, y) = 255;
    }
  return m;
}

ProjectLayer edited_layer(const OrbitView& view, const Eigen::Vector3d& target, bool region) {
  OrbitParams cam{.target = target, .radius = 3.0, .fov_y = 0.7, .width = kW, .height = kH};
  RigOptions o;
  o.mesh.max_area_px2 = 60.0;
  if (region) o.region.polygon = {{50, 40}, {190, 30}, {200, 150}, {60, 140}};
  ProjectLayer l;
  l.name = "ear";
  l.basis.width_azimuth_deg = 20;
  l.basis.width_polar_deg = 20;
  l.rig = build_rig(blob_mask(), view, cam, {{100, 95}, {150, 60}, {75, 115}}, o);
  l.rig.handles[1].translation = {12.0, -7.0};
  l.rig.handles[1].rotation = 0.3;
  l.rig.handles[2].translation = {-4.0, 3.0};
  return l;
}

// Points around the layer's target, in front of its camera.
std::vector<Eigen::Vector3d> sample_points(const Eigen::Vector3d& target) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 3000; ++i) out.push_back(target + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  return out;
}

void expect_mirrored(const ProjectLayer& layer, const MirrorPlane& plane) {
  const ProjectLayer mirrored = mirror_layer(layer, plane);
  EXPECT_EQ(mirrored.name, "ear (mirror)");
  validate_layer(field_layer(mirrored));  // a proper camera, a valid layer
  DeformationField a, b;
  a.add_layer(field_layer(layer));
  b.add_layer(field_layer(mirrored));
  const FieldView va(layer.rig.view, layer.rig.camera), vb(mirrored.rig.view, mirrored.rig.camera);
  ASSERT_NEAR(a.weights(va)[0], 1.0, 1e-12);
  ASSERT_NEAR(b.weights(vb)[0], 1.0, 1e-12);
  // The reflected eye is the mirrored layer's eye.
  const Eigen::Vector3d eye_a = make_orbit_camera(layer.rig.view, layer.rig.camera).eye();
  const Eigen::Vector3d eye_b = make_orbit_camera(mirrored.rig.view, mirrored.rig.camera).eye();
  EXPECT_LT((plane.reflect(eye_a) - eye_b).norm(), 1e-9);
  size_t moved = 0;
  double worst = 0;
  for (const Eigen::Vector3d& p : sample_points(layer.rig.camera.target)) {
    const Eigen::Vector3d d = a.evaluate_point(p, va, nullptr);
    const Eigen::Vector3d dm = b.evaluate_point(plane.reflect(p), vb, nullptr);
    if ((d - p).norm() > 1e-3) ++moved;
    worst = std::max(worst, (dm - plane.reflect(d)).norm());
  }
  EXPECT_GT(moved, 300u) << "the edit should move a good part of the points";
  EXPECT_LT(worst, 1e-9) << "D'(S p) must be S D(p)";
  // The mirrored layer survives the project file bit for bit.
  Project p;
  p.model_path = "demo";
  p.layers = {layer, mirrored};
  const Project back = project_from_json(project_to_json(p));
  EXPECT_EQ(project_to_json(back), project_to_json(p));
}

}  // namespace

TEST(ProjectMirror, VerticalPlaneThroughTheTargetMirrorsTheEdit) {
  const ProjectLayer l = edited_layer({deg_to_rad(40), deg_to_rad(10)}, Eigen::Vector3d::Zero(), false);
  expect_mirrored(l, make_mirror_plane({1, 0, 0, 0}));
  // Azimuth 40° mirrored through x = 0 is −40°, same elevation; it is 80° away: no weight there.
  const ProjectLayer m = mirror_layer(l, make_mirror_plane({1, 0, 0, 0}));
  EXPECT_NEAR(rad_to_deg(m.rig.view.azimuth), -40.0, 1e-9);
  EXPECT_NEAR(rad_to_deg(m.rig.view.polar), 10.0, 1e-9);
  DeformationField b;
  b.add_layer(field_layer(m));
  EXPECT_LT(b.weights(FieldView(l.rig.view, l.rig.camera))[0], 1e-3);
}

TEST(ProjectMirror, TiltedVerticalPlaneOffTheTargetAndARegion) {
  const ProjectLayer l = edited_layer({deg_to_rad(-70), deg_to_rad(-20)}, {0.2, -0.1, 0.3}, true);
  const double a = deg_to_rad(33);
  expect_mirrored(l, make_mirror_plane({std::cos(a), 0, std::sin(a), 0.15}));
}

TEST(ProjectMirror, HorizontalPlaneFlipsTheImageVertically) {
  const ProjectLayer l = edited_layer({deg_to_rad(15), deg_to_rad(35)}, {0.0, 0.1, 0.0}, false);
  expect_mirrored(l, make_mirror_plane({0, -2, 0, 0.4}));
  const ProjectLayer m = mirror_layer(l, make_mirror_plane({0, 1, 0, 0}));
  EXPECT_NEAR(rad_to_deg(m.rig.view.polar), -35.0, 1e-9);
}

TEST(ProjectMirror, BadPlanesAreOneLineErrors) {
  EXPECT_THROW(make_mirror_plane({0, 0, 0, 1}), InputError);
  EXPECT_THROW(make_mirror_plane({std::nan(""), 0, 1, 0}), InputError);
  const ProjectLayer l = edited_layer({0.3, 0.1}, Eigen::Vector3d::Zero(), false);
  EXPECT_THROW(mirror_layer(l, make_mirror_plane({1, 1, 0, 0})), InputError);  // tilted 45° from vertical
  EXPECT_THROW(fit_mirror_plane({{0, 0, 0}, {1, 0, 0}}), InputError);
  EXPECT_THROW(axis_mirror_plane({}, 0), InputError);
}

TEST(ProjectMirror, AutoFindsATiltedPlaneOfASymmetricCloud) {
  // A lumpy, asymmetric half (points in three blobs of different sizes) and its mirror image through a
  // known tilted plane, with a little noise.
  const Eigen::Vector3d n = Eigen::Vector3d(0.8, 0.35, -0.3).normalized();
  MirrorPlane truth;
  truth.normal = n;
  truth.d = 0.25;
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  const Eigen::Vector3d centres[3] = {{0.9, 0.2, 0.1}, {0.5, 1.1, -0.4}, {1.3, -0.6, 0.7}};
  const double sizes[3] = {0.35, 0.2, 0.15};
  for (int i = 0; i < 6000; ++i) {
    const int k = i % 3;
    const Eigen::Vector3d p = centres[k] + sizes[k] * Eigen::Vector3d(g(rng), g(rng), g(rng));
    pts.push_back(p + 0.003 * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    pts.push_back(truth.reflect(p) + 0.003 * Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  const SymmetryFit fit = fit_mirror_plane(pts);
  const double angle = rad_to_deg(std::acos(std::min(1.0, std::abs(fit.plane.normal.dot(n)))));
  EXPECT_LT(angle, 1.0) << "normal " << fit.plane.normal.transpose();
  const double sign = fit.plane.normal.dot(n) > 0 ? 1.0 : -1.0;
  EXPECT_NEAR(sign * fit.plane.d, truth.d, 0.02);
  EXPECT_LT(fit.residual, 0.02);
  EXPECT_GT(fit.iterations, 0);
  // The nearest upright plane of a slightly tilted one: vertical, through the same point near the centre.
  MirrorPlane tilted;
  tilted.normal = Eigen::Vector3d(1, 0.01, 0).normalized();
  tilted.d = 0.5;
  double tilt = 0;
  const Eigen::Vector3d centre(0.3, 2.0, 0.0);
  const MirrorPlane up = upright_mirror_plane(tilted, centre, &tilt);
  EXPECT_EQ(up.normal, Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(tilt, rad_to_deg(std::atan(0.01)), 1e-9);
  const Eigen::Vector3d on = centre - (tilted.normal.dot(centre) - tilted.d) * tilted.normal;
  EXPECT_NEAR(up.normal.dot(on), up.d, 1e-12);
  EXPECT_EQ(upright_mirror_plane(make_mirror_plane({0.1, -1, 0, 0}), centre, nullptr).normal,
            Eigen::Vector3d(0, -1, 0));
}

// "mirror_line": "auto" on the symmetric demo bunny: the fitted plane (x = 0 up to the fit) projected
// into a front view is the vertical image line through the plane's centre point, and a handle script
// with the automatic line mirrors a handle across it.
TEST(ProjectMirror, AutoMirrorLineIsTheProjectedSymmetryPlane) {
  DemoOptions o;
  o.splat_count = 20000;
  const Model bunny = make_demo_model(true, o);
  const OrbitParams params = frame_model(bunny, FramingOptions{.width = 400, .height = 400});
  const Camera cam = make_orbit_camera({0.0, deg_to_rad(10.0)}, params);
  SymmetryFit fit;
  const std::array<Eigen::Vector2d, 2> line = model_mirror_line(bunny, cam, &fit);
  EXPECT_GT(std::abs(fit.plane.normal.x()), 0.999) << fit.plane.normal.transpose();
  // The projected plane: points of the fitted plane in front of the camera all land on the line.
  const Eigen::Vector2d dir = (line[1] - line[0]).normalized();
  const Eigen::Vector3d n = fit.plane.normal;
  const Eigen::Vector3d u = n.cross(Eigen::Vector3d::UnitY()).normalized();
  for (double a : {-0.4, 0.0, 0.5})
    for (double b : {-0.6, 0.3, 0.9}) {
      const Eigen::Vector3d q = fit.plane.d * n + a * u + b * Eigen::Vector3d::UnitY();
      const Eigen::Vector2d px = cam.project(q) - line[0];
      // Exact only for a camera in the plane: the eye is within the fit's offset of it.
      EXPECT_LT(std::abs(px.x() * dir.y() - px.y() * dir.x()), 1.0) << "plane point " << q.transpose();
    }
  // A front view: the line is vertical (within a pixel over the image's height) near the centre.
  EXPECT_LT(std::abs(dir.x()) * 400, 1.0) << dir.transpose();
  // Through the plane's point nearest the model's centroid.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  const std::vector<Eigen::Vector3d> pts = model_points(bunny);
  for (const Eigen::Vector3d& q : pts) centroid += q;
  centroid /= static_cast<double>(pts.size());
  EXPECT_LT((line[0] - cam.project(centroid - (n.dot(centroid) - fit.plane.d) * n)).norm(), 1e-9);
  EXPECT_NEAR(line[0].x(), 200.0, 3.0);
  // A handle script with "mirror_line": "auto" mirrors across that line.
  const HandleScript s = parse_handle_script(
      R"({"mirror_line": "auto", "handles": [{"at": [150, 100], "translate": [-10, 4]}, {"mirror_of": 0}]})",
      400, 400, "script", [&] { return line; });
  ASSERT_EQ(s.handles.size(), 2u);
  EXPECT_TRUE(s.has_mirror_line);
  const Eigen::Vector2d mid = 0.5 * (s.handles[0].at + s.handles[1].at) - line[0];
  EXPECT_NEAR(mid.x() * dir.y() - mid.y() * dir.x(), 0.0, 1e-9);
  EXPECT_NEAR(s.handles[1].translate.x(), -s.handles[0].translate.x(), 1e-2);
  EXPECT_THROW(parse_handle_script(R"({"mirror_line": "auto", "handles": []})", 400, 400), FormatError);
  // Seen face on (a side view of the x = 0 plane), a plane has no line.
  EXPECT_THROW(
      mirror_line_in_image(fit.plane, make_orbit_camera({M_PI / 2, 0.0}, params), Eigen::Vector3d::Zero()),
      InputError);
}
