// The view-dependent field: alignment at a layer's own view, fading away, smoothness in the view,
// composite Jacobians, fast path vs reference, composition vs VDG, bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/grid_affine_warp.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

using test::orbit_layer;

RowPoints3f to_rows(const std::vector<Eigen::Vector3d>& pts) {
  RowPoints3f m(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i)
    m.row(static_cast<Eigen::Index>(i)) = pts[i].cast<float>().transpose();
  return m;
}

std::shared_ptr<const Warp2D> swirl() {
  return std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.5);
}
std::shared_ptr<const Warp2D> bump(double tx, double ty) {
  return std::make_shared<BumpWarp>(Eigen::Vector2d(200, 200), 100.0, Eigen::Vector2d(tx, ty));
}
std::shared_ptr<const Warp2D> grid_bulge() {
  const RadialBulgeWarp b({200, 200}, 90.0, 0.3);
  return std::make_shared<GridAffineWarp>(GridAffineWarp::from_function(
      0, 0, 4.0, 100, 100, [&](const Eigen::Vector2d& q) { return b.map(q, nullptr); }));
}

// Minimal reader of the donut's binary PLY (x y z among float properties) so this test does not
// depend on the io module. Returns an empty cloud when the file is absent.
RowPoints3f read_ply_positions(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  std::string line;
  size_t n = 0, nprops = 0;
  int ix = -1, iy = -1, iz = -1;
  while (std::getline(f, line) && line != "end_header") {
    std::istringstream s(line);
    std::string a, b, c;
    s >> a >> b >> c;
    if (a == "element" && b == "vertex") n = std::stoul(c);
    if (a == "property") {
      if (b != "float") return {};
      if (c == "x") ix = static_cast<int>(nprops);
      if (c == "y") iy = static_cast<int>(nprops);
      if (c == "z") iz = static_cast<int>(nprops);
      ++nprops;
    }
  }
  if (ix < 0 || iy < 0 || iz < 0 || n == 0 || n > 10'000'000) return {};
  RowPoints3f pts(static_cast<Eigen::Index>(n), 3);
  std::vector<float> row(nprops);
  for (size_t i = 0; i < n; ++i) {
    if (!f.read(reinterpret_cast<char*>(row.data()), static_cast<std::streamsize>(4 * nprops))) return {};
    pts.row(static_cast<Eigen::Index>(i)) << row[ix], row[iy], row[iz];
  }
  return pts;
}

// Max over points of |π_k(f_v(p)) − φ_k(π_k(p))| in px, at the layer's own view.
double alignment_error_px(const DeformationField& field, const FieldLayer& l, const RowPoints3f& pts) {
  RowPoints3f out;
  field.evaluate(pts, l.view, out);
  double worst = 0;
  for (Eigen::Index i = 0; i < pts.rows(); ++i) {
    const Eigen::Vector3d p = pts.row(i).transpose().cast<double>();
    const Eigen::Vector2d target = l.warp->map(l.camera.project(p), nullptr);
    const Eigen::Vector2d got = l.camera.project(out.row(i).transpose().cast<double>());
    worst = std::max(worst, (got - target).norm());
  }
  return worst;
}

TEST(DeformationField, AlignsWithTheWarpAtItsOwnView) {
  DeformationField field;
  field.add_layer(orbit_layer(swirl(), 0, 0, 15, "swirl"));
  field.add_layer(orbit_layer(grid_bulge(), 120, 10, 15, "bulge far away"));
  const RowPoints3f pts = to_rows(test::random_ball(5000, 1.0, 1));
  EXPECT_LT(alignment_error_px(field, field.layer(0), pts), 0.1);
  EXPECT_LT(alignment_error_px(field, field.layer(1), pts), 0.1);
}

TEST(DeformationField, AlignsOnRealSplatCentres) {
  RowPoints3f pts = read_ply_positions(std::string(ANAMORPH_SHARED_DATA) + "/splats/donut_fused.ply");
  if (pts.rows() == 0) GTEST_SKIP() << "shared data splats/donut_fused.ply not readable";
  // Centre and scale the donut to the unit ball, as a viewer's orbit would frame it.
  const Eigen::RowVector3f c = pts.colwise().mean();
  pts.rowwise() -= c;
  pts /= pts.rowwise().norm().maxCoeff();
  DeformationField field;
  field.add_layer(orbit_layer(bump(30, -20), 40, 20, 15, "drag"));
  EXPECT_LT(alignment_error_px(field, field.layer(0), pts), 0.1);
}

TEST(DeformationField, FarFromEveryKeyViewIsUndeformed) {
  const RowPoints3f pts = to_rows(test::random_ball(2000, 1.0, 2));
  for (double cutoff : {1e-6, 0.0}) {
    FieldOptions o;
    o.weight_cutoff = cutoff;
    DeformationField field(o);
    field.add_layer(orbit_layer(swirl(), 0, 0, 15));
    field.add_layer(orbit_layer(bump(40, 0), 20, 5, 15));
    RowPoints3f out;
    field.evaluate(pts, {deg_to_rad(110), 0.0}, out);  // 90°+ from both
    EXPECT_LT((out - pts).cwiseAbs().maxCoeff(), 1e-5 * 2.0) << "cutoff " << cutoff;
    if (cutoff > 0) {
      EXPECT_TRUE(field.is_identity({deg_to_rad(110), 0.0}));
    }
  }
}

TEST(DeformationField, SmoothAcrossTheAzimuthWrap) {
  DeformationField field;
  field.add_layer(orbit_layer(swirl(), 175, 0, 20));
  field.add_layer(orbit_layer(bump(30, 10), -170, 5, 20));
  field.add_layer(orbit_layer(grid_bulge(), 0, 0, 20));
  const RowPoints3f pts = to_rows(test::random_ball(300, 1.0, 3));
  const int steps = 3600;  // 0.1° apart
  RowPoints3f prev, cur;
  double max_step = 0, total = 0;
  for (int s = 0; s <= steps; ++s) {
    const double az = -std::numbers::pi + 2 * std::numbers::pi * s / steps;
    field.evaluate(pts, {az, 0.0}, cur);
    if (s > 0) {
      const double step = (cur - prev).rowwise().norm().maxCoeff();
      max_step = std::max(max_step, step);
      total += step;
    }
    prev = cur;
  }
  // The sweep's ends are the same view (−180° = +180°); just either side of it the field must agree.
  RowPoints3f first, just_before;
  field.evaluate(pts, {-std::numbers::pi + 1e-4, 0.0}, first);
  field.evaluate(pts, {std::numbers::pi - 1e-4, 0.0}, just_before);
  const double wrap_step = (first - just_before).rowwise().norm().maxCoeff();
  EXPECT_GT(total, 0.01) << "the sweep must see the edits";
  EXPECT_LT(max_step, 0.01);  // 0.1° steps of a model of radius 1
  EXPECT_LT(wrap_step, 1e-3) << "no jump at ±180°";
}

TEST(DeformationField, FastPathMatchesReference) {
  for (BlendMode mode : {BlendMode::kComposition, BlendMode::kVdg}) {
    FieldOptions o;
    o.mode = mode;
    o.block_size = 64;
    DeformationField field(o);
    auto l0 = orbit_layer(swirl(), 0, 0, 25);
    auto l1 = orbit_layer(bump(25, -10), 15, 10, 25);
    l1.depth.use_range = true;
    l1.depth.near = 2.6;
    l1.depth.far = 3.2;
    l1.depth.falloff = 0.3;
    field.add_layer(l0);
    field.add_layer(l1);
    field.add_layer(orbit_layer(grid_bulge(), -10, -5, 25));
    field.set_vdg_identity_views({{deg_to_rad(90), 0}, {deg_to_rad(-90), 0}, {0, deg_to_rad(80)}});
    const auto pts = test::random_ball(1000, 1.0, 4);
    const RowPoints3f rows = to_rows(pts);
    const OrbitView v{deg_to_rad(6), deg_to_rad(3)};
    RowPoints3f out;
    std::vector<float> jac;
    field.evaluate(rows, v, out, &jac);
    double worst_p = 0, worst_j = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      Eigen::Matrix3d jr;
      const Eigen::Vector3d ref =
          field.evaluate_point(rows.row(static_cast<Eigen::Index>(i)).transpose().cast<double>(), v, &jr);
      worst_p =
          std::max(worst_p, (out.row(static_cast<Eigen::Index>(i)).transpose().cast<double>() - ref).norm());
      const Eigen::Matrix3d jf =
          Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(&jac[9 * i]).cast<double>();
      worst_j = std::max(worst_j, test::rel_err(jf, jr));
    }
    EXPECT_LT(worst_p, 2e-5) << "mode " << static_cast<int>(mode);
    EXPECT_LT(worst_j, 1e-4);
    // Displacements are not trivially zero.
    EXPECT_GT((out - rows).cwiseAbs().maxCoeff(), 0.02);
  }
}

TEST(DeformationField, CompositeJacobianMatchesFiniteDifferences) {
  DeformationField field;
  field.add_layer(orbit_layer(swirl(), 0, 0, 20));
  field.add_layer(orbit_layer(bump(30, 15), 12, -6, 20));
  field.add_layer(
      orbit_layer(std::make_shared<RadialBulgeWarp>(Eigen::Vector2d(190, 210), 90.0, 0.35), -8, 4, 20));
  for (const OrbitView& v : {OrbitView{0.05, 0.02}, OrbitView{0.2, -0.1}, OrbitView{-0.1, 0.05}}) {
    EXPECT_EQ(field.active_layers(v).size(), 3u);
    for (const auto& p : test::random_ball(30, 1.0, 5)) {
      Eigen::Matrix3d j;
      field.evaluate_point(p, v, &j);
      const Eigen::Matrix3d fd =
          test::fd_jacobian([&](const Eigen::Vector3d& x) { return field.evaluate_point(x, v, nullptr); }, p);
      EXPECT_LT(test::rel_err(j, fd), 1e-6);
    }
  }
}

TEST(DeformationField, CompositionDiffersFromVdgAsInThePapersTree) {
  // Layer 1 drags the model right from view 1 (azimuth 0). Layer 2 is authored from view 2 (2° away) on
  // the OUTPUT of layer 1: a swirl about the dragged model's centre. With widths of 90°, at view 2 both
  // weights are ~1 (B1 = 0.99975), so composition gives ≈ Φ2(Φ1(p)); VDG, with keys v1 and v2 and no
  // composition, gives exactly Φ2(p) at v2, which misses layer 1's drag: the two differ by about
  // |Φ1(p) − p| (≈ the 30 px drag lifted to depth, ~0.2 world units near the centre).
  auto l1 = orbit_layer(bump(30, 0), 0, 0, 90, "drag");
  auto l2 =
      orbit_layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(225, 200), 100.0, 0.6), 2, 0, 90, "swirl");
  DeformationField comp;
  comp.add_layer(l1);
  comp.add_layer(l2);
  FieldOptions vo;
  vo.mode = BlendMode::kVdg;
  DeformationField vdg(vo);
  vdg.add_layer(l1);
  vdg.add_layer(l2);
  const OrbitView v2 = l2.view;
  const double b1 = basis_weight(l1.basis, l1.view, v2);
  ASSERT_GT(b1, 0.999);
  double mean_diff = 0, mean_drag = 0, worst_comp = 0, worst_vdg = 0, worst_vs_exact_chain = 0;
  const auto pts = test::random_ball(500, 0.5, 6);
  for (const auto& p : pts) {
    const Eigen::Vector3d phi1 = lift_world(*l1.warp, l1.camera, l1.depth, p, nullptr);
    const Eigen::Vector3d d1 = b1 * phi1 + (1 - b1) * p;
    const Eigen::Vector3d expect_comp = lift_world(*l2.warp, l2.camera, l2.depth, d1, nullptr);
    const Eigen::Vector3d chain = lift_world(*l2.warp, l2.camera, l2.depth, phi1, nullptr);
    const Eigen::Vector3d expect_vdg = lift_world(*l2.warp, l2.camera, l2.depth, p, nullptr);
    const Eigen::Vector3d fc = comp.evaluate_point(p, v2, nullptr);
    const Eigen::Vector3d fv = vdg.evaluate_point(p, v2, nullptr);
    worst_comp = std::max(worst_comp, (fc - expect_comp).norm());
    worst_vs_exact_chain = std::max(worst_vs_exact_chain, (fc - chain).norm());
    worst_vdg = std::max(worst_vdg, (fv - expect_vdg).norm());
    mean_diff += (fc - fv).norm() / pts.size();
    mean_drag += (phi1 - p).norm() / pts.size();
  }
  EXPECT_LT(worst_comp, 1e-12);           // D_2 = Φ2(B1Φ1(p) + (1 − B1)p) exactly
  EXPECT_LT(worst_vs_exact_chain, 1e-3);  // ≈ Φ2∘Φ1 (B1 = 0.99975)
  EXPECT_LT(worst_vdg, 1e-12);            // VDG at a key view = that key's deformation of p
  EXPECT_GT(mean_drag, 0.05);
  EXPECT_GT(mean_diff, 0.7 * mean_drag);  // VDG misses layer 1 at v2
  EXPECT_LT(mean_diff, 1.5 * mean_drag);
  // Half-way between the key views VDG is the average of the two key deformations of p.
  const OrbitView mid{deg_to_rad(1.0), 0.0};
  const auto w = vdg.weights(mid);
  EXPECT_NEAR(w[0], 0.5, 1e-9);
  const Eigen::Vector3d p(0.1, 0.2, 0.3);
  const Eigen::Vector3d avg = 0.5 * lift_world(*l1.warp, l1.camera, l1.depth, p, nullptr) +
                              0.5 * lift_world(*l2.warp, l2.camera, l2.depth, p, nullptr);
  EXPECT_LT((vdg.evaluate_point(p, mid, nullptr) - avg).norm(), 1e-12);
}

TEST(DeformationField, VdgWithoutIdentityViewsActsEverywhereWithThemFades) {
  FieldOptions vo;
  vo.mode = BlendMode::kVdg;
  vo.vdg_auto_identity_views = false;  // only the views set below (the automatic ones: test_vdg_field.cpp)
  DeformationField vdg(vo);
  vdg.add_layer(orbit_layer(bump(30, 0), 0, 0));
  const Eigen::Vector3d p(0, 0, 0);
  const OrbitView back{deg_to_rad(180), 0};
  EXPECT_GT((vdg.evaluate_point(p, back, nullptr) - p).norm(), 0.05);  // one key view: weight 1 anywhere
  vdg.set_vdg_identity_views({{deg_to_rad(90), 0},
                              {deg_to_rad(-90), 0},
                              {deg_to_rad(180), 0},
                              {0, deg_to_rad(90)},
                              {0, deg_to_rad(-90)}});
  EXPECT_LT((vdg.evaluate_point(p, back, nullptr) - p).norm(), 1e-12);
  EXPECT_GT((vdg.evaluate_point(p, {0.0, 0.0}, nullptr) - p).norm(), 0.05);
}

TEST(DeformationField, NegligibleAndDisabledLayersAreSkipped) {
  DeformationField field;
  for (int k = 0; k < 50; ++k) field.add_layer(orbit_layer(bump(10, 0), -180 + 7.2 * k, 0, 3));
  EXPECT_LE(field.active_layers({0.0, 0.0}).size(), 5u);
  field.set_layer_enabled(25, false);  // the layer at azimuth 0
  for (size_t i : field.active_layers({0.0, 0.0})) EXPECT_NE(i, 25u);
}

TEST(DeformationField, PointsBehindTheCameraAreLeftAlone) {
  DeformationField field;
  FieldLayer l = orbit_layer(bump(40, 40), 0, 0, 15);
  field.add_layer(l);
  // Eye at z = 3: points beyond it (world z > 3) are behind the camera.
  std::vector<Eigen::Vector3d> pts = {{0, 0, 3.5}, {0.2, 0.1, 5.0}, {0, 0, 3.0}, {0, 0, 2.9995}};
  const RowPoints3f rows = to_rows(pts);
  RowPoints3f out;
  std::vector<float> jac;
  field.evaluate(rows, l.view, out, &jac);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out.row(i), rows.row(i));
    EXPECT_FLOAT_EQ(jac[9 * i], 1.f);
    EXPECT_FLOAT_EQ(jac[9 * i + 2], 0.f);
  }
  // Just in front of the eye (z_cam = 5e-4 < min_depth): still identity, no NaN.
  EXPECT_TRUE(out.allFinite());
}

TEST(DeformationField, BadInputs) {
  DeformationField field;
  FieldLayer l = orbit_layer(bump(10, 0), 0, 0, 15);
  for (double w : {0.0, -1.0, std::nan("")}) {
    FieldLayer b = l;
    b.basis.width_azimuth_deg = w;
    EXPECT_THROW(field.add_layer(b), InputError);
  }
  FieldLayer nowarp = l;
  nowarp.warp.reset();
  EXPECT_THROW(field.add_layer(nowarp), InputError);
  FieldLayer badcam = l;
  badcam.camera.R(0, 0) = 2.0;
  EXPECT_THROW(field.add_layer(badcam), InputError);
  EXPECT_EQ(field.layer_count(), 0u);
  field.add_layer(l);
  RowPoints3f pts = to_rows({{0, 0, 0}, {0.1, 0, 0}});
  pts(1, 1) = std::nanf("");
  RowPoints3f out;
  try {
    field.evaluate(pts, l.view, out);
    FAIL() << "NaN point must throw by default";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(field.evaluate(pts, {std::nan(""), 0.0}, out), InputError);
  FieldOptions o;
  o.nan_policy = NanPolicy::kPassThrough;
  field.set_options(o);
  std::vector<float> jac;
  field.evaluate(pts, l.view, out, &jac);
  EXPECT_TRUE(std::isnan(out(1, 1)));
  EXPECT_FLOAT_EQ(out(1, 0), 0.1f);
  EXPECT_FLOAT_EQ(jac[9 + 4], 1.f);
  EXPECT_GT((out.row(0) - pts.row(0)).norm(), 0.01f);  // the finite point is still deformed
  o.weight_cutoff = 2.0;
  EXPECT_THROW(field.set_options(o), InputError);
}

TEST(DeformationField, BlockSinkSeesEveryPointOnce) {
  DeformationField field;
  field.add_layer(orbit_layer(swirl(), 0, 0, 15));
  const RowPoints3f pts = to_rows(test::random_ball(3001, 1.0, 8));
  RowPoints3f ref;
  field.evaluate(pts, {0.0, 0.0}, ref);
  RowPoints3f got(pts.rows(), 3);
  std::vector<int> seen(static_cast<size_t>(pts.rows()), 0);
  field.evaluate_blocks(pts.data(), static_cast<size_t>(pts.rows()), {0.0, 0.0}, true,
                        [&](size_t b, size_t n, const float* p, const float* j) {
                          ASSERT_NE(j, nullptr);
                          for (size_t i = 0; i < n; ++i) {
                            ++seen[b + i];
                            for (int c = 0; c < 3; ++c)
                              got(static_cast<Eigen::Index>(b + i), c) = p[3 * i + c];
                          }
                        });
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_EQ(got, ref);
}

}  // namespace
}  // namespace anamorph
