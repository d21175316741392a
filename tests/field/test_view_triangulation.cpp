// The VDG key-view triangulation: a partition of unity on the whole sphere for any number, layout and
// order of views (1, 2, antipodal, 3, on one great circle, at one elevation, in a hemisphere, many).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/field/view_triangulation.h"

namespace anamorph {
namespace {

using Dirs = std::vector<Eigen::Vector3d>;

Eigen::Vector3d view_dir(double az_deg, double el_deg) {
  return orbit_direction({deg_to_rad(az_deg), deg_to_rad(el_deg)});
}

// Views at one elevation: coplanar on the sphere (a small circle, or the equator at 0).
Dirs ring(double el_deg, std::vector<double> az_deg) {
  Dirs d;
  for (double a : az_deg) d.push_back(view_dir(a, el_deg));
  return d;
}

Dirs random_sphere(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Dirs d;
  while (d.size() < n) {
    const Eigen::Vector3d v(g(rng), g(rng), g(rng));
    if (v.norm() > 1e-3) d.push_back(v.normalized());
  }
  return d;
}

double sum(const std::vector<double>& w) { return std::accumulate(w.begin(), w.end(), 0.0); }

// The sets the VDG mode meets: every degenerate layout, and a few general ones.
struct Case {
  const char* name;
  Dirs dirs;
};
std::vector<Case> cases() {
  return {
      {"two views", {view_dir(0, 0), view_dir(40, 10)}},
      {"three views", {view_dir(0, 0), view_dir(30, 5), view_dir(10, 35)}},
      {"three at one elevation", ring(30, {-20, 0, 25})},
      {"four at one elevation", ring(-25, {0, 90, 180, 270})},
      {"five at one elevation, uneven", ring(50, {-170, -60, 10, 45, 120})},
      {"three on the equator", ring(0, {0, 90, 180})},
      {"four on the equator, within half a turn", ring(0, {-80, -10, 30, 70})},
      {"hemisphere",
       {view_dir(0, 10), view_dir(60, 20), view_dir(-50, 30), view_dir(10, 70), view_dir(170, 80)}},
      {"ring and its pole",
       [] {
         Dirs d = ring(20, {0, 72, 144, 216, 288});
         d.push_back(view_dir(0, 90));
         return d;
       }()},
      {"octahedron", {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}},
      {"random", random_sphere(6, 3)},
  };
}

// V − E + F = 2 over the real and virtual directions: the faces close the sphere, each edge shared by
// two faces.
void expect_closed_surface(const ViewTriangulation& t, const std::string& what) {
  size_t corners = 0;
  for (size_t f = 0; f < t.face_count(); ++f) corners += t.face(f).size();
  ASSERT_EQ(corners % 2, 0u) << what;
  const long v = static_cast<long>(t.distinct_count() + t.virtual_count());
  const long e = static_cast<long>(corners / 2), f = static_cast<long>(t.face_count());
  EXPECT_EQ(v - e + f, 2) << what << ": V " << v << " E " << e << " F " << f;
}

TEST(ViewTriangulation, EverySetIsAPartitionOfUnityExactAtItsViews) {
  for (const Case& c : cases()) {
    const ViewTriangulation t(c.dirs);
    ASSERT_GT(t.face_count(), 0u) << c.name;
    expect_closed_surface(t, c.name);
    for (size_t k = 0; k < c.dirs.size(); ++k) {
      const auto w = t.weights(c.dirs[k]);
      EXPECT_EQ(w[k], 1.0) << c.name << " view " << k;
    }
    for (const Eigen::Vector3d& v : random_sphere(400, 7)) {
      const auto w = t.weights(v);
      EXPECT_NEAR(sum(w), 1.0, 1e-12) << c.name;
      for (double x : w) {
        EXPECT_GE(x, 0.0) << c.name;
        EXPECT_TRUE(std::isfinite(x)) << c.name;
      }
    }
  }
}

TEST(ViewTriangulation, WeightsDoNotDependOnTheOrderOfTheViews) {
  // Every permutation of each set: the weight of each view is the same, to the last bit.
  const Dirs queries = random_sphere(60, 11);
  for (const Case& c : cases()) {
    const ViewTriangulation ref(c.dirs);
    std::vector<std::vector<double>> expect;
    for (const auto& v : queries) expect.push_back(ref.weights(v));
    std::vector<size_t> perm(c.dirs.size());
    std::iota(perm.begin(), perm.end(), size_t{0});
    size_t orders = 0;
    double worst = 0;
    do {
      Dirs d;
      for (size_t i : perm) d.push_back(c.dirs[i]);
      const ViewTriangulation t(d);
      ASSERT_EQ(t.face_count(), ref.face_count()) << c.name;
      for (size_t q = 0; q < queries.size(); ++q) {
        const auto w = t.weights(queries[q]);
        for (size_t i = 0; i < perm.size(); ++i) worst = std::max(worst, std::abs(w[i] - expect[q][perm[i]]));
      }
      ++orders;
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_EQ(worst, 0.0) << c.name << " over " << orders << " orders";
  }
}

TEST(ViewTriangulation, ThreeViewsShareTheTriangleBetweenThem) {
  // The reported failure: three key views (or views at one elevation) gave an inward face for some
  // orders, so no face and no weight at all. Between the views all three now act, for every order.
  for (const Dirs& d : {Dirs{view_dir(0, 0), view_dir(30, 5), view_dir(10, 35)}, ring(30, {-20, 0, 25})}) {
    std::vector<size_t> perm = {0, 1, 2};
    do {
      const ViewTriangulation t({d[perm[0]], d[perm[1]], d[perm[2]]});
      const Eigen::Vector3d mid = (d[0] + d[1] + d[2]).normalized();
      const auto w = t.weights(mid);
      for (double x : w) EXPECT_GT(x, 0.2);
      EXPECT_NEAR(sum(w), 1.0, 1e-12);
      // The weights are the barycentric coordinates of where the ray meets the views' plane.
      Eigen::Matrix3d p;
      for (int i = 0; i < 3; ++i) p.col(i) = d[perm[static_cast<size_t>(i)]];
      Eigen::Vector3d bary = p.inverse() * mid;
      bary /= bary.sum();
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(w[static_cast<size_t>(i)], bary[i], 1e-12);
    } while (std::next_permutation(perm.begin(), perm.end()));
  }
}

TEST(ViewTriangulation, CocircularViewsMakeOneSymmetricFace) {
  // A cube's corners: 6 square faces (not 12 triangles split along arbitrary diagonals); at a face's
  // centre its 4 corners share equally.
  Dirs cube;
  for (int i = 0; i < 8; ++i) cube.push_back(Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1));
  const ViewTriangulation t(cube);
  EXPECT_EQ(t.face_count(), 6u);
  EXPECT_EQ(t.virtual_count(), 0u);
  const auto w = t.weights(Eigen::Vector3d(1, 0, 0));
  for (size_t k = 0; k < 8; ++k) EXPECT_NEAR(w[k], cube[k].x() > 0 ? 0.25 : 0.0, 1e-12) << k;
  // On an edge the weights are linear along it (Wachspress reduces to the edge's own interpolation).
  const auto e = t.weights(Eigen::Vector3d(1, 1, 0.3));
  for (size_t k = 0; k < 8; ++k) {
    // v = 0.35·(1, 1, −1) + 0.65·(1, 1, 1)
    const double expect = cube[k].x() < 0 || cube[k].y() < 0 ? 0.0 : cube[k].z() < 0 ? 0.35 : 0.65;
    EXPECT_NEAR(e[k], expect, 1e-12) << k;
  }
  // Six views at one elevation: one hexagonal face above, the top pole and the bottom pole both see
  // all six equally.
  const ViewTriangulation r(ring(40, {0, 60, 120, 180, 240, 300}));
  size_t hexagons = 0;
  for (size_t f = 0; f < r.face_count(); ++f) hexagons += r.face(f).size() == 6;
  EXPECT_EQ(hexagons, 1u);
  for (double y : {1.0, -1.0})
    for (double x : r.weights(Eigen::Vector3d(0, y, 0))) EXPECT_NEAR(x, 1.0 / 6.0, 1e-12) << y;
}

TEST(ViewTriangulation, WeightsAreContinuousEverywhere) {
  // Walk along great circles in 1e-4 rad steps: no weight jumps (a discontinuity, e.g. at the poles
  // of views on one circle or opposite a hemisphere of views, would show as a step of order 1).
  std::vector<Case> all = cases();
  all.push_back({"antipodal pair", {view_dir(0, 0), view_dir(180, 0)}});
  all.push_back({"one view", {view_dir(20, 20)}});
  // A step that moves a weight by more than 2e-3 (a thin face has a steep gradient) is walked again in
  // 100 sub-steps: a steep but continuous weight then moves 100× less per sub-step, a jump does not.
  std::mt19937 rng(13);
  const double h = 2e-4;
  const auto jump = [](const std::vector<double>& x, const std::vector<double>& y) {
    double m = 0;
    for (size_t k = 0; k < x.size(); ++k) m = std::max(m, std::abs(x[k] - y[k]));
    return m;
  };
  for (const Case& c : all) {
    const ViewTriangulation t(c.dirs);
    double worst_fine = 0;
    int steep = 0;
    for (int path = 0; path < 9; ++path) {
      const Dirs ends = random_sphere(2, static_cast<unsigned>(rng()));
      // Great circles through the special directions too (the pole of a ring, a view's antipode).
      const Eigen::Vector3d a = ends[0];
      Eigen::Vector3d b = path % 3 == 0 ? Eigen::Vector3d(0, 1, 0) : path % 3 == 1 ? -c.dirs[0] : ends[1];
      b = (b - b.dot(a) * a).normalized();
      const auto at = [&](double s) { return t.weights(std::cos(s) * a + std::sin(s) * b); };
      std::vector<double> prev = at(0);
      for (double s = h; s < 2 * std::numbers::pi; s += h) {
        const auto w = at(s);
        if (jump(w, prev) > 2e-3) {
          ++steep;
          std::vector<double> sub_prev = at(s - h);
          for (int i = 1; i <= 100; ++i) {
            const auto sub = at(s - h + i * h / 100);
            worst_fine = std::max(worst_fine, jump(sub, sub_prev));
            sub_prev = sub;
          }
        }
        prev = w;
      }
    }
    EXPECT_LT(worst_fine, 2e-3) << c.name << " (" << steep << " steep steps)";
  }
}

TEST(ViewTriangulation, HemisphereOfViewsKeepsItsOwnFacesAndFadesToItsRim) {
  // Four views above the horizon, the top one inside: the hull misses the origin, so one virtual
  // direction (opposite their mean) closes it. Between the views only the views' own faces act.
  const Dirs d = {view_dir(0, 10), view_dir(120, 10), view_dir(-120, 10), view_dir(0, 90)};
  const ViewTriangulation t(d);
  EXPECT_EQ(t.virtual_count(), 1u);
  expect_closed_surface(t, "hemisphere");
  const Eigen::Vector3d inside = (d[0] + d[1] + d[3]).normalized();
  const auto w = t.weights(inside);
  EXPECT_NEAR(w[0] + w[1] + w[3], 1.0, 1e-12);
  EXPECT_EQ(w[2], 0.0);
  // Straight below, opposite the views, the blend is the average of the rim views (the top one is not
  // on the rim, so it has no weight there).
  const auto below = t.weights(Eigen::Vector3d(0, -1, 0));
  for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(below[k], 1.0 / 3.0, 1e-12);
  EXPECT_EQ(below[3], 0.0);
}

TEST(ViewTriangulation, DegenerateSets) {
  EXPECT_EQ(ViewTriangulation().size(), 0u);
  EXPECT_TRUE(ViewTriangulation(Dirs{}).weights(Eigen::Vector3d(1, 0, 0)).empty());
  // One view: weight 1 everywhere.
  EXPECT_EQ(ViewTriangulation({{0, 0, 1}}).weights({1, 0, 0})[0], 1.0);
  // Two views 90° apart: on the arc between them the weights are the edge's (those of any face
  // on it): v = a·p0 + b·p1, w = (a, b)/(a + b); the midpoint gets ½ each.
  const ViewTriangulation two({{0, 0, 1}, {1, 0, 0}});
  const auto w = two.weights(Eigen::Vector3d(1, 0, 1));
  EXPECT_NEAR(w[0], 0.5, 1e-12);
  EXPECT_NEAR(w[1], 0.5, 1e-12);
  const double a = deg_to_rad(30);
  EXPECT_NEAR(two.weights(Eigen::Vector3d(std::sin(a), 0, std::cos(a)))[1],
              std::sin(a) / (std::sin(a) + std::cos(a)), 1e-12);
  // Off the arc the weights stay a partition of unity; the poles of their circle see both equally.
  const auto pole = two.weights(Eigen::Vector3d(0, 1, 0));
  EXPECT_NEAR(pole[0], 0.5, 1e-12);
  // Two opposite views: linear in the angle to each.
  const ViewTriangulation opposite({{0, 0, 1}, {0, 0, -1}});
  EXPECT_NEAR(opposite.weights(Eigen::Vector3d(1, 0, 1))[0], 0.75, 1e-12);
  // Coinciding directions share their weight.
  const ViewTriangulation dup({{0, 0, 1}, {0, 0, 2}, {1, 0, 0}});
  const auto wd = dup.weights(Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(dup.distinct_count(), 2u);
  EXPECT_NEAR(wd[0], 0.5, 1e-12);
  EXPECT_NEAR(wd[1], 0.5, 1e-12);
  EXPECT_THROW(ViewTriangulation({{0, 0, 0}}), InputError);
  EXPECT_THROW(ViewTriangulation({{0, NAN, 1}}), InputError);
  EXPECT_THROW(two.weights(Eigen::Vector3d::Zero()), InputError);
}

TEST(ViewTriangulation, ManyViewsTriangulateTheSphere) {
  // Random views in general position: a triangulated sphere has F = 2V − 4 triangles.
  for (size_t n : {20u, 100u, 200u}) {
    const Dirs d = random_sphere(n, static_cast<unsigned>(n));
    const auto t0 = std::chrono::steady_clock::now();
    const ViewTriangulation t(d);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  %zu views: built in %.1f ms, %zu faces\n", n, ms, t.face_count());
    EXPECT_EQ(t.virtual_count(), 0u);
    EXPECT_EQ(t.face_count(), 2 * n - 4);
    for (const Eigen::Vector3d& v : random_sphere(200, 5)) {
      const auto w = t.weights(v);
      EXPECT_NEAR(sum(w), 1.0, 1e-12);
      EXPECT_LE(std::count_if(w.begin(), w.end(), [](double x) { return x > 0; }), 3);
    }
  }
}

}  // namespace
}  // namespace anamorph
