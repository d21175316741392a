// View basis functions and the VDG key-view triangulation.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/field/view_triangulation.h"

namespace anamorph {
namespace {

TEST(ViewBasis, WidthInDegreesGivesSigma) {
  const double w = deg_to_rad(15.0);
  EXPECT_NEAR(basis_sigma_from_width_deg(15.0), 1.0 / (2 * w * w), 1e-12);
  ViewBasis b;
  // One width away in azimuth: exp(−½).
  EXPECT_NEAR(basis_weight(b, {0, 0}, {deg_to_rad(15.0), 0}), std::exp(-0.5), 1e-12);
  EXPECT_DOUBLE_EQ(basis_weight(b, {0.3, 0.2}, {0.3, 0.2}), 1.0);
}

TEST(ViewBasis, BadWidthsThrow) {
  for (double w : {0.0, -5.0, std::nan(""), double(INFINITY)}) {
    ViewBasis b;
    b.width_azimuth_deg = w;
    EXPECT_THROW(validate_basis(b), InputError) << w;
    EXPECT_THROW(basis_weight(b, {0, 0}, {0, 0}), InputError);
    b = {};
    b.width_polar_deg = w;
    EXPECT_THROW(validate_basis(b), InputError);
  }
}

TEST(ViewBasis, AzimuthIsPeriodic) {
  ViewBasis b;
  const double across = basis_weight(b, {deg_to_rad(179.0), 0}, {deg_to_rad(-179.0), 0});
  const double plain = basis_weight(b, {0, 0}, {deg_to_rad(2.0), 0});
  EXPECT_NEAR(across, plain, 1e-12);
}

TEST(ViewBasis, GeodesicIgnoresAzimuthAtThePole) {
  ViewBasis b;
  b.kind = BasisKind::kGeodesic;
  const double pole = std::numbers::pi / 2;
  EXPECT_NEAR(basis_weight(b, {0.0, pole}, {2.0, pole}), 1.0, 1e-12);
  b.kind = BasisKind::kSeparable;
  EXPECT_LT(basis_weight(b, {0.0, pole}, {2.0, pole}), 1e-6);  // the separable basis cannot
}

double sum(const std::vector<double>& w) {
  double s = 0;
  for (double x : w) s += x;
  return s;
}

TEST(ViewTriangulation, OctahedronPartitionOfUnity) {
  std::vector<Eigen::Vector3d> d = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const ViewTriangulation t(d);
  EXPECT_EQ(t.triangle_count(), 8u);
  for (size_t k = 0; k < d.size(); ++k) EXPECT_NEAR(t.weights(d[k])[k], 1.0, 1e-12);
  std::mt19937 rng(5);
  std::normal_distribution<double> n;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d v(n(rng), n(rng), n(rng));
    const auto w = t.weights(v);
    EXPECT_NEAR(sum(w), 1.0, 1e-12);
    int nonzero = 0;
    for (double x : w) {
      EXPECT_GE(x, 0.0);
      nonzero += x > 1e-12;
    }
    EXPECT_LE(nonzero, 3);
    // Continuity: a tiny move changes the weights a little.
    const auto w2 = t.weights(v + 1e-7 * Eigen::Vector3d(1, -1, 0.5));
    for (size_t k = 0; k < w.size(); ++k) EXPECT_NEAR(w[k], w2[k], 1e-5);
  }
}

TEST(ViewTriangulation, CubeCornersCocircularFacesAreConsistent) {
  std::vector<Eigen::Vector3d> d;
  for (int i = 0; i < 8; ++i) d.push_back(Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1));
  const ViewTriangulation t(d);
  EXPECT_EQ(t.triangle_count(), 12u);
  std::mt19937 rng(9);
  std::normal_distribution<double> n;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d v(n(rng), n(rng), n(rng));
    const auto w = t.weights(v), w2 = t.weights(v + 1e-7 * Eigen::Vector3d(0.3, 1, -1));
    EXPECT_NEAR(sum(w), 1.0, 1e-12);
    for (size_t k = 0; k < w.size(); ++k) EXPECT_NEAR(w[k], w2[k], 1e-5);
  }
}

TEST(ViewTriangulation, DegenerateSets) {
  // One view: weight 1 everywhere.
  EXPECT_DOUBLE_EQ(ViewTriangulation({{0, 0, 1}}).weights({1, 0, 0})[0], 1.0);
  // Two views 90° apart: linear in angle along the arc; the midpoint gets ½ each.
  const ViewTriangulation two({{0, 0, 1}, {1, 0, 0}});
  const auto w = two.weights(Eigen::Vector3d(1, 0, 1));
  EXPECT_NEAR(w[0], 0.5, 1e-12);
  EXPECT_NEAR(w[1], 0.5, 1e-12);
  const double a = deg_to_rad(30);
  EXPECT_NEAR(two.weights(Eigen::Vector3d(std::sin(a), 0, std::cos(a)))[1], 1.0 / 3.0, 1e-12);
  // Three views on the equator (azimuth 0, 90, 180 as orbit directions): the circle mode.
  const ViewTriangulation eq({{0, 0, 1}, {1, 0, 0}, {0, 0, -1}});
  const auto we = eq.weights(Eigen::Vector3d(1, 0.2, 1));
  EXPECT_NEAR(we[0], 0.5, 1e-12);
  EXPECT_NEAR(we[1], 0.5, 1e-12);
  // Duplicates share their weight.
  const ViewTriangulation dup({{0, 0, 1}, {0, 0, 1}, {1, 0, 0}});
  const auto wd = dup.weights(Eigen::Vector3d(0, 0, 1));
  EXPECT_NEAR(wd[0], 0.5, 1e-12);
  EXPECT_NEAR(wd[1], 0.5, 1e-12);
  EXPECT_THROW(ViewTriangulation({{0, 0, 0}}), InputError);
}

TEST(ViewTriangulation, HemisphereOutsideUsesBoundaryArc) {
  // Four views in the upper hemisphere; below them the nearest boundary edge decides.
  std::vector<Eigen::Vector3d> d = {{1, 0.3, 0}, {0, 0.3, 1}, {-1, 0.3, 0}, {0, 1, 0}};
  const ViewTriangulation t(d);
  std::mt19937 rng(2);
  std::normal_distribution<double> n;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d v(n(rng), n(rng), n(rng));
    const auto w = t.weights(v), w2 = t.weights(v + 1e-8 * Eigen::Vector3d(1, 1, 1));
    EXPECT_NEAR(sum(w), 1.0, 1e-12);
    for (double x : w) EXPECT_GE(x, 0.0);
    // Continuity below the views too: a tiny move changes the weights a little.
    for (size_t k = 0; k < w.size(); ++k) EXPECT_NEAR(w[k], w2[k], 1e-5) << "view " << k;
  }
  // Just below the edge between views 0 and 1 the weights are that edge's.
  const auto w = t.weights(Eigen::Vector3d(1, 0.2, 1));
  EXPECT_NEAR(w[0] + w[1], 1.0, 1e-12);
}

}  // namespace
}  // namespace anamorph
