// A layer cut to a region, through the whole field (lift, depth gate, blending): splats whose centre
// lies outside the region in the layer's view keep their bits at every view; the field has no jump
// across the region's border in 3D; with a depth range only what is in range and in the region moves.
//
// The scene is made here: a "statue" (a ball of splats) on a "ground" (a square sheet of splats
// below and around it) and a "wall" (splats behind the statue, at the same pixels of the layer's
// view, farther away). The coverage mask is the splat centres' projections painted as 5×5 blocks (the
// library takes any mask; the GL renderer is not needed for these properties).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "anamorph/core/error.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/region.h"

using namespace anamorph;

namespace {

constexpr int kSize = 200;
const OrbitView kView{0.0, 0.0};
const OrbitParams kCam{
    .target = Eigen::Vector3d::Zero(), .radius = 4.0, .fov_y = 0.6, .width = kSize, .height = kSize};

struct Scene {
  Model model;
  size_t statue = 0, ground = 0, wall = 0;  // counts, in this order in model.splats
};

Scene make_scene() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  const Camera cam = make_orbit_camera(kView, kCam);
  std::vector<Eigen::Vector3f> pts;
  Scene s;
  while (pts.size() < 3000) {  // the statue: a ball of radius 0.35 at the target
    const Eigen::Vector3f p(u(rng), u(rng), u(rng));
    if (p.norm() <= 1.f) pts.push_back(0.35f * p);
  }
  s.statue = pts.size();
  for (int i = 0; i < 4000; ++i) {  // the ground: a sheet 0.45 below the target, 2.4 wide
    pts.emplace_back(1.2f * u(rng), -0.45f, 1.2f * u(rng));
  }
  s.ground = pts.size() - s.statue;
  const Eigen::Vector3f eye = cam.eye().cast<float>();
  for (size_t i = 0; i < 1500; ++i) {  // the wall: statue points pushed 60% farther along their rays
    const Eigen::Vector3f p = pts[i];
    pts.push_back(eye + 1.6f * (p - eye));
  }
  s.wall = pts.size() - s.statue - s.ground;
  SplatCloud& c = s.model.splats;
  c.resize(pts.size(), 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    c.positions.row(r) = pts[i].transpose();
    c.log_scales.row(r).setConstant(std::log(0.01f));
    c.rotations.row(r) << 1.f, 0.f, 0.f, 0.f;
    c.opacity_logits[r] = 3.f;
    c.sh_dc.row(r).setZero();
  }
  return s;
}

// The centres of splats [begin, end) painted as 5×5 blocks, for the camera depths in [near, far].
Image paint_mask(const Model& m, size_t begin, size_t end, double near = 0, double far = 1e9) {
  const Camera cam = make_orbit_camera(kView, kCam);
  Image mask(kSize, kSize, 1, 0);
  for (size_t i = begin; i < end; ++i) {
    const Eigen::Vector3d p = m.splats.positions.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
    const double z = cam.to_camera(p).z();
    if (z < near || z > far) continue;
    const Eigen::Vector2d q = cam.project(p);
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const int x = static_cast<int>(std::floor(q.x())) + dx, y = static_cast<int>(std::floor(q.y())) + dy;
        if (x >= 0 && y >= 0 && x < kSize && y < kSize) *mask.pixel(x, y) = 255;
      }
  }
  return mask;
}

// A square lasso around the statue's projection, in the layer's pixels.
std::vector<Eigen::Vector2d> statue_lasso() {
  const Camera cam = make_orbit_camera(kView, kCam);
  const Eigen::Vector2d c = cam.project(Eigen::Vector3d::Zero());
  const double r = 0.35 / 4.0 * cam.fx + 10;  // the ball's radius in px, plus a margin
  return {c + Eigen::Vector2d(-r, -r), c + Eigen::Vector2d(r, -r), c + Eigen::Vector2d(r, r),
          c + Eigen::Vector2d(-r, r)};
}

Project project_with(const LayerRequest& req, const Image& mask, const Eigen::Vector2d& move) {
  const Camera cam = make_orbit_camera(kView, kCam);
  const Eigen::Vector2d c = cam.project(Eigen::Vector3d::Zero());
  ProjectLayer layer = layer_from_mask(req, mask, {c, c + Eigen::Vector2d(0, -15)});
  layer.rig.handles[0].translation = move;
  layer.rig.handles[1].translation = move + Eigen::Vector2d(0, -4);
  layer.rig.handles[1].rotation = 0.2;
  Project p;
  p.model_path = "scene";
  p.layers.push_back(std::move(layer));
  return p;
}

LayerRequest request() {
  LayerRequest req;
  req.name = "statue";
  req.view = kView;
  req.camera = kCam;
  req.basis.width_azimuth_deg = 20;
  req.basis.width_polar_deg = 20;
  req.rig.region.polygon = statue_lasso();
  req.rig.region.source = "lasso.json";
  return req;
}

bool rows_equal(const SplatCloud& a, const SplatCloud& b, size_t i) {
  const auto r = static_cast<Eigen::Index>(i);
  return (a.positions.row(r).array() == b.positions.row(r).array()).all() &&
         (a.log_scales.row(r).array() == b.log_scales.row(r).array()).all() &&
         (a.rotations.row(r).array() == b.rotations.row(r).array()).all();
}

}  // namespace

TEST(ProjectRegion, OutsideTheRegionSplatsKeepTheirBitsAtEveryView) {
  const Scene s = make_scene();
  const size_t n = s.model.splats.size();
  const LayerRequest req = request();
  const Project p = project_with(req, paint_mask(s.model, 0, s.statue + s.ground), {9, 3});
  const SilhouetteRegion& region = p.layers[0].rig.silhouette.region;
  ASSERT_EQ(region.kind, "polygon");
  const DeformationField field = build_field(p);
  const Camera cam = make_orbit_camera(kView, kCam);
  size_t outside = 0;
  for (const OrbitView v : {kView, OrbitView{0.15, 0.05}, OrbitView{-0.2, 0.1}, OrbitView{3.0, 0.3}}) {
    const Model d = deform_model(field, v, s.model);
    double moved_inside = 0;
    outside = 0;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d c =
          s.model.splats.positions.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
      const Eigen::Vector2d q = cam.project(c);
      if (!region_contains(region, q) && region_border_distance(region, q) > 1e-3) {
        ++outside;
        ASSERT_TRUE(rows_equal(d.splats, s.model.splats, i))
            << "splat " << i << " at pixel " << q.transpose() << " outside the region changed at view "
            << v.azimuth;
      } else {
        moved_inside =
            std::max<double>(moved_inside, (d.splats.positions.row(static_cast<Eigen::Index>(i)) -
                                            s.model.splats.positions.row(static_cast<Eigen::Index>(i)))
                                               .norm());
      }
    }
    if (v.azimuth == 0.0) {
      EXPECT_GT(moved_inside, 0.05) << "the statue moves at the key view";
    }
    if (v.azimuth == 3.0) {
      EXPECT_EQ(moved_inside, 0.0) << "and not at all at a far view";
    }
  }
  EXPECT_GT(outside, 2500u);  // most of the 4000 ground splats are outside the lasso
}

TEST(ProjectRegion, NoJumpAcrossTheBorderAfterTheLift) {
  const Scene s = make_scene();
  const Project p = project_with(request(), paint_mask(s.model, 0, s.statue + s.ground), {12, -5});
  const DeformationField field = build_field(p);
  const Camera cam = make_orbit_camera(kView, kCam);
  const std::vector<Eigen::Vector2d> lasso = statue_lasso();
  const double eps = 1e-5;
  for (const OrbitView v : {kView, OrbitView{0.1, -0.05}}) {
    double largest_inside = 0;
    for (size_t e = 0; e < lasso.size(); ++e) {
      const Eigen::Vector2d a = lasso[e], b = lasso[(e + 1) % lasso.size()];
      const Eigen::Vector2d t = (b - a).normalized(), nrm(-t.y(), t.x());
      for (double u = 0.02; u < 1.0; u += 0.03)
        for (const double z : {3.7, 4.0, 4.3}) {  // depths of the statue and the ground near it
          const Eigen::Vector2d on = a + u * (b - a);
          const Eigen::Vector3d p1 = cam.to_world(cam.unproject(on + eps * nrm, z));
          const Eigen::Vector3d p2 = cam.to_world(cam.unproject(on - eps * nrm, z));
          const Eigen::Vector3d d1 = field.evaluate_point(p1, v, nullptr),
                                d2 = field.evaluate_point(p2, v, nullptr);
          ASSERT_LT(((d1 - p1) - (d2 - p2)).norm(), 1e-6) << "edge " << e << " at " << on.transpose();
          const Eigen::Vector3d inner = cam.to_world(cam.unproject(on + 8.0 * nrm, z));
          largest_inside = std::max(largest_inside, (field.evaluate_point(inner, v, nullptr) - inner).norm());
        }
    }
    EXPECT_GT(largest_inside, 1e-3) << "the field does act inside, next to the border";
  }
}

TEST(ProjectRegion, WithADepthRangeOnlyWhatIsInRangeAndInTheRegionMoves) {
  const Scene s = make_scene();
  LayerRequest req = request();
  req.depth_range = Eigen::Vector2d(3.5, 4.5);  // the statue (and the ground next to it), not the wall
  req.depth_falloff = 0.1;
  const Project p =
      project_with(req, paint_mask(s.model, 0, s.statue + s.ground + s.wall, 3.5, 4.5), {10, 0});
  const DeformationField field = build_field(p);
  const Model d = deform_model(field, kView, s.model);
  const Camera cam = make_orbit_camera(kView, kCam);
  const SilhouetteRegion& region = p.layers[0].rig.silhouette.region;
  size_t wall_in_region = 0;
  for (size_t i = s.statue + s.ground; i < s.model.splats.size(); ++i) {
    const Eigen::Vector3d c =
        s.model.splats.positions.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
    wall_in_region += region_contains(region, cam.project(c));
    ASSERT_GT(cam.to_camera(c).z(), 4.5 + 0.1);
    ASSERT_TRUE(rows_equal(d.splats, s.model.splats, i)) << "wall splat " << i << " moved";
  }
  EXPECT_GT(wall_in_region, 1000u);  // the wall is behind the statue, at the region's pixels
  double statue_moved = 0;
  for (size_t i = 0; i < s.statue; ++i)
    statue_moved = std::max<double>(statue_moved, (d.splats.positions.row(static_cast<Eigen::Index>(i)) -
                                                   s.model.splats.positions.row(static_cast<Eigen::Index>(i)))
                                                      .norm());
  EXPECT_GT(statue_moved, 0.05);
}

TEST(ProjectRegion, TheProjectFileKeepsTheRegion) {
  const Scene s = make_scene();
  const Project p = project_with(request(), paint_mask(s.model, 0, s.statue + s.ground), {9, 3});
  const std::string text = project_to_json(p);
  const Project q = project_from_json(text);
  EXPECT_EQ(project_to_json(q), text);
  ASSERT_EQ(q.layers[0].rig.silhouette.region.outlines.size(), 1u);
  EXPECT_EQ(q.layers[0].rig.silhouette.region.outlines[0].points,
            p.layers[0].rig.silhouette.region.outlines[0].points);
}

TEST(ProjectRegion, FaintSplatsDoNotMakeTheSilhouette) {
  Scene s = make_scene();
  EXPECT_EQ(count_faint_splats(s.model, kDefaultMinOpacity), 0u);
  s.model.splats.opacity_logits.head(10).setConstant(-4.f);  // opacity 0.018
  EXPECT_EQ(count_faint_splats(s.model, kDefaultMinOpacity), 10u);
  const Model m = without_faint_splats(s.model, kDefaultMinOpacity);
  for (Eigen::Index i = 0; i < 10; ++i) EXPECT_LT(m.splats.opacity(static_cast<size_t>(i)), 1e-30f);
  EXPECT_EQ(m.splats.opacity_logits.tail(100), s.model.splats.opacity_logits.tail(100));
}
