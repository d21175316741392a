// The scenes of the pick tests (tests/cli/test_cli_select.cpp, the studio session check).
//
// The statue scene: a red ball (the statue, radius 0.3, centre (0, 0.5, 0)) resting on a grey box (the
// plinth, |x|, |z| ≤ 0.25, y ∈ [−1, 0.2]) on a green ground (y = −1) with a blue wall behind (z = −1.2), all
// surface splats: one connected silhouette from the front, which only a separating selection (GrabCut) cuts
// at the statue.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "anamorph/model/splat_cloud.h"

namespace anamorph::test {

enum StatuePart { kStatue, kPlinth, kGround, kWall };

struct StatueScene {
  SplatCloud splats;
  std::vector<StatuePart> part;  // each splat's
};

inline StatueScene statue_scene() {
  StatueScene s;
  std::vector<Eigen::Vector3f> pos, col;
  std::vector<float> scale;
  auto add = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& c, float r, StatuePart part) {
    pos.push_back(p), col.push_back(c), scale.push_back(r), s.part.push_back(part);
  };
  const int n_statue = 6000;
  for (int i = 0; i < n_statue; ++i) {  // Fibonacci sphere
    const float y = 1.f - 2.f * (i + 0.5f) / n_statue, rr = std::sqrt(1.f - y * y);
    const float phi = static_cast<float>(i) * 2.39996323f;
    add(Eigen::Vector3f(0.3f * rr * std::cos(phi), 0.5f + 0.3f * y, 0.3f * rr * std::sin(phi)),
        Eigen::Vector3f(0.85f, 0.15f, 0.1f), 0.012f, kStatue);
  }
  const float step = 0.025f;
  for (float a = -0.25f; a <= 0.25f; a += step)  // plinth: four sides and the top
    for (float y = -1.f; y <= 0.2f; y += step) {
      const Eigen::Vector3f c(0.6f, 0.6f, 0.6f);
      add({a, y, 0.25f}, c, 0.015f, kPlinth), add({a, y, -0.25f}, c, 0.015f, kPlinth);
      add({0.25f, y, a}, c, 0.015f, kPlinth), add({-0.25f, y, a}, c, 0.015f, kPlinth);
    }
  for (float a = -0.25f; a <= 0.25f; a += step)
    for (float b = -0.25f; b <= 0.25f; b += step) add({a, 0.2f, b}, {0.6f, 0.6f, 0.6f}, 0.015f, kPlinth);
  for (float x = -1.5f; x <= 1.5f; x += 0.04f)  // ground
    for (float z = -1.2f; z <= 1.2f; z += 0.04f) add({x, -1.f, z}, {0.3f, 0.55f, 0.2f}, 0.025f, kGround);
  for (float x = -1.5f; x <= 1.5f; x += 0.04f)  // wall
    for (float y = -1.f; y <= 1.5f; y += 0.04f) add({x, y, -1.2f}, {0.25f, 0.35f, 0.8f}, 0.025f, kWall);
  const auto n = static_cast<Eigen::Index>(pos.size());
  s.splats.resize(static_cast<size_t>(n), 0);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto i = static_cast<size_t>(k);
    s.splats.positions.row(k) = pos[i].transpose();
    s.splats.log_scales.row(k).setConstant(std::log(scale[i]));
    s.splats.rotations.row(k) << 1.f, 0.f, 0.f, 0.f;
    s.splats.opacity_logits[k] = std::log(0.95f / 0.05f);
    s.splats.sh_dc.row(k) = ((col[i].array() - 0.5f) / kShC0).matrix().transpose();
  }
  return s;
}

// A real capture with a generated blue ball (radius 0.06, 3,000 opaque splats) beside it at
// (0.25, 0, 0.04): `capture`'s splats first, then the ball's. On donut_fused.ply (45,624 trained
// Gaussians, a ring about 0.21 across in the XY plane) the ball is apart from the donut.
constexpr double kBlueBallRadius = 0.06;
inline Eigen::Vector3d blue_ball_centre() { return {0.25, 0.0, 0.04}; }

inline SplatCloud with_blue_ball(const SplatCloud& capture) {
  const auto nd = static_cast<Eigen::Index>(capture.size());
  const Eigen::Index nb = 3000;
  SplatCloud s;
  s.resize(static_cast<size_t>(nd + nb), 0);
  s.positions.topRows(nd) = capture.positions;
  s.log_scales.topRows(nd) = capture.log_scales;
  s.rotations.topRows(nd) = capture.rotations;
  s.opacity_logits.head(nd) = capture.opacity_logits;
  s.sh_dc.topRows(nd) = capture.sh_dc;
  const Eigen::Vector3d ball = blue_ball_centre();
  for (Eigen::Index i = 0; i < nb; ++i) {
    const double y = 1 - 2 * (static_cast<double>(i) + 0.5) / static_cast<double>(nb),
                 r = std::sqrt(1 - y * y);
    const double phi = static_cast<double>(i) * 2.399963229728653;
    s.positions.row(nd + i) =
        (ball + kBlueBallRadius * Eigen::Vector3d(r * std::cos(phi), y, r * std::sin(phi)))
            .cast<float>()
            .transpose();
    s.log_scales.row(nd + i).setConstant(std::log(0.008f));
    s.rotations.row(nd + i) << 1, 0, 0, 0;
    s.opacity_logits[nd + i] = std::log(0.95f / 0.05f);
    s.sh_dc.row(nd + i) << -0.4f / kShC0, -0.3f / kShC0, 0.45f / kShC0;
  }
  return s;
}

// The splat to pick on donut_fused.ply: an opaque one (opacity ≥ 0.9) on the ring's left side, in
// front, whose pixel from the front is on the donut; -1 where the cloud has no opaque splat.
inline Eigen::Index donut_pick_splat(const SplatCloud& donut) {
  Eigen::Index best = -1;
  double best_score = 1e300;
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(donut.size()); ++i) {
    if (donut.opacity(static_cast<size_t>(i)) < 0.9f) continue;
    const Eigen::Vector3f p = donut.positions.row(i).transpose();
    const double score = std::abs(p.x() + 0.075) + std::abs(p.y()) - 0.5 * p.z();
    if (score < best_score) best_score = score, best = i;
  }
  return best;
}

}  // namespace anamorph::test
