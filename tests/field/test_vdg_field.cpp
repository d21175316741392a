// The VDG mode of the field (Rademacher 1999): automatic identity views that fade an edit out, exact
// at its key view, continuous in between; the same field whatever the order of the layers.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <numeric>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/lift.h"
#include "anamorph/field/vdg_identity_views.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

using test::orbit_layer;

std::shared_ptr<const Warp2D> bump(double tx, double ty) {
  return std::make_shared<BumpWarp>(Eigen::Vector2d(200, 200), 100.0, Eigen::Vector2d(tx, ty));
}

DeformationField vdg_field(bool auto_identity = true) {
  FieldOptions o;
  o.mode = BlendMode::kVdg;
  o.vdg_auto_identity_views = auto_identity;
  return DeformationField(o);
}

RowPoints3f rows_of(const std::vector<Eigen::Vector3d>& pts) {
  RowPoints3f m(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i)
    m.row(static_cast<Eigen::Index>(i)) = pts[i].cast<float>().transpose();
  return m;
}

// Largest displacement |f_v(p) − p| over the points (double reference).
double max_displacement(const DeformationField& f, const std::vector<Eigen::Vector3d>& pts,
                        const OrbitView& v) {
  double m = 0;
  for (const auto& p : pts) m = std::max(m, (f.evaluate_point(p, v, nullptr) - p).norm());
  return m;
}

TEST(VdgIdentityViews, RingAtTwoAndAHalfWidthsAroundEachKey) {
  ViewBasis b;
  b.width_azimuth_deg = 10;
  b.width_polar_deg = 20;
  const OrbitView key{deg_to_rad(30), deg_to_rad(20)};
  const auto ring = vdg_auto_identity_views({key}, {b});
  ASSERT_EQ(ring.size(), static_cast<size_t>(kVdgRingViews));
  // Along the azimuth direction 2.5·10°, along the elevation direction 2.5·20°, geodesically.
  EXPECT_NEAR(rad_to_deg(view_angle(key, ring[0])), 25.0, 1e-9);
  EXPECT_NEAR(rad_to_deg(view_angle(key, ring[2])), 50.0, 1e-9);
  EXPECT_GT(ring[0].azimuth, key.azimuth);             // east: growing azimuth
  EXPECT_NEAR(rad_to_deg(ring[2].polar), 70.0, 1e-9);  // north: up the meridian
  for (const auto& v : ring) {
    EXPECT_GE(rad_to_deg(view_angle(key, v)), 25.0 - 1e-9);
    EXPECT_LE(rad_to_deg(view_angle(key, v)), 50.0 + 1e-9);
  }
  // The geodesic basis uses the azimuth width both ways; huge widths stop at 120°.
  b.kind = BasisKind::kGeodesic;
  for (const auto& v : vdg_auto_identity_views({key}, {b}))
    EXPECT_NEAR(rad_to_deg(view_angle(key, v)), 25.0, 1e-9);
  b.width_azimuth_deg = 80;
  for (const auto& v : vdg_auto_identity_views({key}, {b}))
    EXPECT_NEAR(rad_to_deg(view_angle(key, v)), 120.0, 1e-9);
  // Two keys 20° apart (rings at 37.5°): no ring view of one lies inside the other's ring.
  const ViewBasis w15;
  const OrbitView k2{deg_to_rad(50), deg_to_rad(20)};
  const auto both = vdg_auto_identity_views({key, k2}, {w15, w15});
  EXPECT_LT(both.size(), 2u * kVdgRingViews);
  for (const auto& v : both) {
    EXPECT_GT(rad_to_deg(view_angle(key, v)), 37.5 - 1e-6);
    EXPECT_GT(rad_to_deg(view_angle(k2, v)), 37.5 - 1e-6);
  }
  EXPECT_THROW(vdg_auto_identity_views({key}, {}), InputError);
  ViewBasis bad;
  bad.width_polar_deg = 0;
  EXPECT_THROW(vdg_auto_identity_views({key}, {bad}), InputError);
}

TEST(VdgField, AnEditIsExactAtItsKeyViewAndVanishesFarAway) {
  DeformationField f = vdg_field();
  const FieldLayer layer = orbit_layer(bump(30, -10), 0, 0, 15);
  f.add_layer(layer);
  EXPECT_EQ(f.vdg_auto_identity_views().size(), static_cast<size_t>(kVdgRingViews));
  const auto pts = test::random_ball(300, 0.8, 21);
  // At the key view: exactly the layer's own deformation of p.
  double at_key = 0;
  for (const auto& p : pts) {
    const Eigen::Vector3d phi = lift_world(*layer.warp, layer.camera, layer.depth, p, nullptr);
    at_key = std::max(at_key, (f.evaluate_point(p, layer.view, nullptr) - phi).norm());
  }
  EXPECT_LT(at_key, 1e-12);
  EXPECT_GT(max_displacement(f, pts, layer.view), 0.05);
  // Far from the key (beyond ~1.1 × the 37.5° ring): no layer acts, and the output is the input, bit
  // for bit, on the fast path too.
  const RowPoints3f rows = rows_of(pts);
  for (const OrbitView v : {OrbitView{deg_to_rad(60), 0}, OrbitView{deg_to_rad(180), 0},
                            OrbitView{deg_to_rad(-90), deg_to_rad(30)}, OrbitView{0, deg_to_rad(85)},
                            OrbitView{0, deg_to_rad(-50)}}) {
    EXPECT_TRUE(f.is_identity(v));
    EXPECT_EQ(f.weights(v)[0], 0.0);
    RowPoints3f out;
    std::vector<float> jac;
    f.evaluate(rows, v, out, &jac);
    EXPECT_EQ((out - rows).cwiseAbs().maxCoeff(), 0.0f);
    for (const auto& p : pts) EXPECT_EQ(f.evaluate_point(p, v, nullptr), p);
  }
  // Without identity views (Rademacher's VDG left alone) the same edit acts from behind the model.
  DeformationField bare = vdg_field(false);
  bare.add_layer(layer);
  EXPECT_TRUE(bare.vdg_auto_identity_views().empty());
  EXPECT_GT(max_displacement(bare, pts, {deg_to_rad(180), 0}), 0.05);
  // The switch takes effect through set_options as well.
  FieldOptions o = bare.options();
  o.vdg_auto_identity_views = true;
  bare.set_options(o);
  EXPECT_TRUE(bare.is_identity({deg_to_rad(180), 0}));
}

TEST(VdgField, TheFadeIsContinuous) {
  // Turn from the key view out past the ring, in every direction around it, in 0.05° steps: the
  // deformation changes a little per step (no jump), falls from its full size to exactly none, and the
  // weight of the layer never rises again once it is 0.
  DeformationField f = vdg_field();
  f.add_layer(orbit_layer(bump(30, -10), 10, 20, 15));
  const OrbitView key{deg_to_rad(10), deg_to_rad(20)};
  const auto pts = test::random_ball(40, 0.8, 22);
  const Eigen::Vector3d d = orbit_direction(key);
  const Eigen::Vector3d east(std::cos(key.azimuth), 0, -std::sin(key.azimuth));
  const Eigen::Vector3d north = d.cross(east);
  double worst_step = 0, worst_weight_step = 0;
  for (int dir = 0; dir < 16; ++dir) {
    const double phi = 2 * std::numbers::pi * (dir + 0.37) / 16;
    const Eigen::Vector3d t = std::cos(phi) * east + std::sin(phi) * north;
    std::vector<Eigen::Vector3d> prev;
    double prev_w = 1.0;
    bool reached_zero = false;
    for (double s = 0; s <= deg_to_rad(50); s += deg_to_rad(0.05)) {
      const Eigen::Vector3d u = std::cos(s) * d + std::sin(s) * t;
      const OrbitView v{std::atan2(u.x(), u.z()), std::asin(std::clamp(u.y(), -1.0, 1.0))};
      const double w = f.weights(v)[0];
      if (reached_zero) {
        EXPECT_EQ(w, 0.0) << "direction " << dir;
      }
      reached_zero = reached_zero || w == 0.0;
      worst_weight_step = std::max(worst_weight_step, std::abs(w - prev_w));
      prev_w = w;
      std::vector<Eigen::Vector3d> now;
      for (const auto& p : pts) now.push_back(f.evaluate_point(p, v, nullptr));
      if (!prev.empty())
        for (size_t i = 0; i < pts.size(); ++i) worst_step = std::max(worst_step, (now[i] - prev[i]).norm());
      prev = std::move(now);
    }
    EXPECT_TRUE(reached_zero) << "direction " << dir;
  }
  EXPECT_GT(max_displacement(f, pts, key), 0.05);
  EXPECT_LT(worst_weight_step, 0.01);  // the weight falls over ~35°, i.e. ~700 steps
  EXPECT_LT(worst_step, 2e-3);
}

TEST(VdgField, NeighbouringEditsBlendIntoEachOther) {
  // Two keys 20° apart with 15° widths: the ring views between them are left out, so half-way the two
  // edits share the view and no identity view dilutes them.
  DeformationField f = vdg_field();
  f.add_layer(orbit_layer(bump(30, 0), 0, 0, 15, "a"));
  f.add_layer(orbit_layer(bump(0, 30), 20, 0, 15, "b"));
  const auto w = f.weights({deg_to_rad(10), 0});
  EXPECT_NEAR(w[0], 0.5, 1e-12);
  EXPECT_NEAR(w[1], 0.5, 1e-12);
  EXPECT_TRUE(f.is_identity({deg_to_rad(120), 0}));
}

TEST(VdgField, TheLayerOrderDoesNotMatter) {
  // Three key views at one elevation (the reported failure: no face for some orders, so VDG did not
  // deform at all), with and without identity views: every order of the layers gives each layer the
  // same weight and the same deformed points.
  const std::vector<FieldLayer> layers = {orbit_layer(bump(30, 0), -20, 30, 15, "a"),
                                          orbit_layer(bump(0, 30), 0, 30, 15, "b"),
                                          orbit_layer(bump(-20, 10), 20, 30, 15, "c")};
  const std::vector<OrbitView> probes = {{deg_to_rad(-5), deg_to_rad(31)},
                                         {deg_to_rad(8), deg_to_rad(27)},
                                         {deg_to_rad(0), deg_to_rad(45)},
                                         {deg_to_rad(30), deg_to_rad(20)}};
  const auto pts = test::random_ball(20, 0.8, 23);
  for (bool auto_identity : {false, true}) {
    std::vector<size_t> perm = {0, 1, 2};
    std::vector<std::vector<double>> ref_w;
    std::vector<std::vector<Eigen::Vector3d>> ref_p;
    do {
      DeformationField f = vdg_field(auto_identity);
      for (size_t i : perm) f.add_layer(layers[i]);
      for (size_t q = 0; q < probes.size(); ++q) {
        const auto wp = f.weights(probes[q]);
        std::vector<double> by_layer(3);
        for (size_t i = 0; i < 3; ++i) by_layer[perm[i]] = wp[i];
        std::vector<Eigen::Vector3d> out;
        for (const auto& p : pts) out.push_back(f.evaluate_point(p, probes[q], nullptr));
        if (ref_w.size() <= q) {
          ref_w.push_back(by_layer);
          ref_p.push_back(out);
          continue;
        }
        for (size_t i = 0; i < 3; ++i) EXPECT_NEAR(by_layer[i], ref_w[q][i], 1e-15);
        for (size_t i = 0; i < pts.size(); ++i) EXPECT_LT((out[i] - ref_p[q][i]).norm(), 1e-12);
      }
    } while (std::next_permutation(perm.begin(), perm.end()));
    // Between the three views the edits act: without identity views all three share the whole weight
    // (their triangle is a face); with them, the ring views above make other faces, yet the keys near
    // the probe still carry most of it.
    const std::vector<double>& between = ref_w[0];
    const double total = between[0] + between[1] + between[2];
    if (!auto_identity) {
      for (double x : between) EXPECT_GT(x, 0.05);
      EXPECT_NEAR(total, 1.0, 1e-12);
    } else {
      EXPECT_GT(total, 0.5);
    }
    double moved = 0;
    for (size_t i = 0; i < pts.size(); ++i) moved = std::max(moved, (ref_p[0][i] - pts[i]).norm());
    EXPECT_GT(moved, 0.02) << "auto identity " << auto_identity;
  }
}

}  // namespace
}  // namespace anamorph
