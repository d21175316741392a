// Shared GL fixture of the render tests: one headless context per test process (skipped with the
// reason when EGL gives none), small model builders.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "anamorph/render/renderer.h"

namespace anamorph::test {

// The process-wide context and renderer, or nullptr (see the two reasons below).
Renderer* shared_renderer();
const std::string& gl_unavailable_reason();
const std::string& renderer_error();  // non-empty: a context exists but the Renderer failed

// Skips when EGL gives no context; fails when the context exists but the renderer does not build.
// The macros declare a variable named by their argument, which cannot be parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define ANAMORPH_REQUIRE_GL(r)                                                        \
  ::anamorph::Renderer* r = ::anamorph::test::shared_renderer();                      \
  if (!r && !::anamorph::test::renderer_error().empty())                              \
    FAIL() << "renderer construction failed: " << ::anamorph::test::renderer_error(); \
  if (!r) GTEST_SKIP() << ::anamorph::test::gl_unavailable_reason()

// The same for TEST_P suites parameterised by the splat rasteriser: every render of the test uses
// GetParam() (through the renderer's default for kAuto).
#define ANAMORPH_REQUIRE_GL_P(r) \
  ANAMORPH_REQUIRE_GL(r);        \
  r->set_default_splat_rasterizer(GetParam())
// NOLINTEND(bugprone-macro-parentheses)

class RasterizerTest : public ::testing::TestWithParam<SplatRasterizer> {};
std::string rasterizer_name(const ::testing::TestParamInfo<SplatRasterizer>& info);

// A camera at the origin looking down +z (identity pose), square pixels, principal point cx, cy.
Camera make_camera(int w, int h, double f, double cx, double cy);

// One splat with the given mean, scales (σ, world units), rotation (w x y z) and opacity, SH degree
// `degree` with zero higher-order coefficients and DC chosen so that the colour is `rgb`.
SplatCloud one_splat(const Eigen::Vector3f& mean, const Eigen::Vector3f& scales,
                     const Eigen::Vector4f& rot_wxyz, float opacity, const Eigen::Vector3f& rgb,
                     int degree = 0);
// n random splats in [-0.6, 0.6]³, SH degree 3 with random coefficients (|DC colour − 0.5| ≤ 0.4,
// higher orders ≤ 0.2), σ log-uniform in [0.01, 0.12], opacity in [0.05, 0.99].
SplatCloud random_cloud(size_t n, unsigned seed);
// Appends cloud b to a (same SH degree).
void append(SplatCloud& a, const SplatCloud& b);

// Per-byte absolute difference of two images of the same size: largest and mean.
struct Diff {
  int max = 0;
  double mean = 0;
};
Diff image_diff(const Image& a, const Image& b);

// Alpha-weighted centroid of the mask (px, image coordinates, pixel centres at +0.5).
Eigen::Vector2d mask_centroid(const Image& mask);

}  // namespace anamorph::test
