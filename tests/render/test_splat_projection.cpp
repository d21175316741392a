// The CPU splat projection against an independent EWA computation, and CPU culling.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "analytic_ewa.h"
#include "anamorph/render/depth_sort.h"
#include "anamorph/render/splat_projection.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

TEST(SplatProjection, MatchesIndependentEwa) {
  const Camera cam =
      make_orbit_camera({0.7, 0.3}, {.target = {0.1, 0.0, -0.2}, .radius = 3.0, .width = 320, .height = 240});
  const Eigen::Vector3f mu(0.2f, -0.1f, 0.15f), s(0.12f, 0.03f, 0.06f);
  const Eigen::Vector4f q(0.9f, 0.3f, -0.4f, 0.2f);  // unnormalised on purpose
  const SplatCloud cloud = test::one_splat(mu, s, q, 0.7f, {0.2f, 0.5f, 0.9f});
  const ProjectedSplat ps = project_splat(cloud, 0, cam);
  ASSERT_TRUE(ps.visible);
  const Eigen::Matrix2d ref =
      test::analytic_cov2d(cam, mu.cast<double>(), s.cast<double>(), q.cast<double>());
  EXPECT_LT((ps.cov2d.cast<double>() - ref).norm(), 1e-3 * ref.norm());
  EXPECT_LT((ps.center.cast<double>() - cam.project(mu.cast<double>())).norm(), 1e-3);
  EXPECT_LT((ps.conic.cast<double>() * ref - Eigen::Matrix2d::Identity()).norm(), 1e-3);
  EXPECT_NEAR(ps.opacity, 0.7f, 1e-6f);
  // The drawn rectangle's half-axes are the eigen-axes scaled to the α = 1/255 level set.
  const double k2 = 2.0 * std::log(255.0 * 0.7);
  for (const Eigen::Vector2f& a : {ps.axis0, ps.axis1})
    EXPECT_NEAR(a.cast<double>().dot(ref.inverse() * a.cast<double>()), k2, 1e-3 * k2);
  EXPECT_NEAR(ps.axis0.dot(ps.axis1), 0.f, 1e-3f * ps.axis0.norm() * ps.axis1.norm());
  const double lmax = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(ref).eigenvalues()[1];
  EXPECT_EQ(ps.radius, static_cast<int>(std::ceil(3.0 * std::sqrt(lmax))));
}

TEST(SplatProjection, InvalidAndCulled) {
  const Camera cam = test::make_camera(100, 100, 80, 50, 50);
  SplatCloud c = test::one_splat({0, 0, 3}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0});
  test::append(c,
               test::one_splat({0, 0, -3}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0}));  // behind
  test::append(
      c, test::one_splat({0, 0, 0.1f}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0}));  // z < 0.2
  test::append(
      c, test::one_splat({30, 0, 3}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0}));  // off-image
  test::append(c, test::one_splat({0, 0, 8}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0}));  // far
  test::append(c, test::one_splat({0.1f, 0, 3}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0}));
  c.positions(5, 1) = std::nanf("");  // invalid
  test::append(c, test::one_splat({0, 0.1f, 3}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0}));
  c.log_scales(6, 2) = std::numeric_limits<float>::infinity();  // invalid
  const SplatUploadData d = prepare_splats(c);
  EXPECT_EQ(d.invalid, 2u);
  EXPECT_TRUE(std::isnan(d.extent[5]));
  EXPECT_FALSE(project_splat(c, 5, cam).visible);
  EXPECT_FALSE(project_splat(c, 1, cam).visible);
  SplatCullResult r;
  cull_splats(c.positions, d, cam, 0.f, 5.f, r);
  ASSERT_EQ(r.ids.size(), 1u);
  EXPECT_EQ(r.ids[0], 0u);
  EXPECT_FLOAT_EQ(r.depths[0], 3.f);
  cull_splats(c.positions, d, cam, 0.f, 100.f, r);
  EXPECT_EQ(r.ids.size(), 2u);
}

TEST(SplatProjection, ExtentSigmas) {
  EXPECT_EQ(splat_extent_sigmas(0.5f / 255.f), 0.f);
  const float k = splat_extent_sigmas(0.6f);
  EXPECT_NEAR(0.6f * std::exp(-0.5f * k * k), 1.f / 255.f, 1e-6f);
}

}  // namespace
}  // namespace anamorph

namespace anamorph {
namespace {

// Tile binning: every pixel that a splat touches (α ≥ 1/255 by the reference footprint) lies in a
// tile whose list holds the splat, and lists are ascending (back to front).
TEST(SplatProjection, TileBinsCoverEveryFootprint) {
  SplatCloud c;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.7f, 0.7f), ls(-4.5f, -2.f), op(0.02f, 0.99f);
  for (int i = 0; i < 300; ++i) {
    SplatCloud one =
        test::one_splat({u(rng), u(rng), u(rng)}, {std::exp(ls(rng)), std::exp(ls(rng)), std::exp(ls(rng))},
                        {u(rng), u(rng), u(rng), u(rng)}, op(rng), {0.5f, 0.5f, 0.5f});
    if (i == 0)
      c = one;
    else
      test::append(c, one);
  }
  const Camera cam = make_orbit_camera({0.3, 0.2}, {.radius = 2.5, .width = 100, .height = 70});
  const SplatUploadData d = prepare_splats(c);
  SplatCullResult cull;
  cull_splats(c.positions, d, cam, 0.f, 1e9f, cull);
  sort_by_depth(cull.depths, cull.ids);
  TileBins bins;
  bin_splats(c.positions, d, cam, cull.ids, 16, bins);
  ASSERT_EQ(bins.tiles_x, 7);
  ASSERT_EQ(bins.tiles_y, 5);
  ASSERT_EQ(bins.offsets.size(), 36u);
  for (size_t t = 0; t < 35; ++t)
    for (uint32_t e = bins.offsets[t] + 1; e < bins.offsets[t + 1]; ++e)
      ASSERT_LT(bins.entries[e - 1], bins.entries[e]);
  int touched = 0;
  for (size_t k = 0; k < cull.ids.size(); ++k) {
    const ProjectedSplat p = project_splat(c, cull.ids[k], cam);
    if (!p.visible) continue;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const Eigen::Vector2f dd(x + 0.5f - p.center.x(), y + 0.5f - p.center.y());
        if (p.opacity * std::exp(-0.5f * dd.dot(p.conic * dd)) < 1.f / 255.f) continue;
        ++touched;
        const size_t t = static_cast<size_t>(y / 16) * bins.tiles_x + x / 16;
        const auto b = bins.entries.begin() + bins.offsets[t], e = bins.entries.begin() + bins.offsets[t + 1];
        ASSERT_TRUE(std::binary_search(b, e, static_cast<uint32_t>(k)))
            << "splat " << k << " pixel " << x << "," << y;
      }
  }
  EXPECT_GT(touched, 1000);
  EXPECT_LT(bins.entries.size(), 20 * cull.ids.size());  // boxes are tight, not the whole image
}

}  // namespace
}  // namespace anamorph
