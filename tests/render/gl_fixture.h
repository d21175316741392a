// Shared GL fixture of the render tests: one headless context per test process (skipped with the
// reason when EGL gives none), small model builders.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "anamorph/render/renderer.h"

namespace anamorph::test {

// The process-wide context and renderer, or nullptr with why() telling the reason.
Renderer* shared_renderer();
const std::string& gl_unavailable_reason();

#define ANAMORPH_REQUIRE_GL(r)                                            \
  ::anamorph::Renderer* r = ::anamorph::test::shared_renderer();          \
  if (!r) GTEST_SKIP() << ::anamorph::test::gl_unavailable_reason()

// A camera at the origin looking down +z (identity pose), square pixels, principal point cx, cy.
Camera make_camera(int w, int h, double f, double cx, double cy);

// One splat with the given mean, scales (σ, world units), rotation (w x y z) and opacity, SH degree
// `degree` with zero higher-order coefficients and DC chosen so that the colour is `rgb`.
SplatCloud one_splat(const Eigen::Vector3f& mean, const Eigen::Vector3f& scales,
                     const Eigen::Vector4f& rot_wxyz, float opacity, const Eigen::Vector3f& rgb,
                     int degree = 0);
// Appends cloud b to a (same SH degree).
void append(SplatCloud& a, const SplatCloud& b);

// Alpha-weighted centroid of the mask (px, image coordinates, pixel centres at +0.5).
Eigen::Vector2d mask_centroid(const Image& mask);

}  // namespace anamorph::test
