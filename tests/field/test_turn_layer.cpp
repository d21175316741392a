// Turn layers (design §29): the part's direction follows the camera within the gains and limits, the
// rest of the model stays bit-identical, the Jacobian matches finite differences, the float kernel the
// double reference, and bad values are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/deformation_field.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

using test::orbit_layer;

std::shared_ptr<const Warp2D> identity_warp() {
  return std::make_shared<AffineWarp>(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
}

// A turn layer at (az, el) degrees: a box of half extent `half` about `centre`, pivot at its centre.
FieldLayer turn_layer(double az_deg, double el_deg, const Eigen::Vector3d& centre, double half,
                      double falloff) {
  FieldLayer l = orbit_layer(identity_warp(), az_deg, el_deg, 30.0, "turn");
  TurnLayer t;
  t.pivot = centre;
  t.box_centre = centre;
  t.box_half = Eigen::Vector3d::Constant(half);
  t.falloff = falloff;
  l.turn = t;
  return l;
}

OrbitView deg(double az, double el) { return {deg_to_rad(az), deg_to_rad(el)}; }

TEST(TurnLayer, PartDirectionFollowsTheCamera) {
  const Eigen::Vector3d c(0.1, 0.2, -0.1);
  DeformationField f;
  f.add_layer(turn_layer(20, 10, c, 2.0, 0.5));  // the whole neighbourhood is inside the box
  const OrbitView vk = deg(20, 10);
  for (const OrbitView v : {deg(50, 25), deg(-40, -30), deg(20, 10), deg(170, 60)}) {
    const Eigen::Vector3d tip = c + 0.7 * orbit_direction(vk);
    const Eigen::Vector3d out = f.evaluate_point(tip, v, nullptr);
    EXPECT_LT((out - (c + 0.7 * orbit_direction(v))).norm(), 1e-12) << rad_to_deg(v.azimuth);
    // The float kernel agrees.
    const float in[3] = {static_cast<float>(tip.x()), static_cast<float>(tip.y()),
                         static_cast<float>(tip.z())};
    float o[3];
    f.evaluate(in, 1, v, o, nullptr);
    EXPECT_LT((Eigen::Vector3f(o[0], o[1], o[2]).cast<double>() - out).norm(), 1e-5);
  }
}

TEST(TurnLayer, AngleIsClampedGainTimesAzimuth) {
  FieldLayer l = turn_layer(30, 0, Eigen::Vector3d::Zero(), 2.0, 0.5);
  l.turn->gain_azimuth = 0.5;
  l.turn->min_azimuth = deg_to_rad(-10);
  l.turn->max_azimuth = deg_to_rad(25);
  DeformationField f;
  f.add_layer(l);
  const Eigen::Vector3d d0 = orbit_direction(deg(30, 0));
  for (double da = -120; da <= 120; da += 7.5) {
    const Eigen::Vector3d out = f.evaluate_point(d0, deg(30 + da, 0), nullptr);
    // The turn about +Y from d0 to out, as an azimuth difference.
    const double got = rad_to_deg(wrap_angle(std::atan2(out.x(), out.z()) - std::atan2(d0.x(), d0.z())));
    const double want = std::clamp(0.5 * da, -10.0, 25.0);
    EXPECT_NEAR(got, want, 1e-9) << "camera turned by " << da << " degrees";
    EXPECT_NEAR(out.y(), 0.0, 1e-12);
  }
  // Elevation: gain 2, limited to 40 degrees.
  l.turn->gain_elevation = 2.0;
  l.turn->max_elevation = deg_to_rad(40);
  f.replace_layer(0, l);
  for (double de : {-20.0, 5.0, 15.0, 30.0}) {
    const Eigen::Vector3d out = f.evaluate_point(d0, deg(30, de), nullptr);
    EXPECT_NEAR(rad_to_deg(std::asin(out.y())), std::clamp(2 * de, -90.0, 40.0), 1e-9) << de;
  }
}

TEST(TurnLayer, FixedAxisTurnsAboutIt) {
  FieldLayer l = turn_layer(0, 0, Eigen::Vector3d::Zero(), 2.0, 0.5);
  l.turn->axis = Eigen::Vector3d(1, 1, 0).normalized();
  l.turn->gain_elevation = 0.0;
  DeformationField f;
  f.add_layer(l);
  const Eigen::Vector3d a = *l.turn->axis;
  const Eigen::Vector3d x(0.3, -0.2, 0.5);
  const Eigen::Vector3d out = f.evaluate_point(x, deg(40, 30), nullptr);
  const Eigen::Vector3d want = Eigen::AngleAxisd(deg_to_rad(40), a) * x;
  EXPECT_LT((out - want).norm(), 1e-12);
}

TEST(TurnLayer, OutsideTheFalloffIsBitIdentical) {
  // A part (box about (0.6, 0.6, 0)) on a ball of points; a rig layer before it.
  const Eigen::Vector3d c(0.6, 0.6, 0.0);
  const auto pts = test::random_ball(4000, 1.0, 7);
  std::vector<float> in(3 * pts.size());
  for (size_t i = 0; i < pts.size(); ++i)
    for (int k = 0; k < 3; ++k) in[3 * i + k] = static_cast<float>(pts[i][k]);
  const OrbitView v = deg(55, 20);
  DeformationField base;
  base.add_layer(orbit_layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 120.0, 0.5), 50, 15));
  DeformationField with = base;
  with.add_layer(turn_layer(40, 10, c, 0.15, 0.1));
  std::vector<float> a(in.size()), b(in.size()), ja(9 * pts.size()), jb(9 * pts.size());
  base.evaluate(in.data(), pts.size(), v, a.data(), ja.data());
  with.evaluate(in.data(), pts.size(), v, b.data(), jb.data());
  size_t outside = 0, moved = 0;
  const TurnLayer& t = *with.layer(1).turn;
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d d(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
    const Eigen::Vector3d e = ((t.box_frame * (d - t.box_centre)).cwiseAbs() - t.box_half).cwiseMax(0.0);
    if (e.norm() > t.falloff * (1 + 1e-5)) {
      ++outside;
      // Bit for bit, not by value: the claim is that these points come back untouched.
      // NOLINTBEGIN(bugprone-suspicious-memory-comparison)
      EXPECT_EQ(std::memcmp(&a[3 * i], &b[3 * i], 3 * sizeof(float)), 0) << "point " << i;
      EXPECT_EQ(std::memcmp(&ja[9 * i], &jb[9 * i], 9 * sizeof(float)), 0) << "point " << i;
      // NOLINTEND(bugprone-suspicious-memory-comparison)
    } else if (e.norm() == 0.0) {
      moved += (Eigen::Vector3f(b[3 * i], b[3 * i + 1], b[3 * i + 2]).cast<double>() - d).norm() > 1e-3;
    }
  }
  EXPECT_GT(outside, 3000u);
  EXPECT_GT(moved, 10u);
}

TEST(TurnLayer, JacobianMatchesFiniteDifferences) {
  for (const bool fixed : {false, true})
    for (const bool always_on : {true, false}) {
      FieldLayer l = turn_layer(10, 5, Eigen::Vector3d(0.2, 0.1, 0.0), 0.2, 0.4);
      l.turn->pivot = Eigen::Vector3d(0.1, -0.2, 0.05);
      l.turn->box_frame =
          Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
      l.turn->box_half = Eigen::Vector3d(0.2, 0.1, 0.15);
      l.turn->gain_azimuth = 1.3;
      l.turn->gain_elevation = -0.7;
      l.turn->always_on = always_on;
      if (fixed) l.turn->axis = Eigen::Vector3d(0.2, 0.9, -0.3).normalized();
      DeformationField f;
      // A rig layer before and after, so that the Jacobian is composed through the stack.
      f.add_layer(
          orbit_layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 150.0, 0.4), 30, 10, 40));
      f.add_layer(l);
      f.add_layer(orbit_layer(
          std::make_shared<BumpWarp>(Eigen::Vector2d(210, 190), 90.0, Eigen::Vector2d(12, -8)), 40, 20, 40));
      const FieldView v(deg(45, 25));
      const auto pts = test::random_ball(300, 0.8, 11);
      std::vector<float> in;
      for (const auto& p : pts)
        for (int k = 0; k < 3; ++k) in.push_back(static_cast<float>(p[k]));
      std::vector<float> out(in.size()), jf(9 * pts.size());
      f.evaluate(in.data(), pts.size(), v, out.data(), jf.data());
      double worst = 0, worst_float = 0, worst_float_p = 0;
      size_t shell = 0;
      for (size_t i = 0; i < pts.size(); ++i) {
        const Eigen::Vector3d p = Eigen::Vector3f(in[3 * i], in[3 * i + 1], in[3 * i + 2]).cast<double>();
        Eigen::Matrix3d j;
        const Eigen::Vector3d q = f.evaluate_point(p, v, &j);
        const Eigen::Matrix3d fd = test::fd_jacobian(
            [&](const Eigen::Vector3d& x) { return f.evaluate_point(x, v, nullptr); }, p, 1e-6);
        worst = std::max(worst, test::rel_err(j, fd));
        Eigen::Matrix3d jfl;
        for (int e = 0; e < 9; ++e) jfl(e / 3, e % 3) = jf[9 * i + e];
        worst_float = std::max(worst_float, test::rel_err(jfl, j));
        worst_float_p =
            std::max(worst_float_p,
                     (Eigen::Vector3f(out[3 * i], out[3 * i + 1], out[3 * i + 2]).cast<double>() - q).norm());
        Eigen::Vector3d g;
        const double s = turn_falloff(*l.turn, p, &g);
        shell += s > 0.05 && s < 0.95;
      }
      EXPECT_GT(shell, 20u);
      EXPECT_LT(worst, 1e-6) << "fixed axis " << fixed << " always on " << always_on;
      EXPECT_LT(worst_float, 2e-4);
      EXPECT_LT(worst_float_p, 2e-5);
    }
}

TEST(TurnLayer, FalloffGradientMatchesFiniteDifferences) {
  TurnLayer t;
  t.box_centre = Eigen::Vector3d(0.1, 0, 0);
  t.box_half = Eigen::Vector3d(0.3, 0.1, 0.2);
  t.box_frame = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.falloff = 0.25;
  for (const auto& p : test::random_ball(500, 0.8, 3)) {
    Eigen::Vector3d g;
    const double s = turn_falloff(t, p, &g);
    ASSERT_GE(s, 0.0);
    ASSERT_LE(s, 1.0);
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[k] = h;
      EXPECT_NEAR(g[k], (turn_falloff(t, p + e) - turn_falloff(t, p - e)) / (2 * h), 1e-5);
    }
  }
}

TEST(TurnLayer, WeightModes) {
  // Always on: the layer acts far from its view; with B_k it fades there.
  FieldLayer l = turn_layer(0, 0, Eigen::Vector3d::Zero(), 2.0, 0.5);
  DeformationField f;
  f.add_layer(l);
  EXPECT_EQ(f.weights(deg(120, 0))[0], 1.0);
  l.turn->always_on = false;
  f.replace_layer(0, l);
  EXPECT_LT(f.weights(deg(180, 0))[0], 1e-6);
  EXPECT_NEAR(f.weights(deg(20, 0))[0], basis_weight(l.basis, l.view, deg(20, 0)), 1e-15);
  // Half weight: turned half way (the angle is scaled, not the displacement).
  const double w = f.weights(deg(20, 0))[0];
  const Eigen::Vector3d out = f.evaluate_point(Eigen::Vector3d(0, 0, 1), deg(20, 0), nullptr);
  EXPECT_NEAR(rad_to_deg(std::atan2(out.x(), out.z())), 20 * w, 1e-9);
  EXPECT_NEAR(out.norm(), 1.0, 1e-12);
}

TEST(TurnLayer, BadValuesAndVdgAreRefused) {
  auto expect_bad = [](const std::function<void(TurnLayer&)>& change, const char* what) {
    FieldLayer l = turn_layer(0, 0, Eigen::Vector3d::Zero(), 0.5, 0.1);
    change(*l.turn);
    DeformationField f;
    EXPECT_THROW(f.add_layer(l), InputError) << what;
  };
  expect_bad([](TurnLayer& t) { t.gain_azimuth = std::nan(""); }, "NaN gain");
  expect_bad([](TurnLayer& t) { t.min_azimuth = 1, t.max_azimuth = 0; }, "inverted limits");
  expect_bad([](TurnLayer& t) { t.falloff = 0; }, "zero falloff");
  expect_bad([](TurnLayer& t) { t.box_half.x() = -1; }, "negative half extent");
  expect_bad([](TurnLayer& t) { t.axis = Eigen::Vector3d(0, 2, 0); }, "axis not unit");
  FieldOptions o;
  o.mode = BlendMode::kVdg;
  DeformationField f(o);
  f.add_layer(turn_layer(0, 0, Eigen::Vector3d::Zero(), 0.5, 0.1));
  EXPECT_THROW(f.evaluate_point(Eigen::Vector3d::Zero(), deg(10, 0), nullptr), InputError);
}

}  // namespace
}  // namespace anamorph
