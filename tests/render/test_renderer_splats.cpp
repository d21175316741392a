// Splat rendering on the GPU (or llvmpipe) against analytic footprints, SH colours and depth order.
#include <gtest/gtest.h>

#include <cmath>

#include "analytic_ewa.h"
#include "anamorph/core/error.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

class RendererSplats : public test::RasterizerTest {};

struct FootprintCase {
  const char* name;
  Camera camera;
  Eigen::Vector3f mean, scales;
  Eigen::Vector4f rot;
  float opacity;
};

void check_footprint(Renderer& r, const FootprintCase& fc) {
  SCOPED_TRACE(fc.name);
  Model m;
  m.splats = test::one_splat(fc.mean, fc.scales, fc.rot, fc.opacity, {0.9f, 0.4f, 0.1f});
  const RenderResult res = r.render(m, fc.camera, {.background = Eigen::Vector3f(0.f, 0.f, 1.f)});
  ASSERT_EQ(res.mask.width, fc.camera.width);
  ASSERT_EQ(res.mask.height, fc.camera.height);
  const Eigen::Matrix2d inv =
      test::analytic_cov2d(fc.camera, fc.mean.cast<double>(), fc.scales.cast<double>(), fc.rot.cast<double>())
          .inverse();
  const Eigen::Vector2d c = fc.camera.project(fc.mean.cast<double>());
  double max_err = 0, sw = 0, sx = 0, sy = 0;
  int covered = 0;
  for (int y = 0; y < res.mask.height; ++y)
    for (int x = 0; x < res.mask.width; ++x) {
      const Eigen::Vector2d d(x + 0.5 - c.x(), y + 0.5 - c.y());
      double a = std::min(0.99, fc.opacity * std::exp(-0.5 * d.dot(inv * d)));
      if (a < 1.0 / 255) a = 0;
      const double got = res.mask.pixel(x, y)[0] / 255.0;
      // Pixels right at the 1/255 cut may fall either way.
      if (std::abs(a - 1.0 / 255) > 0.3 / 255) max_err = std::max(max_err, std::abs(got - a));
      sw += got;
      sx += got * (x + 0.5);
      sy += got * (y + 0.5);
      covered += got > 0;
      // Colour: α·c + (1 − α)·background, background blue.
      const uint8_t* px = res.rgba.pixel(x, y);
      ASSERT_NEAR(px[0], std::lround(255 * (got * 0.9)), 2) << x << "," << y;
      ASSERT_NEAR(px[2], std::lround(255 * (got * 0.1 + (1 - got))), 2) << x << "," << y;
      ASSERT_EQ(px[3], res.mask.pixel(x, y)[0]);
    }
  EXPECT_GT(covered, 20);
  EXPECT_LT(max_err, 2.0 / 255 + 1e-3);
  const Eigen::Vector2d centroid(sx / sw, sy / sw);
  EXPECT_LT((centroid - c).norm(), 0.15) << "centroid " << centroid.transpose() << " vs " << c.transpose();
}

TEST_P(RendererSplats, IsotropicFootprintMatchesAnalyticGaussian) {
  ANAMORPH_REQUIRE_GL_P(r);
  check_footprint(*r, {"isotropic, off-centre principal point",
                       test::make_camera(96, 80, 90, 47.3, 41.9),
                       {0.031f, -0.017f, 2.5f},
                       {0.06f, 0.06f, 0.06f},
                       {1, 0, 0, 0},
                       0.8f});
}

TEST_P(RendererSplats, AnisotropicRotatedFootprintMatchesAnalyticGaussian) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera orbit = make_orbit_camera(
      {0.6, -0.35},
      {.target = {0.05, 0.02, -0.03}, .radius = 2.5, .fov_y = 0.7, .width = 128, .height = 112});
  check_footprint(*r, {"anisotropic, rotated, orbit camera",
                       orbit,
                       {0.03f, -0.02f, 0.04f},
                       {0.16f, 0.025f, 0.05f},
                       {0.8f, 0.25f, -0.45f, 0.3f},
                       0.95f});
  check_footprint(*r, {"thin, low opacity",
                       test::make_camera(100, 100, 120, 50, 50),
                       {0.f, 0.f, 3.f},
                       {0.2f, 0.004f, 0.01f},
                       {0.92388f, 0.f, 0.f, 0.38268f},
                       0.35f});
}

TEST_P(RendererSplats, ShColourFollowsViewDirection) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = test::one_splat({0.f, 0.f, 0.f}, {0.3f, 0.3f, 0.3f}, {1, 0, 0, 0}, 0.99f, {0.5f, 0.5f, 0.5f}, 1);
  // Degree-1 coefficients: colour varies with the view direction.
  m.splats.sh_rest.row(0) << 0.3f, -0.2f, 0.1f, 0.25f, 0.3f, -0.3f, -0.4f, 0.1f, 0.35f;
  for (double az : {0.0, 1.2, -2.3}) {
    const Camera cam = make_orbit_camera({az, 0.4}, {.radius = 3.0, .width = 65, .height = 65});
    const Eigen::Vector3f dir = (-cam.eye()).normalized().cast<float>();  // mean − eye
    const Eigen::Vector3f expected = m.splats.color(0, dir);
    const RenderResult res = r->render(m, cam, {.background = Eigen::Vector3f::Zero()});
    const uint8_t* px = res.rgba.pixel(32, 32);  // the mean's pixel: α = 0.99
    for (int ch = 0; ch < 3; ++ch)
      EXPECT_NEAR(px[ch], 255.0 * std::min(1.f, 0.99f * expected[ch]), 1.5)
          << "azimuth " << az << " ch " << ch;
  }
  // The three views must really differ (the test would be vacuous otherwise).
  const auto c0 = m.splats.color(0, Eigen::Vector3f(0, 0, -1));
  const auto c1 = m.splats.color(0, Eigen::Vector3f(0, 0, 1));
  EXPECT_GT((c0 - c1).norm(), 0.1f);
}

TEST_P(RendererSplats, NearerSplatDominatesFromBothSides) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  const float o = 0.9f;
  m.splats = test::one_splat({0.f, 0.f, 0.5f}, {0.2f, 0.2f, 0.02f}, {1, 0, 0, 0}, o, {1, 0, 0});  // red, +z
  test::append(m.splats, test::one_splat({0.f, 0.f, -0.5f}, {0.2f, 0.2f, 0.02f}, {1, 0, 0, 0}, o, {0, 0, 1}));
  // Expected centre pixel: front α·c_f + (1 − α)·α·c_b over black.
  const double front = 255.0 * 0.9, back = 255.0 * 0.1 * 0.9;
  for (double az : {0.0, 3.14159265358979}) {
    const Camera cam = make_orbit_camera({az, 0.0}, {.radius = 4.0, .width = 65, .height = 65});
    const bool red_front = az == 0.0;  // from +z the red splat is nearer
    for (int swap = 0; swap < 2; ++swap) {
      // The input order must not matter: swap the two splats in the arrays.
      Model mm;
      if (swap) {
        mm.splats = test::one_splat({0.f, 0.f, -0.5f}, {0.2f, 0.2f, 0.02f}, {1, 0, 0, 0}, o, {0, 0, 1});
        test::append(mm.splats,
                     test::one_splat({0.f, 0.f, 0.5f}, {0.2f, 0.2f, 0.02f}, {1, 0, 0, 0}, o, {1, 0, 0}));
      } else {
        mm = m;
      }
      const RenderResult res = r->render(mm, cam, {.background = Eigen::Vector3f::Zero()});
      const uint8_t* px = res.rgba.pixel(32, 32);
      EXPECT_NEAR(px[0], red_front ? front : back, 2.0) << "azimuth " << az << " swap " << swap;
      EXPECT_NEAR(px[2], red_front ? back : front, 2.0) << "azimuth " << az << " swap " << swap;
      EXPECT_NEAR(res.mask.pixel(32, 32)[0], 255.0 * (1 - 0.1 * 0.1), 1.5);
    }
  }
}

TEST_P(RendererSplats, InvalidSplatsAreSkippedAndStatsCount) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = test::one_splat({0.f, 0.f, 3.f}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0});
  test::append(m.splats,
               test::one_splat({0.2f, 0.f, 3.f}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {0, 1, 0}));
  test::append(m.splats,
               test::one_splat({0.f, 0.f, -3.f}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {0, 1, 0}));
  m.splats.positions(1, 0) = std::nanf("");
  const Camera cam = test::make_camera(64, 64, 60, 32, 32);
  const RenderResult res = r->render(m, cam);
  EXPECT_EQ(r->stats().splats_uploaded, 3u);
  EXPECT_EQ(r->stats().splats_skipped_invalid, 1u);
  EXPECT_EQ(r->stats().splats_culled, 1u);
  EXPECT_EQ(r->stats().splats_drawn, 1u);
  EXPECT_GT(res.mask.pixel(32, 32)[0], 150);
  EXPECT_EQ(res.mask.pixel(60, 32)[0], 0);
  EXPECT_EQ(res.mask.pixel(1, 1)[0], 0);
  EXPECT_EQ(res.rgba.pixel(1, 1)[0], 255);  // white background
}

TEST_P(RendererSplats, DepthRangeCutsByTheMeansDepth) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = test::one_splat({-0.3f, 0.f, 2.f}, {0.08f, 0.08f, 0.08f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0});
  test::append(m.splats,
               test::one_splat({0.3f, 0.f, 4.f}, {0.15f, 0.15f, 0.15f}, {1, 0, 0, 0}, 0.9f, {0, 1, 0}));
  const Camera cam = test::make_camera(80, 80, 80, 40, 40);
  const auto u_near = static_cast<int>(cam.project({-0.3, 0, 2}).x()),
             u_far = static_cast<int>(cam.project({0.3, 0, 4}).x());
  const RenderResult both = r->render(m, cam);
  EXPECT_GT(both.mask.pixel(u_near, 40)[0], 200);
  EXPECT_GT(both.mask.pixel(u_far, 40)[0], 200);
  const RenderResult cut = r->render(m, cam, {.depth_range = Eigen::Vector2f(3.f, 5.f)});
  EXPECT_EQ(cut.mask.pixel(u_near, 40)[0], 0);
  EXPECT_GT(cut.mask.pixel(u_far, 40)[0], 200);
}

TEST_P(RendererSplats, BadInputsThrow) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = test::one_splat({0.f, 0.f, 3.f}, {0.05f, 0.05f, 0.05f}, {1, 0, 0, 0}, 0.9f, {1, 0, 0});
  Camera cam = test::make_camera(0, 64, 60, 32, 32);
  EXPECT_THROW(r->render(m, cam), InputError);
  cam = test::make_camera(20000, 64, 60, 32, 32);
  EXPECT_THROW(r->render(m, cam), InputError);
  cam = test::make_camera(64, 64, std::nan(""), 32, 32);
  EXPECT_THROW(r->render(m, cam), InputError);
  cam = test::make_camera(64, 64, 60, 32, 32);
  EXPECT_THROW(r->render(m, cam, {.depth_range = Eigen::Vector2f(3.f, 1.f)}), InputError);
  Model bad = m;
  bad.splats.sh_rest.resize(1, 9);  // says degree 0, carries degree-1 columns
  EXPECT_THROW(r->render(bad, cam), InputError);
  // The renderer still works after the errors.
  EXPECT_GT(r->render(m, cam).mask.pixel(32, 32)[0], 150);
}

INSTANTIATE_TEST_SUITE_P(Rasterizers, RendererSplats,
                         ::testing::Values(SplatRasterizer::kQuads, SplatRasterizer::kTiles),
                         test::rasterizer_name);

}  // namespace
}  // namespace anamorph
