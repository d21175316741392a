// Test and benchmark helper (not part of the library): a random splat cloud with centres uniform in a
// cube, log-uniform axes, random rotations (unnormalised, as in files), uniform opacity and degree-3 SH
// (DC colours and a scaled rest). The render tests' fixture and bench_render both draw theirs from it.
#pragma once

#include <cmath>
#include <random>

#include "anamorph/model/splat_cloud.h"

namespace anamorph::test {

struct RandomSplatRanges {
  float half_extent = 0.6f;                    // centres in [−h, h]³
  float sigma_min = 0.01f, sigma_max = 0.12f;  // axes, log-uniform
  float opacity_min = 0.05f, opacity_max = 0.99f;
  float sh = 0.4f;  // DC colour offsets in [−sh, sh]; rest coefficients rest_scale·U(−sh, sh)
  float rest_scale = 0.5f;
};

inline SplatCloud random_splats(size_t n, unsigned seed, const RandomSplatRanges& r = {}) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-r.half_extent, r.half_extent),
      ls(std::log(r.sigma_min), std::log(r.sigma_max)), op(r.opacity_min, r.opacity_max), sh(-r.sh, r.sh);
  std::normal_distribution<float> g;
  SplatCloud s;
  s.resize(n, 3);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(n); ++i) {
    s.positions.row(i) << u(rng), u(rng), u(rng);
    s.log_scales.row(i) << ls(rng), ls(rng), ls(rng);
    s.rotations.row(i) << g(rng), g(rng), g(rng), g(rng);
    const float o = op(rng);
    s.opacity_logits[i] = std::log(o / (1.f - o));
    s.sh_dc.row(i) << sh(rng) / kShC0, sh(rng) / kShC0, sh(rng) / kShC0;
    for (Eigen::Index c = 0; c < s.sh_rest.cols(); ++c) s.sh_rest(i, c) = r.rest_scale * sh(rng);
  }
  return s;
}

}  // namespace anamorph::test
