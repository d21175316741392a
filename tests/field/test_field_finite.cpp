// Property: no NaN or infinity anywhere in the field's outputs, at any view, for any valid project.
// A sweep of views — the poles (elevation ±90° and just short of them), azimuth ±180° (unwrapped −180
// too), every layer's key view exactly and the view opposite it — over several projects:
//   demo        the demo's three layers (rigs authored through the pipeline on the demo bunny, with a
//               CPU stand-in for the GL mask: splat centres drawn as disks), composition and VDG
//   depth       the same layers acting on a depth range, soft and hard-edged
//   geodesic    the same layers with the geodesic basis, one of them keyed at a pole
//   many        40 analytic layers at scattered views (poles, ±180°, widths 1°–90°, both bases)
//   compressive φ that crush the image: a rig whose handles all meet at one point, a 1000× affine
//               shrink, a rank-1 affine map, a pinch with Dφ = 0 at its centre
// For each: the float hot path (points, Jacobians), the double reference, the bake path deform_splats
// (μ', log scales, unit quaternions, rotated SH, normals) and the per-frame SplatDeformer (μ', Σ', SH
// frame quaternions), on the demo splats plus points placed where formulas divide: at a layer's eye,
// on its camera plane, at its clip depth, on its depth-range edges, far away.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "anamorph/apply/apply_splats.h"
#include "anamorph/apply/splat_deformer.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/model/demo_edits.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

// CPU stand-in for the GL mask renderer: every splat centre in the depth range as a disk of 3 px.
Image centre_mask(const Model& m, const Camera& c, const std::optional<Eigen::Vector2f>& range) {
  Image img(c.width, c.height, 1);
  for (Eigen::Index i = 0; i < m.splats.positions.rows(); ++i) {
    const Eigen::Vector3d p = c.to_camera(m.splats.positions.row(i).transpose().cast<double>());
    if (!(p.z() > 1e-3)) continue;
    if (range && (p.z() < (*range)[0] || p.z() > (*range)[1])) continue;
    const Eigen::Vector2d uv = c.project_camera(p);
    for (int dy = -3; dy <= 3; ++dy)
      for (int dx = -3; dx <= 3; ++dx) {
        const int x = static_cast<int>(std::floor(uv.x())) + dx,
                  y = static_cast<int>(std::floor(uv.y())) + dy;
        if (dx * dx + dy * dy <= 9 && x >= 0 && y >= 0 && x < c.width && y < c.height) *img.pixel(x, y) = 255;
      }
  }
  return img;
}

// The demo bunny's splats (a few thousand, SH degree 3) with unit normals, so that every output of
// the bake path is exercised.
const Model& demo_model() {
  static const Model m = [] {
    Model model = make_demo_model(true, {.splat_count = 6000, .sh_degree = 3});
    SplatCloud& s = model.splats;
    s.normals.resize(static_cast<Eigen::Index>(s.size()), 3);
    std::mt19937 rng(5);
    std::normal_distribution<float> g;
    for (Eigen::Index i = 0; i < s.normals.rows(); ++i)
      s.normals.row(i) = Eigen::RowVector3f(g(rng), g(rng), g(rng)).normalized();
    return model;
  }();
  return m;
}

// The demo's project, authored layer after layer on the model as already deformed.
const Project& demo_project() {
  static const Project p = [] {
    Project proj;
    proj.model_path = "demo:6000";
    const Model& model = demo_model();
    const OrbitParams cam = frame_model(model, {.fov_deg = 50.0, .width = 400, .height = 400});
    for (const DemoEdit& e : demo_edits()) {  // the edits of `anamorph demo`
      LayerRequest req;
      req.name = e.name;
      req.view = {wrap_angle(deg_to_rad(e.azimuth_deg)), deg_to_rad(e.polar_deg)};
      req.camera = cam;
      req.basis.width_azimuth_deg = req.basis.width_polar_deg = e.width_deg;
      const Camera c = make_orbit_camera(req.view, cam);
      HandleScript script;
      for (const DemoHandleEdit& h : e.handles)
        script.handles.push_back({.at = c.project(demo_feature_point(h.feature).position.cast<double>()),
                                  .translate = {h.dx, h.dy}});
      proj.layers.push_back(author_layer(proj, model, req, script, centre_mask));
    }
    return proj;
  }();
  return p;
}

struct NamedField {
  std::string name;
  DeformationField field;
};

std::vector<NamedField> fields() {
  std::vector<NamedField> out;
  const Project& demo = demo_project();
  out.push_back({"demo", build_field(demo)});
  {
    Project vdg = demo;
    vdg.blend = BlendMode::kVdg;
    out.push_back({"demo vdg", build_field(vdg)});
  }
  {
    // Depth ranges in the layers' cameras: the front half of the bunny (soft edge), and a hard cut.
    Project depth = demo;
    for (size_t k = 0; k < depth.layers.size(); ++k) {
      LayerDepth& d = depth.layers[k].depth;
      const double r = depth.layers[k].rig.camera.radius;
      d.use_range = true;
      d.near = r - 0.8;
      d.far = r;
      d.falloff = k == 1 ? 0.0 : 0.1;
    }
    out.push_back({"depth", build_field(depth)});
  }
  {
    Project geo = demo;
    for (ProjectLayer& l : geo.layers) l.basis.kind = BasisKind::kGeodesic;
    // One more layer keyed exactly at the north pole (the ears' rig seen from above).
    ProjectLayer pole = demo.layers[0];
    pole.rig.view = {0.0, std::numbers::pi / 2};
    pole.basis = {.kind = BasisKind::kSeparable, .width_azimuth_deg = 30, .width_polar_deg = 30};
    geo.layers.push_back(pole);
    out.push_back({"geodesic", build_field(geo)});
  }
  {
    DeformationField many;
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double fixed_el[] = {90, -90, 89.999, 0, 0};
    const double fixed_az[] = {0, 180, -180, 180, -180};
    for (int k = 0; k < 40; ++k) {
      const double az = k < 5 ? fixed_az[k] : 360 * u(rng) - 180;
      const double el = k < 5 ? fixed_el[k] : 180 * u(rng) - 90;
      const double width = 1 + 89 * u(rng);
      const Eigen::Vector2d c(100 + 200 * u(rng), 100 + 200 * u(rng));
      std::shared_ptr<const Warp2D> w;
      switch (k % 3) {
        case 0:
          w = std::make_shared<RadialBulgeWarp>(c, 20 + 80 * u(rng), 2 * u(rng) - 1);
          break;
        case 1:
          w = std::make_shared<SwirlWarp>(c, 20 + 80 * u(rng), 6 * u(rng) - 3);
          break;
        default:
          w = std::make_shared<BumpWarp>(c, 20 + 80 * u(rng),
                                         Eigen::Vector2d(80 * u(rng) - 40, 80 * u(rng) - 40));
      }
      FieldLayer l = test::orbit_layer(w, az, el, width);
      if (k % 2)
        l.basis.kind = BasisKind::kGeodesic;
      else
        l.basis.width_polar_deg = 1 + 89 * u(rng);
      many.add_layer(l);
    }
    out.push_back({"many", std::move(many)});
  }
  {
    // Crushing φ. The rig: every handle moved onto the first one's rest position.
    Project crush = demo;
    for (ProjectLayer& l : crush.layers) {
      const Eigen::Vector2d meet = l.rig.handles.at(0).rest;
      for (RigHandle& h : l.rig.handles) h.translation = meet - h.rest;
    }
    DeformationField f = build_field(crush);
    const Eigen::Vector2d centre(200, 200);
    auto affine_about = [&](const Eigen::Matrix2d& a) {
      return std::make_shared<AffineWarp>(a, centre - a * centre);  // φ(centre) = centre
    };
    f.add_layer(test::orbit_layer(affine_about(1e-3 * Eigen::Matrix2d::Identity()), 0, 10, 30));
    f.add_layer(test::orbit_layer(affine_about((Eigen::Matrix2d() << 1, 0, 0, 0).finished()), 30, 0, 30));
    f.add_layer(test::orbit_layer(std::make_shared<RadialBulgeWarp>(centre, 60, -1.0), -20, -10, 30));
    out.push_back({"compressive", std::move(f)});
  }
  return out;
}

std::vector<OrbitView> sweep_views(const DeformationField& f) {
  std::vector<OrbitView> views;
  for (double el : {-90.0, -89.999, -45.0, 0.0, 10.0, 45.0, 89.999, 90.0})
    for (double az : {-180.0, -179.999, -135.0, -90.0, -1e-9, 0.0, 45.0, 90.0, 135.0, 179.999, 180.0})
      views.push_back({deg_to_rad(az), deg_to_rad(el)});  // −180° left unwrapped on purpose
  for (const FieldLayer& l : f.layers()) {
    views.push_back(l.view);                                                          // at the key view
    views.push_back({wrap_angle(l.view.azimuth + std::numbers::pi), -l.view.polar});  // opposite it
    views.push_back({l.view.azimuth, std::numbers::pi / 2});
    views.push_back({l.view.azimuth, -std::numbers::pi / 2});
  }
  return views;
}

// Points where the lift divides or its gates switch, for every layer: the eye, the camera plane, the
// clip depth and its ramp, the depth range's edges, a point 10⁶ away along the view axis.
std::vector<Eigen::Vector3d> special_points(const DeformationField& f) {
  std::vector<Eigen::Vector3d> pts = {Eigen::Vector3d::Zero(), Eigen::Vector3d(1e4, -1e4, 1e4)};
  for (const FieldLayer& l : f.layers()) {
    const Camera& c = l.camera;
    const LayerDepth& d = l.depth;
    std::vector<Eigen::Vector3d> cam = {{0, 0, 0},
                                        {0.3, -0.2, 0},
                                        {5, 5, 0},
                                        {0, 0, d.min_depth},
                                        {0.1, 0.1, d.min_depth + 0.5 * d.min_depth_falloff},
                                        {50, -50, d.min_depth},
                                        {0, 0, -1},
                                        {0, 0, 1e6}};
    if (d.use_range)
      for (double z : {d.near - d.falloff, d.near, d.far, d.far + d.falloff}) cam.push_back({0.05, 0.02, z});
    for (const auto& p : cam) pts.push_back(c.to_world(p));
  }
  return pts;
}

// The demo splats plus the special points as tiny splats.
SplatCloud test_cloud(const std::vector<Eigen::Vector3d>& extra) {
  const SplatCloud& all = demo_model().splats;
  SplatCloud base;  // every second splat of the demo: enough to cover it, half the time
  base.resize((all.size() + 1) / 2, all.sh_degree, true);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(base.size()); ++i) {
    base.positions.row(i) = all.positions.row(2 * i);
    base.log_scales.row(i) = all.log_scales.row(2 * i);
    base.rotations.row(i) = all.rotations.row(2 * i);
    base.opacity_logits[i] = all.opacity_logits[2 * i];
    base.sh_dc.row(i) = all.sh_dc.row(2 * i);
    base.sh_rest.row(i) = all.sh_rest.row(2 * i);
    base.normals.row(i) = all.normals.row(2 * i);
  }
  SplatCloud c;
  const size_t n = base.size() + extra.size();
  c.resize(n, base.sh_degree, true);
  const auto nb = static_cast<Eigen::Index>(base.size());
  c.positions.topRows(nb) = base.positions;
  c.log_scales.topRows(nb) = base.log_scales;
  c.rotations.topRows(nb) = base.rotations;
  c.opacity_logits.head(nb) = base.opacity_logits;
  c.sh_dc.topRows(nb) = base.sh_dc;
  c.sh_rest.topRows(nb) = base.sh_rest;
  c.normals.topRows(nb) = base.normals;
  for (size_t k = 0; k < extra.size(); ++k) {
    const auto r = nb + static_cast<Eigen::Index>(k);
    c.positions.row(r) = extra[k].cast<float>().transpose();
    c.log_scales.row(r) << -5.f, -4.f, -6.f;
    c.rotations.row(r) = Eigen::RowVector4f(0.9f, 0.1f, -0.3f, 0.2f).normalized();  // unit, as the demo's
    c.opacity_logits[r] = 1.f;
    c.sh_dc.row(r) = base.sh_dc.row(0);
    c.sh_rest.row(r) = base.sh_rest.row(0);
    c.normals.row(r) << 0.f, 0.6f, 0.8f;
  }
  return c;
}

std::string view_text(const OrbitView& v) {
  std::ostringstream s;
  s.precision(10);
  s << rad_to_deg(v.azimuth) << "," << rad_to_deg(v.polar);
  return s.str();
}

// First non-finite entry of a float array, or −1.
template <typename It>
long first_nonfinite(It begin, It end) {
  for (It it = begin; it != end; ++it)
    if (!std::isfinite(*it)) return static_cast<long>(it - begin);
  return -1;
}

TEST(FieldFinite, NoNaNAtAnyViewOnAnyProject) {
  size_t checked_views = 0;
  for (NamedField& nf : fields()) {
    const DeformationField& f = nf.field;
    const std::vector<Eigen::Vector3d> extra = special_points(f);
    const SplatCloud cloud = test_cloud(extra);
    const size_t n = cloud.size();
    const SplatDeformer deformer(cloud);
    SplatCloud baked;
    DeformedSplatGeometry g;
    std::vector<float> jac(9 * n);
    RowPoints3f pts(static_cast<Eigen::Index>(n), 3);
    float max_move = 0.f, min_det = 1.f;  // the sweep is not vacuous: the fields move and crush splats
    for (const OrbitView& v : sweep_views(f)) {
      SCOPED_TRACE(nf.name + " at view " + view_text(v));
      ++checked_views;
      // Float hot path.
      f.evaluate(cloud.positions.data(), n, v, pts.data(), jac.data());
      ASSERT_EQ(first_nonfinite(pts.data(), pts.data() + pts.size()), -1);
      ASSERT_EQ(first_nonfinite(jac.begin(), jac.end()), -1);
      max_move = std::max(max_move, (pts - cloud.positions).rowwise().norm().maxCoeff());
      for (size_t i = 0; i < n; ++i)
        min_det = std::min(
            min_det,
            std::abs(
                Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(&jac[9 * i]).determinant()));
      // Double reference at the special points.
      for (const Eigen::Vector3d& p : extra) {
        Eigen::Matrix3d J;
        const Eigen::Vector3d q = f.evaluate_point(p, v, &J);
        ASSERT_TRUE(q.allFinite() && J.allFinite()) << "at " << p.transpose();
      }
      // Bake path.
      deform_splats(f, v, cloud, baked);
      ASSERT_EQ(first_nonfinite(baked.positions.data(), baked.positions.data() + baked.positions.size()), -1);
      ASSERT_EQ(first_nonfinite(baked.log_scales.data(), baked.log_scales.data() + baked.log_scales.size()),
                -1);
      ASSERT_EQ(first_nonfinite(baked.sh_rest.data(), baked.sh_rest.data() + baked.sh_rest.size()), -1);
      ASSERT_EQ(first_nonfinite(baked.normals.data(), baked.normals.data() + baked.normals.size()), -1);
      for (Eigen::Index i = 0; i < baked.rotations.rows(); ++i)
        ASSERT_NEAR(baked.rotations.row(i).norm(), 1.f, 1e-4f) << "splat " << i;
      for (Eigen::Index i = 0; i < baked.normals.rows(); ++i) {
        const float len = baked.normals.row(i).norm();
        ASSERT_TRUE(std::abs(len - 1.f) < 1e-4f || len == 0.f) << "splat " << i << " normal length " << len;
      }
      // Per-frame path.
      deformer.update(f, v, g, true);
      ASSERT_EQ(first_nonfinite(g.positions.data(), g.positions.data() + g.positions.size()), -1);
      ASSERT_EQ(first_nonfinite(g.cov6.begin(), g.cov6.end()), -1);
      ASSERT_EQ(g.sh_rotation.size(), 4 * n);
      for (size_t k = 0; k < n; ++k) {
        const Eigen::Map<const Eigen::Vector4f> q(g.sh_rotation.data() + 4 * k);
        ASSERT_NEAR(q.norm(), 1.f, 1e-4f) << "row " << k;
      }
    }
    SCOPED_TRACE(nf.name);
    EXPECT_GT(max_move, 0.05f);  // the bunny is 2 units tall: its edits move splats by tenths
    if (nf.name == "compressive") {
      EXPECT_LT(min_det, 1e-4f);
    }
  }
  EXPECT_GT(checked_views, 6u * 88u);
}

}  // namespace
}  // namespace anamorph
