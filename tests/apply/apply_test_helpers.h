// Shared by the apply tests: the field tests' orbit layer at elevation 0 and a random splat cloud.
#pragma once

#include <cmath>
#include <memory>
#include <random>

#include "anamorph/model/splat_cloud.h"
#include "test_helpers.h"

namespace anamorph::test {

// The field tests' orbit layer (radius 3, 400×400) at elevation 0, with equal widths.
inline FieldLayer layer(std::shared_ptr<const Warp2D> w, double az_deg, double width = 20) {
  return orbit_layer(std::move(w), az_deg, 0.0, width, "test");
}

// n splats in [−0.8, 0.8]³, anisotropic (axes ≈ scale·(1 + |N|), 0.3·scale, scale), unnormalised
// rotations as in real files, random opacity and SH of the given degree.
inline SplatCloud random_cloud(size_t n, int degree, unsigned seed, float scale = 0.02f) {
  SplatCloud c;
  c.resize(n, degree, false);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.8f, 0.8f);
  std::normal_distribution<float> g;
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    c.positions.row(r) << u(rng), u(rng), u(rng);
    c.log_scales.row(r) << std::log(scale * (1 + std::abs(g(rng)))), std::log(scale * 0.3f), std::log(scale);
    c.rotations.row(r) << g(rng), g(rng), g(rng), g(rng);
    c.opacity_logits[r] = g(rng);
    c.sh_dc.row(r) << g(rng), g(rng), g(rng);
    for (Eigen::Index k = 0; k < c.sh_rest.cols(); ++k) c.sh_rest(r, k) = 0.3f * g(rng);
  }
  return c;
}

}  // namespace anamorph::test
