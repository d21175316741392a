// The GPU field (render/shaders/field.glsl through GpuField) against the C++ reference: per splat
// μ', Σ' and the SH rotation read back from the GPU vs SplatDeformer (the CPU float path), mesh
// vertices and normals vs deform_mesh, for projects authored with the real pipeline (rigs from rendered
// silhouettes): the demo bunny's edits, a real capture, many layers, depth ranges, both bases, VDG; a
// re-posed handle through update_layer_maps; turn layers (a part turned rigidly toward the camera, with
// its falloff shell) composed on a rig layer; and the same source compiled as GLSL ES 3.00.
//
// Tolerances (float on both sides, different operation order and FMA contraction):
//   μ'  |Δ| ≤ 2e-5 × the model's radius (about 20 float ulps of the coordinates, ~1e-3 px in a 400-px
//       layer view: far below anything visible).
//   Σ'  ‖ΔΣ'‖ ≤ 3e-4 ‖Σ'‖ (Frobenius), and rotations ≤ 1e-3 rad apart. Both float paths differ from the
//       double reference (DeformationField::evaluate_point) by up to ~1e-4 on fields of six composed
//       layers with steep depth ramps (the gate's derivative and the chain rule amplify rounding), the
//       CPU path as much as the GPU one (measured: ≤ 1.6e-4 for both); so the GPU is also checked against
//       the double reference on a sample (≤ 5e-4). Dφ is piecewise constant, so a point within float rounding
//       (~1e-5 px) of a rig edge can take the neighbour's Dφ on one side only: at most max(3, n/20000) such
//       splats may differ more in Σ' and rotation (their positions must still agree).
#include <dlfcn.h>
#include <epoxy/egl.h>
#include <epoxy/gl.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/splat_deformer.h"
#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/render/field_shader.h"
#include "anamorph/render/gpu_field.h"
#include "anamorph/rig/rig_warp.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

GpuField* shared_gpu_field(Renderer* r) {
  static std::unique_ptr<GpuField> g;
  if (r && !g) g = std::make_unique<GpuField>();
  return g.get();
}

// NOLINTBEGIN(bugprone-macro-parentheses): g names the declared variable
#define REQUIRE_GPU_FIELD(g) \
  ANAMORPH_REQUIRE_GL(r_);   \
  GpuField* g = shared_gpu_field(r_)
// NOLINTEND(bugprone-macro-parentheses)

MaskRenderer mask_renderer(Renderer& r) {
  return [&r](const Model& m, const Camera& c, const std::optional<Eigen::Vector2f>& range) {
    RenderOptions o;
    o.depth_range = range;
    return r.render(m, c, o).mask;
  };
}

// Handle points inside a mask: the middle of its bounding box's middle row, and the row's ends
// moved 6 px inwards, and the middle column's top moved inwards.
std::vector<Eigen::Vector2d> handle_points(const Image& mask) {
  int x0 = mask.width, x1 = -1, y0 = mask.height, y1 = -1;
  for (int y = 0; y < mask.height; ++y)
    for (int x = 0; x < mask.width; ++x)
      if (mask.pixel(x, y)[0] > 200)
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  const int ym = (y0 + y1) / 2, xm = (x0 + x1) / 2;
  int l = -1, rr = -1, t = -1;
  for (int x = 0; x < mask.width; ++x)
    if (mask.pixel(x, ym)[0] > 200) {
      if (l < 0) l = x;
      rr = x;
    }
  for (int y = 0; y < mask.height && t < 0; ++y)
    if (mask.pixel(xm, y)[0] > 200) t = y;
  std::vector<Eigen::Vector2d> pts = {{l + 6.5, ym + 0.5}, {rr - 5.5, ym + 0.5}};
  if (t >= 0) pts.push_back({xm + 0.5, t + 6.5});
  return pts;
}

struct LayerSpec {
  double az_deg, el_deg, width_deg;
  Eigen::Vector2d move;  // translation of the first handle, px (the others pinned or moved a little)
  BasisKind basis = BasisKind::kSeparable;
  std::optional<Eigen::Vector2d> depth_range = std::nullopt;  // relative to the orbit radius: [a, b]·radius
  double falloff = 0.05;
  std::vector<HandleMove> handles = {};  // explicit handles (else handle_points of the layer's mask)
};

// A project authored through the real pipeline: each layer on the render of the model already
// deformed by the layers before it.
Project author(Renderer& r, const Model& model, const std::vector<LayerSpec>& specs, int size) {
  Project p;
  const OrbitParams op = frame_model(model, {.fov_deg = 50.0, .width = size, .height = size});
  for (const LayerSpec& s : specs) {
    LayerRequest req;
    req.view = {wrap_angle(deg_to_rad(s.az_deg)), deg_to_rad(s.el_deg)};
    req.camera = op;
    req.basis.kind = s.basis;
    req.basis.width_azimuth_deg = req.basis.width_polar_deg = s.width_deg;
    if (s.depth_range) req.depth_range = *s.depth_range * op.radius;
    req.depth_falloff = s.falloff;
    HandleScript script;
    if (!s.handles.empty()) {
      script.handles = s.handles;
    } else {
      const DeformationField f = build_field(p);
      const Camera cam = make_orbit_camera(req.view, op);
      const Image mask = r.render(deform_model(f, req.view, model), cam).mask;
      const std::vector<Eigen::Vector2d> pts = handle_points(mask);
      for (size_t i = 0; i < pts.size(); ++i)
        script.handles.push_back({.at = pts[i],
                                  .translate = i == 0 ? s.move : Eigen::Vector2d(0.0, 0.0),
                                  .rotate_deg = i == 2 ? 8.0 : 0.0});
    }
    p.layers.push_back(author_layer(p, model, req, script, mask_renderer(r)));
  }
  return p;
}

struct Compared {
  size_t n = 0, outliers = 0;
  double pos = 0, cov = 0, rot = 0;         // worst (non-outlier) GPU − CPU: world units, relative, radians
  double cov_ref_gpu = 0, cov_ref_cpu = 0;  // worst Σ' error against the double reference (sampled)
  double moved = 0;                         // largest |μ' − μ|: the field does something
};

// The rest cloud as uploaded: the deformer (its order) and the centres in that order.
struct Rest {
  SplatDeformer dfm;
  std::vector<float> pos;
  explicit Rest(const SplatCloud& cloud) : dfm(cloud), pos(3 * dfm.size()) {
    for (size_t k = 0; k < dfm.size(); ++k)
      for (int c = 0; c < 3; ++c) pos[3 * k + c] = cloud.positions(dfm.order()[k], c);
  }
  void upload(GpuField& g) const {
    std::vector<float> cov(6 * dfm.size());
    for (size_t k = 0; k < dfm.size(); ++k) dfm.rest_covariance(k, cov.data() + 6 * k);
    g.set_splats(pos.data(), cov.data(), dfm.size());
  }
};

// Frobenius distance of two symmetric matrices given as upper triangles (xx xy xz yy yz zz).
double cov_distance(const float* a, const float* b) {
  double d = 0;
  for (int k = 0; k < 6; ++k)
    d += (double(a[k]) - b[k]) * (double(a[k]) - b[k]) * (k == 1 || k == 2 || k == 4 ? 2 : 1);
  return std::sqrt(d);
}

// GPU vs SplatDeformer for one view, and both against the double reference on every 16th splat.
Compared compare_splats(GpuField& g, const DeformationField& f, const Rest& rest, const OrbitView& v,
                        double radius) {
  const SplatDeformer& dfm = rest.dfm;
  DeformedSplatGeometry cpu;
  dfm.update(f, v, cpu, true);
  const size_t n = dfm.size();
  g.set_view(field_gpu_view(f, v));
  g.deform_splats();
  std::vector<float> pos(3 * n), cov(6 * n), rot(4 * n);
  g.read_splats(pos.data(), cov.data(), rot.data());
  Compared c;
  c.n = n;
  const float zero[6] = {0, 0, 0, 0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f pg(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    const Eigen::Vector3f pc = cpu.positions.row(static_cast<Eigen::Index>(i)).transpose();
    c.pos = std::max(c.pos, double((pg - pc).norm()));
    const double norm = cov_distance(cpu.cov6.data() + 6 * i, zero) + 1e-12;
    const double cov_err = cov_distance(cov.data() + 6 * i, cpu.cov6.data() + 6 * i) / norm;
    // The angle between the rotations, 2‖q_gpu ∓ q_cpu‖ to first order (in double: the acos of a
    // float dot product would be off by ~1e-3 rad).
    const Eigen::Vector4d qa(rot[4 * i], rot[4 * i + 1], rot[4 * i + 2], rot[4 * i + 3]);
    const Eigen::Vector4d qb(cpu.sh_rotation[4 * i], cpu.sh_rotation[4 * i + 1], cpu.sh_rotation[4 * i + 2],
                             cpu.sh_rotation[4 * i + 3]);
    const double rot_err = 2.0 * std::min((qa - qb).norm(), (qa + qb).norm());
    if (cov_err > 3e-4 || rot_err > 1e-3) {
      ++c.outliers;
    } else {
      c.cov = std::max(c.cov, cov_err);
      c.rot = std::max(c.rot, rot_err);
    }
    if (i % 16 == 0) {  // against the double-precision reference
      Eigen::Matrix3d J;
      f.evaluate_point(Eigen::Vector3d(rest.pos[3 * i], rest.pos[3 * i + 1], rest.pos[3 * i + 2]), v, &J);
      float rc[6];
      dfm.rest_covariance(i, rc);
      Eigen::Matrix3d S;
      S << rc[0], rc[1], rc[2], rc[1], rc[3], rc[4], rc[2], rc[4], rc[5];
      const Eigen::Matrix3d R = J * S * J.transpose();
      const float ref[6] = {float(R(0, 0)), float(R(0, 1)), float(R(0, 2)),
                            float(R(1, 1)), float(R(1, 2)), float(R(2, 2))};
      c.cov_ref_gpu = std::max(c.cov_ref_gpu, cov_distance(cov.data() + 6 * i, ref) / norm);
      c.cov_ref_cpu = std::max(c.cov_ref_cpu, cov_distance(cpu.cov6.data() + 6 * i, ref) / norm);
    }
  }
  // How far the field moved things (the comparison is not vacuous).
  DeformedSplatGeometry id;
  dfm.update(DeformationField{}, v, id, false);
  for (size_t i = 0; i < n; ++i)
    c.moved = std::max(c.moved, double((cpu.positions.row(static_cast<Eigen::Index>(i)) -
                                        id.positions.row(static_cast<Eigen::Index>(i)))
                                           .norm()));
  std::printf(
      "  view %+7.1f %+6.1f deg, %zu layers act, %zu splats: |dmu| %.1e (radius %.2f), dSigma %.1e (vs "
      "double: "
      "gpu %.1e, cpu %.1e), rotation %.1e rad, outliers %zu, moved %.3f\n",
      v.azimuth * 180 / M_PI, v.polar * 180 / M_PI, f.active_layers(v).size(), n, c.pos, radius, c.cov,
      c.cov_ref_gpu, c.cov_ref_cpu, c.rot, c.outliers, c.moved);
  EXPECT_LE(c.pos, 2e-5 * radius) << "view " << v.azimuth << ", " << v.polar;
  EXPECT_LE(c.cov, 3e-4);
  EXPECT_LE(c.rot, 1e-3);
  EXPECT_LE(c.cov_ref_gpu, 5e-4);
  EXPECT_LE(c.outliers, std::max<size_t>(3, n / 20000)) << "view " << v.azimuth << ", " << v.polar;
  return c;
}

double model_radius(const Model& m) {
  const Eigen::Vector3f lo = m.splats.positions.colwise().minCoeff(),
                        hi = m.splats.positions.colwise().maxCoeff();
  return 0.5 * double((hi - lo).norm());
}

std::vector<OrbitView> views_near(const Project& p) {
  std::vector<OrbitView> v;
  for (const ProjectLayer& l : p.layers) {
    v.push_back(l.rig.view);
    v.push_back({wrap_angle(l.rig.view.azimuth + deg_to_rad(12.0)), l.rig.view.polar - deg_to_rad(6.0)});
  }
  v.push_back({wrap_angle(p.layers.front().rig.view.azimuth + M_PI), 0.3});  // nothing acts
  return v;
}

TEST(GpuField, DemoProjectMatchesSplatDeformer) {
  REQUIRE_GPU_FIELD(g);
  const Model model = make_demo_model(true, {.splat_count = 40000});
  const int size = 400;
  const OrbitParams op = frame_model(model, {.fov_deg = 50.0, .width = size, .height = size});
  auto at = [&](const char* feature, double az, double el) {
    return make_orbit_camera({wrap_angle(deg_to_rad(az)), deg_to_rad(el)}, op)
        .project(demo_feature_point(feature).position.cast<double>());
  };
  // The demo's first two edits (apps/cli/cmd_demo.cpp): big ears from the front, a long nose from the side.
  std::vector<LayerSpec> specs = {
      {0,
       10,
       20,
       {0, 0},
       BasisKind::kSeparable,
       std::nullopt,
       0.05,
       {{at("left_ear_tip", 0, 10), {40, -30}, 0},
        {at("right_ear_tip", 0, 10), {-40, -30}, 0},
        {at("belly", 0, 10), {0, 0}, 0},
        {at("left_foot", 0, 10), {0, 0}, 0},
        {at("chin", 0, 10), {0, 0}, 0}}},
      {90,
       5,
       20,
       {0, 0},
       BasisKind::kSeparable,
       std::nullopt,
       0.05,
       {{at("nose_tip", 90, 5), {-45, 4}, 0},
        {at("head_top", 90, 5), {0, 0}, 0},
        {at("belly", 90, 5), {0, 0}, 0},
        {at("tail", 90, 5), {0, 0}, 0}}},
  };
  const Project p = author(*r_, model, specs, size);
  const DeformationField f = build_field(p);
  g->set_field(pack_field_gpu(f));
  const Rest rest(model.splats);
  rest.upload(*g);
  const double radius = model_radius(model);
  double moved = 0;
  for (const OrbitView& v : views_near(p)) {
    const Compared c = compare_splats(*g, f, rest, v, radius);
    moved = std::max(moved, c.moved);
  }
  EXPECT_GT(moved, 0.05 * radius);  // the edits show
}

TEST(GpuField, ManyLayersDepthRangesBothBasesAndRepose) {
  REQUIRE_GPU_FIELD(g);
  const Model model = make_demo_model(true, {.splat_count = 20000});
  std::vector<LayerSpec> specs = {
      {0, 10, 25, {18, -12}},
      {35, 0, 30, {-15, 10}, BasisKind::kGeodesic},
      {70, 20, 25, {10, 14}, BasisKind::kSeparable, Eigen::Vector2d(0.9, 1.05), 0.04},   // smooth depth range
      {110, -10, 30, {-12, -8}, BasisKind::kGeodesic, Eigen::Vector2d(0.85, 1.0), 0.0},  // hard cut
      {150, 5, 35, {14, 6}},
      {-60, 30, 30, {-10, 12}, BasisKind::kGeodesic},
  };
  Project p = author(*r_, model, specs, 200);
  DeformationField f = build_field(p);
  FieldGpuData data = pack_field_gpu(f);
  g->set_field(data);
  const Rest rest(model.splats);
  rest.upload(*g);
  const double radius = model_radius(model);
  size_t most_active = 0;
  for (const OrbitView& v : views_near(p)) {
    most_active = std::max(most_active, f.active_layers(v).size());
    compare_splats(*g, f, rest, v, radius);
  }
  EXPECT_GE(most_active, 3u);  // views where several layers compose
  // Re-pose a handle of layer 2: only its maps are re-uploaded, and the GPU follows the CPU field.
  ProjectLayer& l = p.layers[2];
  l.rig.handles[0].translation += Eigen::Vector2d(-25, 20);
  auto warp = std::make_shared<RigWarp>(l.rig);
  FieldLayer fl = f.layer(2);
  fl.warp = warp;
  f.replace_layer(2, fl);
  g->update_layer_maps(data, repack_layer_maps(data, 2, *warp));
  EXPECT_GT(compare_splats(*g, f, rest, l.rig.view, radius).moved, 0.0);
  // VDG mode: the same tables, every layer on the original points.
  FieldOptions o = f.options();
  o.mode = BlendMode::kVdg;
  f.set_options(o);
  for (const OrbitView& v : {p.layers[1].rig.view, OrbitView{deg_to_rad(50.0), 0.1}}) {
    const Compared cv = compare_splats(*g, f, rest, v, radius);
    EXPECT_GT(cv.moved, 0.0);
  }
}

TEST(GpuField, RealCaptureMatchesSplatDeformer) {
  const std::filesystem::path file =
      std::filesystem::path(ANAMORPH_SHARED_DATA) / "splats" / "donut_fused.ply";
  if (!std::filesystem::exists(file))
    GTEST_SKIP() << "no real capture at " << file << " (shared data absent)";
  REQUIRE_GPU_FIELD(g);
  Model model;
  model.splats = read_splats(file);
  const Project p = author(*r_, model,
                           {{20, 25, 25, {20, -15}},
                            {-40, 10, 25, {-12, 10}, BasisKind::kGeodesic, Eigen::Vector2d(0.8, 1.1), 0.05}},
                           300);
  const DeformationField f = build_field(p);
  g->set_field(pack_field_gpu(f));
  const Rest rest(model.splats);
  rest.upload(*g);
  const double radius = model_radius(model);
  double moved = 0;
  for (const OrbitView& v : views_near(p)) {
    const Compared c = compare_splats(*g, f, rest, v, radius);
    moved = std::max(moved, c.moved);
  }
  EXPECT_GT(moved, 0.01 * radius);
}

TEST(GpuField, MeshVerticesAndNormalsMatchDeformMesh) {
  REQUIRE_GPU_FIELD(g);
  Model model;
  model.meshes.push_back(make_demo_mesh({.mesh_resolution = 64}));
  const Project p =
      author(*r_, model, {{0, 10, 25, {20, -15}}, {60, 0, 25, {-15, 8}, BasisKind::kGeodesic}}, 300);
  const DeformationField f = build_field(p);
  g->set_field(pack_field_gpu(f));
  const TriMesh& m = model.meshes[0];
  ASSERT_EQ(m.normals.rows(), m.vertices.rows());
  const size_t n = static_cast<size_t>(m.vertices.rows());
  const Eigen::Vector3f lo = m.vertices.colwise().minCoeff(), hi = m.vertices.colwise().maxCoeff();
  const double radius = 0.5 * double((hi - lo).norm());
  double moved = 0;
  for (const OrbitView& v : views_near(p)) {
    const TriMesh cpu = deform_mesh(f, v, m);
    g->set_view(field_gpu_view(f, v));
    std::vector<float> pos(3 * n), nrm(3 * n);
    g->deform_points(m.vertices.data(), m.normals.data(), n, pos.data(), nrm.data());
    double dp = 0, dn = 0;
    size_t off = 0;
    for (size_t i = 0; i < n; ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      dp = std::max(dp, double((Eigen::Vector3f(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]) -
                                cpu.vertices.row(row).transpose())
                                   .norm()));
      const double e =
          (Eigen::Vector3f(nrm[3 * i], nrm[3 * i + 1], nrm[3 * i + 2]) - cpu.normals.row(row).transpose())
              .norm();
      if (e > 1e-3)
        ++off;
      else
        dn = std::max(dn, e);
      moved = std::max(moved, double((cpu.vertices.row(row) - m.vertices.row(row)).norm()));
    }
    EXPECT_LE(dp, 2e-5 * radius);
    EXPECT_LE(dn, 1e-3);
    EXPECT_LE(off, std::max<size_t>(3, n / 20000));
  }
  EXPECT_GT(moved, 0.02 * radius);
}

// Turn layers (field/turn_layer.h) on top of a rig layer: one turning the ears about the head toward the
// camera (yaw and pitch, always on, an upright box), one turning the nose about a fixed tilted axis with
// its basis weight B_k (a tilted box); the falloff shells hold many splats, so the Jacobian's ∇s term is
// exercised. Splats (μ', Σ', rotation) against SplatDeformer and the double reference, mesh vertices and
// normals against deform_mesh, at the key view, views within and beyond the limits, and one where B_k is
// partial.
DeformationField turn_field(Renderer& r, const Model& splat_model, double radius) {
  const Project p = author(r, splat_model, {{0, 10, 25, {16, -10}}}, 300);
  DeformationField f = build_field(p);
  auto feature = [](const char* n) { return demo_feature_point(n).position.cast<double>().eval(); };
  const Eigen::Vector3d ears = 0.5 * (feature("left_ear_tip") + feature("right_ear_tip"));
  FieldLayer a = f.layer(0);
  a.name = "ears turn";
  a.warp = std::make_shared<AffineWarp>(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
  TurnLayer t;
  t.pivot = feature("head_top");
  t.box_centre = ears;
  t.box_half = Eigen::Vector3d(0.25, 0.15, 0.12) * radius;
  t.falloff = 0.2 * radius;
  t.gain_azimuth = 0.8;
  t.min_azimuth = deg_to_rad(-50.0);
  t.max_azimuth = deg_to_rad(40.0);
  t.gain_elevation = 1.0;
  t.min_elevation = deg_to_rad(-20.0);
  t.max_elevation = deg_to_rad(25.0);
  a.turn = t;
  f.add_layer(a);
  FieldLayer b = f.layer(0);
  b.name = "nose turn";
  b.warp = a.warp;
  b.view = {deg_to_rad(30.0), deg_to_rad(5.0)};
  b.basis.width_azimuth_deg = b.basis.width_polar_deg = 60.0;
  TurnLayer u;
  u.pivot = feature("chin");
  u.axis = Eigen::Vector3d(0.2, 1.0, -0.3).normalized();
  u.box_centre = feature("nose_tip");
  u.box_frame = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 0.5, 0).normalized()).toRotationMatrix();
  u.box_half = Eigen::Vector3d(0.1, 0.08, 0.1) * radius;
  u.falloff = 0.15 * radius;
  u.always_on = false;
  u.gain_azimuth = -1.2;
  u.gain_elevation = 0.5;
  b.turn = u;
  f.add_layer(b);
  return f;
}

std::vector<OrbitView> turn_views() {
  std::vector<OrbitView> v;
  for (const auto& [az, el] : std::vector<std::pair<double, double>>{
           {0, 10}, {25, 15}, {-35, 0}, {80, 30}, {-100, -25}, {150, 10}, {60, 5}})
    v.push_back({wrap_angle(deg_to_rad(az)), deg_to_rad(el)});
  return v;
}

TEST(GpuField, TurnLayersMatchSplatDeformer) {
  REQUIRE_GPU_FIELD(g);
  const Model model = make_demo_model(true, {.splat_count = 30000});
  const double radius = model_radius(model);
  const DeformationField f = turn_field(*r_, model, radius);
  ASSERT_TRUE(field_gpu_supported(f));
  const FieldGpuData data = pack_field_gpu(f);
  EXPECT_EQ(data.info[1].tri_count, 0u);
  g->set_field(data);
  const Rest rest(model.splats);
  rest.upload(*g);
  // The same field without its turn layers, to show that the turns move the part.
  DeformationField rig_only;
  rig_only.add_layer(f.layer(0));
  size_t partial = 0;
  double turned = 0;
  for (const OrbitView& v : turn_views()) {
    compare_splats(*g, f, rest, v, radius);
    const std::vector<double> w = f.weights(v);
    partial += w[2] > 0.05 && w[2] < 0.95;
    std::vector<float> pos(3 * rest.dfm.size());
    g->read_splats(pos.data(), nullptr, nullptr);
    DeformedSplatGeometry base;
    rest.dfm.update(rig_only, v, base, false);
    for (size_t i = 0; i < rest.dfm.size(); ++i)
      turned = std::max(turned, double((Eigen::Vector3f(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]) -
                                        base.positions.row(static_cast<Eigen::Index>(i)).transpose())
                                           .norm()));
  }
  EXPECT_GE(partial, 2u);            // views where the nose turn's B_k is partial
  EXPECT_GT(turned, 0.05 * radius);  // the turns move the parts
  // The VDG blend does not take turn layers: refused with the layer's name.
  DeformationField vdg = f;
  FieldOptions o = vdg.options();
  o.mode = BlendMode::kVdg;
  vdg.set_options(o);
  EXPECT_FALSE(field_gpu_supported(vdg));
  try {
    pack_field_gpu(vdg);
    ADD_FAILURE() << "a VDG field with a turn layer was packed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ears turn"), std::string::npos) << e.what();
  }
  FieldGpuData d2 = data;
  EXPECT_THROW(repack_layer_maps(d2, 1, *f.layer(1).warp), InputError);
}

TEST(GpuField, TurnLayersMoveMeshVerticesAndNormalsAsDeformMesh) {
  REQUIRE_GPU_FIELD(g);
  const Model splats = make_demo_model(true, {.splat_count = 20000});
  Model model;
  model.meshes.push_back(make_demo_mesh({.mesh_resolution = 64}));
  const TriMesh& m = model.meshes[0];
  const Eigen::Vector3f lo = m.vertices.colwise().minCoeff(), hi = m.vertices.colwise().maxCoeff();
  const double radius = 0.5 * double((hi - lo).norm());
  const DeformationField f = turn_field(*r_, splats, model_radius(splats));
  g->set_field(pack_field_gpu(f));
  const size_t n = static_cast<size_t>(m.vertices.rows());
  double moved = 0;
  for (const OrbitView& v : turn_views()) {
    const TriMesh cpu = deform_mesh(f, v, m);
    g->set_view(field_gpu_view(f, v));
    std::vector<float> pos(3 * n), nrm(3 * n);
    g->deform_points(m.vertices.data(), m.normals.data(), n, pos.data(), nrm.data());
    double dp = 0, dn = 0;
    for (size_t i = 0; i < n; ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      dp = std::max(dp, double((Eigen::Vector3f(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]) -
                                cpu.vertices.row(row).transpose())
                                   .norm()));
      dn = std::max(dn, double((Eigen::Vector3f(nrm[3 * i], nrm[3 * i + 1], nrm[3 * i + 2]) -
                                cpu.normals.row(row).transpose())
                                   .norm()));
      moved = std::max(moved, double((cpu.vertices.row(row) - m.vertices.row(row)).norm()));
    }
    std::printf("  turn mesh view %+7.1f %+6.1f deg: |dp| %.1e (radius %.2f), |dn| %.1e\n",
                v.azimuth * 180 / M_PI, v.polar * 180 / M_PI, dp, radius, dn);
    EXPECT_LE(dp, 2e-5 * radius);
    EXPECT_LE(dn, 1e-3);
  }
  EXPECT_GT(moved, 0.05 * radius);
}

TEST(GpuField, BadViewsAndTablesAreClearErrors) {
  REQUIRE_GPU_FIELD(g);
  g->set_field(pack_field_gpu(DeformationField{}));
  FieldGpuView v;
  v.layers = {0};
  v.weights = {1.f};
  EXPECT_THROW(g->set_view(v), InputError);  // no layer 0
  v.weights.clear();
  EXPECT_THROW(g->set_view(v), InputError);
  FieldGpuView odd;  // turn angles: 2 per layer or none
  odd.turn = {0.1f};
  EXPECT_THROW(g->set_view(odd), InputError);
  FieldGpuData d = pack_field_gpu(DeformationField{});
  EXPECT_THROW(g->update_layer_maps(d, {0, 5}), InputError);
}

// The same source as GLSL ES 3.00 in an OpenGL ES 3.0 context (what WebGL2 compiles): both entry
// points compile and link with their transform-feedback varyings.
TEST(GpuField, SourceCompilesAsGlslEs300) {
  EGLDisplay dpy = EGL_NO_DISPLAY;
  if (epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_MESA_platform_surfaceless"))
    dpy = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (dpy == EGL_NO_DISPLAY) dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  EGLint major = 0, minor = 0;
  if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor)) GTEST_SKIP() << "no EGL display";
  if (!eglBindAPI(EGL_OPENGL_ES_API)) GTEST_SKIP() << "EGL has no OpenGL ES API";
  const EGLint cfg_attr[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE, EGL_PBUFFER_BIT,
                             EGL_NONE};
  EGLConfig cfg = nullptr;
  EGLint ncfg = 0;
  const bool have_cfg = eglChooseConfig(dpy, cfg_attr, &cfg, 1, &ncfg) && ncfg > 0;
  const EGLint ctx_attr[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, have_cfg ? cfg : nullptr, EGL_NO_CONTEXT, ctx_attr);
  if (ctx == EGL_NO_CONTEXT) {
    eglBindAPI(EGL_OPENGL_API);
    GTEST_SKIP() << "no OpenGL ES 3.0 context through EGL";
  }
  // libepoxy loads libGLESv2.so.2 on the first ES call and aborts the process when it cannot: say so
  // as a failure instead (Debian's libgles2, in scripts/packages-test.txt).
  if (void* gles = dlopen("libGLESv2.so.2", RTLD_LAZY | RTLD_LOCAL); gles != nullptr) {
    dlclose(gles);
  } else {
    const char* why = dlerror();
    eglDestroyContext(dpy, ctx);
    eglBindAPI(EGL_OPENGL_API);
    FAIL() << "libGLESv2.so.2 cannot be loaded (" << (why != nullptr ? why : "?")
           << "): install Debian's libgles2";
  }
  EGLSurface surf = EGL_NO_SURFACE;
  if (have_cfg && !epoxy_has_egl_extension(dpy, "EGL_KHR_surfaceless_context")) {
    const EGLint pb[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    surf = eglCreatePbufferSurface(dpy, cfg, pb);
  }
  // Keep whatever context the other tests use, and restore it after.
  EGLDisplay prev_dpy = eglGetCurrentDisplay();
  EGLContext prev_ctx = eglGetCurrentContext();
  EGLSurface prev_draw = eglGetCurrentSurface(EGL_DRAW), prev_read = eglGetCurrentSurface(EGL_READ);
  ASSERT_TRUE(eglMakeCurrent(dpy, surf, surf, ctx));
  const std::string version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  EXPECT_NE(version.find("OpenGL ES 3"), std::string::npos) << version;
  auto compile = [](GLenum type, const std::string& src, std::string& log) {
    const GLuint s = glCreateShader(type);
    const char* p = src.c_str();
    glShaderSource(s, 1, &p, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    char buf[4096] = {};
    glGetShaderInfoLog(s, sizeof buf, nullptr, buf);
    log = buf;
    return ok ? s : 0u;
  };
  for (FieldEntry entry : {FieldEntry::kSplats, FieldEntry::kMesh}) {
    const std::string vs_src = field_vertex_shader(ShaderTarget::kGles300, entry);
    EXPECT_EQ(vs_src.rfind("#version 300 es\n", 0), 0u);
    EXPECT_NE(vs_src.find(field_glsl()), std::string::npos);  // the one source, unchanged
    std::string log;
    const GLuint vs = compile(GL_VERTEX_SHADER, vs_src, log);
    EXPECT_NE(vs, 0u) << "ES vertex shader: " << log;
    const GLuint fs = compile(GL_FRAGMENT_SHADER, field_null_fragment_shader(ShaderTarget::kGles300), log);
    EXPECT_NE(fs, 0u) << "ES fragment shader: " << log;
    if (!vs || !fs) continue;
    const GLuint prog = glCreateProgram();
    glAttachShader(prog, vs);
    glAttachShader(prog, fs);
    const std::vector<const char*> vary = entry == FieldEntry::kSplats
                                              ? std::vector<const char*>{"v_position", "v_cov", "v_rotation"}
                                              : std::vector<const char*>{"v_position", "v_normal"};
    glTransformFeedbackVaryings(prog, static_cast<GLsizei>(vary.size()), vary.data(), GL_SEPARATE_ATTRIBS);
    glLinkProgram(prog);
    GLint ok = 0;
    glGetProgramiv(prog, GL_LINK_STATUS, &ok);
    char buf[4096] = {};
    glGetProgramInfoLog(prog, sizeof buf, nullptr, buf);
    EXPECT_TRUE(ok) << "ES link: " << buf;
    glDeleteProgram(prog);
    glDeleteShader(vs);
    glDeleteShader(fs);
  }
  eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(dpy, ctx);
  if (surf != EGL_NO_SURFACE) eglDestroySurface(dpy, surf);
  eglBindAPI(EGL_OPENGL_API);
  if (prev_ctx != EGL_NO_CONTEXT) eglMakeCurrent(prev_dpy, prev_draw, prev_read, prev_ctx);
}

}  // namespace
}  // namespace anamorph
