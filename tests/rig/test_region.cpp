// A rig cut to a region (anamorph/rig/region.h): the mesh covers the silhouette inside the region only,
// the moving handles' weights vanish on the region's border, the map is exactly the identity outside
// the region (double and float paths, beyond the skirt box too) and continuous across its border at
// any pose; polygons, masks and picks; bad regions; rig files with a region.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/rig/region.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_io.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

// The left part of the ellipse (centre (200, 200), semi-axes 120 × 80 turned 20°): a lasso that cuts it
// along x = 220.
std::vector<Eigen::Vector2d> lasso() { return {{60, 80}, {220, 80}, {220, 320}, {60, 320}}; }

RigOptions lasso_options() {
  RigOptions o;
  o.region.polygon = lasso();
  o.region.source = "lasso";
  return o;
}

const Rig& lasso_rig() {
  static const Rig rig =
      build_rig(test::ellipse_mask(), {}, OrbitParams{}, {{140, 190}, {190, 200}}, lasso_options());
  return rig;
}

Rig posed(const Rig& base, std::mt19937& rng) {
  std::uniform_real_distribution<double> t(-40, 40), a(-0.6, 0.6);
  Rig rig = base;
  for (RigHandle& h : rig.handles) {
    h.translation = {t(rng), t(rng)};
    h.rotation = a(rng);
  }
  return rig;
}

// Grid points well outside the region (including beyond the skirt box, which is 100 px wide here).
std::vector<Eigen::Vector2d> outside_points(const SilhouetteRegion& region) {
  std::vector<Eigen::Vector2d> out;
  for (double y = -170.3; y < 580; y += 6.7)
    for (double x = -170.9; x < 580; x += 6.1) {
      const Eigen::Vector2d q(x, y);
      if (!region_contains(region, q) && region_border_distance(region, q) > 1e-7) out.push_back(q);
    }
  return out;
}

void expect_identity_outside(const Rig& rig) {
  const RigWarp warp(rig);
  const std::vector<Eigen::Vector2d> pts = outside_points(rig.silhouette.region);
  ASSERT_GT(pts.size(), 1000u);
  std::vector<float> qx, qy;
  for (const Eigen::Vector2d& q : pts) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d p = warp.map(q, &J);
    ASSERT_EQ(p.x(), q.x()) << "at " << q.transpose();  // bit-identical, not merely close
    ASSERT_EQ(p.y(), q.y()) << "at " << q.transpose();
    ASSERT_EQ(J, Eigen::Matrix2d::Identity()) << "at " << q.transpose();
    qx.push_back(static_cast<float>(q.x()));
    qy.push_back(static_cast<float>(q.y()));
  }
  // The float path (the field's hot loop): zero displacement and the identity Jacobian, exactly.
  const size_t n = qx.size();
  std::vector<float> dx(n, 1.f), dy(n, 1.f), jac(4 * n, 7.f);
  warp.displacement_batch(qx.data(), qy.data(), n, dx.data(), dy.data(), jac.data(), n);
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(dx[i], 0.f) << "at " << pts[i].transpose();
    ASSERT_EQ(dy[i], 0.f) << "at " << pts[i].transpose();
    ASSERT_EQ(jac[i], 1.f);
    ASSERT_EQ(jac[n + i], 0.f);
    ASSERT_EQ(jac[2 * n + i], 0.f);
    ASSERT_EQ(jac[3 * n + i], 1.f);
  }
  // map_batch too.
  std::vector<double> q2, out(2 * pts.size());
  for (const Eigen::Vector2d& q : pts) q2.push_back(q.x()), q2.push_back(q.y());
  warp.map_batch(q2.data(), pts.size(), out.data(), nullptr);
  for (size_t i = 0; i < q2.size(); ++i) ASSERT_EQ(out[i], q2[i]);
}

}  // namespace

TEST(Region, LassoCutsTheMeshAndPinsTheBorder) {
  const Rig& rig = lasso_rig();
  const SilhouetteRegion& region = rig.silhouette.region;
  ASSERT_EQ(region.kind, "polygon");
  ASSERT_EQ(region.outlines.size(), 1u);
  // Every rig triangle lies in the region (its centroid inside) and inside the silhouette.
  for (Eigen::Index f = 0; f < rig.mesh.triangles.rows(); ++f) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) c += rig.mesh.vertices.row(rig.mesh.triangles(f, k)).transpose() / 3.0;
    ASSERT_TRUE(region_contains(region, c)) << "triangle " << f;
    ASSERT_LE(c.x(), 220.0);
  }
  // The cut (x = 220 inside the ellipse) is made of pinned vertices, where every weight is exactly 0.
  const std::vector<int> pinned = region_border_vertices(rig.mesh, region);
  ASSERT_GE(pinned.size(), 10u);
  double lo = 1e9, hi = -1e9;
  for (int v : pinned) {
    EXPECT_NEAR(rig.mesh.vertices(v, 0), 220.0, 1e-6);
    lo = std::min(lo, rig.mesh.vertices(v, 1));
    hi = std::max(hi, rig.mesh.vertices(v, 1));
    for (Eigen::Index j = 0; j < rig.weights.cols(); ++j) ASSERT_EQ(rig.weights(v, j), 0.0);
  }
  EXPECT_GT(hi - lo, 100.0);  // the cut spans the ellipse's height there
  // Elsewhere the weights are a partition of unity with the identity's share: rows in [0, 1].
  for (Eigen::Index v = 0; v < rig.weights.rows(); ++v) {
    ASSERT_GE(rig.weights.row(v).minCoeff(), 0.0);
    ASSERT_LE(rig.weights.row(v).sum(), 1.0 + 1e-12);
  }
  for (size_t j = 0; j < rig.handles.size(); ++j)
    EXPECT_EQ(rig.weights(rig.handles[j].vertex, static_cast<Eigen::Index>(j)), 1.0);
  // The identity's share grows towards the cut: small near the far handle, large next to the cut.
  double near_cut = 1.0, far_from_cut = 0.0;
  for (Eigen::Index v = 0; v < rig.mesh.vertices.rows(); ++v) {
    const double x = rig.mesh.vertices(v, 0), share = 1.0 - rig.weights.row(v).sum();
    if (x > 215 && x < 218) near_cut = std::min(near_cut, share);
    if (x < 150) far_from_cut = std::max(far_from_cut, share);
  }
  EXPECT_GT(near_cut, far_from_cut);
}

TEST(Region, IdentityOutsideTheRegionIsExactAtAnyPose) {
  std::mt19937 rng(7);
  for (int pose = 0; pose < 4; ++pose) {
    SCOPED_TRACE("pose " + std::to_string(pose));
    expect_identity_outside(posed(lasso_rig(), rng));
  }
}

TEST(Region, NoJumpAcrossTheBorderAtAnyPose) {
  std::mt19937 rng(11);
  const SilhouetteRegion& region = lasso_rig().silhouette.region;
  const Eigen::MatrixX2d& P = region.outlines[0].points;
  for (int pose = 0; pose < 6; ++pose) {
    const Rig rig = posed(lasso_rig(), rng);
    const RigWarp warp(rig);
    double moved = 0;  // the handles do move things inside
    for (const RigHandle& h : rig.handles)
      moved = std::max(moved, (warp.map(h.rest, nullptr) - h.rest).norm());
    EXPECT_GT(moved, 1.0);
    const double eps = 1e-6;
    for (Eigen::Index e = 0; e < P.rows(); ++e) {
      const Eigen::Vector2d a = P.row(e).transpose(), b = P.row((e + 1) % P.rows()).transpose();
      const Eigen::Vector2d t = (b - a).normalized(), n(-t.y(), t.x());
      for (double s = 0.01; s < 1.0; s += 0.0123) {
        const Eigen::Vector2d on = a + s * (b - a);
        const Eigen::Vector2d in = warp.map(on + eps * n, nullptr), out = warp.map(on - eps * n, nullptr);
        // The map is Lipschitz: across 2 µpx it moves by µpx, never by a jump (a jump is ≥ 0.1 px here).
        ASSERT_LT((in - out).norm(), 1e-3) << "edge " << e << " at " << on.transpose() << ", pose " << pose;
        ASSERT_LT((warp.map(on, nullptr) - on).norm(), 1e-6) << "the border itself is fixed";
      }
    }
  }
}

TEST(Region, HandlesMoveInsideTheRegion) {
  Rig rig = lasso_rig();
  rig.handles[0].translation = {12, -7};
  const RigWarp warp(rig);
  const Eigen::Vector2d to = warp.map(rig.handles[0].rest, nullptr);
  EXPECT_NEAR(to.x(), rig.handles[0].rest.x() + 12, 1e-9);
  EXPECT_NEAR(to.y(), rig.handles[0].rest.y() - 7, 1e-9);
}

TEST(Region, PickTakesOnePartAndLeavesTheOtherStill) {
  RigOptions o;
  o.region.pick = Eigen::Vector2d(110, 200);
  o.region.source = "--pick 110,200";
  Rig rig = build_rig(test::two_blobs_with_specks(), {}, OrbitParams{}, {{110, 200}}, o);
  EXPECT_EQ(rig.silhouette.region.kind, "pick");
  EXPECT_EQ(rig.silhouette.dropped_specks, 3);
  // Only the left disc (radius 70 + dilation) is meshed; the region is its 8 px neighbourhood.
  for (Eigen::Index v = 0; v < rig.mesh.vertices.rows(); ++v)
    ASSERT_LE((rig.mesh.vertices.row(v).transpose() - Eigen::Vector2d(110, 200)).norm(), 70 + 3 + 2.0);
  EXPECT_TRUE(region_contains(rig.silhouette.region, {110 + 78, 200}));
  EXPECT_FALSE(region_contains(rig.silhouette.region, {110 + 90, 200}));
  EXPECT_FALSE(region_contains(rig.silhouette.region, {290, 200}));
  rig.handles[0].translation = {20, 5};
  expect_identity_outside(rig);
  const RigWarp warp(rig);
  EXPECT_NEAR((warp.map({110, 200}, nullptr) - Eigen::Vector2d(130, 205)).norm(), 0.0, 1e-9);
  const Eigen::Vector2d right(290, 200);
  EXPECT_EQ(warp.map(right, nullptr), right);
}

TEST(Region, MaskRegion) {
  Image m(400, 400, 1, 0);
  for (int y = 0; y < 400; ++y)
    for (int x = 0; x < 200; ++x) *m.pixel(x, y) = 255;  // the left half
  RigOptions o;
  o.region.mask = m;
  o.region.source = "half.png";
  Rig rig = build_rig(test::ellipse_mask(), {}, OrbitParams{}, {{140, 190}}, o);
  EXPECT_EQ(rig.silhouette.region.kind, "mask");
  EXPECT_FALSE(region_border_vertices(rig.mesh, rig.silhouette.region).empty());
  rig.handles[0].translation = {-15, 10};
  expect_identity_outside(rig);
}

TEST(Region, BadRegionsAreClearErrors) {
  auto fails = [](RigOptions o, const std::string& expect,
                  std::vector<Eigen::Vector2d> handles = {{140, 190}}) {
    try {
      build_rig(test::ellipse_mask(), {}, OrbitParams{}, handles, o);
      ADD_FAILURE() << "no error, expected '" << expect << "'";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(o.region.source), std::string::npos) << msg;
      EXPECT_NE(msg.find(expect), std::string::npos) << msg;
    }
  };
  RigOptions o;
  o.region.source = "r.json";
  o.region.polygon = {{10, 10}, {300, 300}, {300, 10}, {10, 300}};  // a bow tie
  fails(o, "intersects itself");
  o.region.polygon = {{10, 10}, {450, 10}, {300, 300}};
  fails(o, "outside the 400x400 image");
  o.region.polygon = {{10, 10}, {100, 10}};
  fails(o, "empty region");
  o.region.polygon = {{10, 10}, {100, 100}, {200, 200}};
  fails(o, "empty region");
  o.region.polygon = {{0, 0}, {40, 0}, {40, 40}, {0, 40}};  // a corner with no silhouette
  fails(o, "contains no part of the silhouette", {});
  o.region.polygon = lasso();
  fails(o, "outside the layer's region", {{300, 200}});
  o.region.polygon.clear();
  o.region.mask = Image(100, 100, 1, 255);
  o.region.source = "small.png";
  fails(o, "is 100x100 but the layer's view is 400x400");
  o.region.mask = Image(400, 400, 1, 0);
  o.region.source = "black.png";
  fails(o, "empty region");
  o.region.mask = Image();
  o.region.pick = Eigen::Vector2d(20, 20);
  o.region.source = "--pick 20,20";
  fails(o, "on the background", {});
  o.region.pick = Eigen::Vector2d(500, 20);
  o.region.source = "--pick 500,20";
  fails(o, "outside the 400x400 image", {});
}

TEST(Region, PolygonFiles) {
  const auto p = parse_region_polygon(R"({"polygon": [[1, 2], [3.5, 4], [5, 6]]})", "r.json");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[1], Eigen::Vector2d(3.5, 4));
  EXPECT_THROW(parse_region_polygon("{", "r.json"), FormatError);
  EXPECT_THROW(parse_region_polygon(R"({"polygn": []})", "r.json"), FormatError);
  EXPECT_THROW(parse_region_polygon(R"({"polygon": [[1, 2, 3]]})", "r.json"), FormatError);
  EXPECT_THROW(parse_region_polygon(R"({"polygon": [[1, 2]], "x": 1})", "r.json"), FormatError);
}

TEST(Region, RigFilesKeepTheRegion) {
  Rig rig = lasso_rig();
  rig.handles[1].translation = {3, 4};
  const std::string text = rig_to_json(rig, "m.ply");
  const Rig back = rig_from_json(text, "t");
  ASSERT_EQ(back.silhouette.region.kind, "polygon");
  ASSERT_EQ(back.silhouette.region.outlines.size(), 1u);
  EXPECT_EQ(back.silhouette.region.outlines[0].points, rig.silhouette.region.outlines[0].points);
  EXPECT_EQ(rig_to_json(back, "m.ply"), text);  // byte-identical again
  // Loaded, it still is the identity outside the region (the skirt and the pinned border come back).
  expect_identity_outside(back);
  // A rig without a region writes no region key (old files stay as they were).
  const Rig plain = build_rig(test::ellipse_mask(), {}, OrbitParams{}, {{140, 190}});
  EXPECT_EQ(rig_to_json(plain).find("region"), std::string::npos);
  // A broken region is a FormatError naming the field.
  std::string bad = text;
  bad.replace(bad.find("\"polygon\""), 9, "\"lasso\"");
  EXPECT_THROW(rig_from_json(bad, "t"), FormatError);
}

TEST(Region, AddedHandlesKeepTheBorderFixed) {
  Rig rig = lasso_rig();
  add_handles(rig, {{100, 220}});
  ASSERT_EQ(rig.handles.size(), 3u);
  for (int v : region_border_vertices(rig.mesh, rig.silhouette.region))
    for (Eigen::Index j = 0; j < rig.weights.cols(); ++j) ASSERT_EQ(rig.weights(v, j), 0.0);
  EXPECT_THROW(add_handles(rig, {{300, 200}}), InputError);  // outside the region
  std::mt19937 rng(3);
  expect_identity_outside(posed(rig, rng));
}
