// Shared GL fixture of the render tests.
#include "gl_fixture.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>

#include "anamorph/core/error.h"
#include "random_splats.h"

namespace anamorph::test {

namespace {
struct Shared {
  std::unique_ptr<HeadlessContext> context;
  std::unique_ptr<Renderer> renderer;
  std::string reason;
  std::string renderer_error;
  Shared() {
    try {
      context = std::make_unique<HeadlessContext>();
    } catch (const Error& e) {
      reason = std::string("no OpenGL 4.5 context: ") + e.what();
      return;
    }
    // With a context, a renderer that cannot be built (shader errors...) is a failure, not a skip.
    try {
      renderer = std::make_unique<Renderer>();
    } catch (const Error& e) {
      renderer_error = e.what();
    }
  }
};
Shared& shared() {
  static Shared s;
  return s;
}
}  // namespace

Renderer* shared_renderer() { return shared().renderer.get(); }
const std::string& gl_unavailable_reason() { return shared().reason; }
const std::string& renderer_error() { return shared().renderer_error; }

std::string rasterizer_name(const ::testing::TestParamInfo<SplatRasterizer>& info) {
  switch (info.param) {
    case SplatRasterizer::kQuads:
      return "Quads";
    case SplatRasterizer::kTiles:
      return "Tiles";
    default:
      return "Auto";
  }
}

Camera make_camera(int w, int h, double f, double cx, double cy) {
  Camera c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = f;
  c.cx = cx;
  c.cy = cy;
  return c;
}

SplatCloud one_splat(const Eigen::Vector3f& mean, const Eigen::Vector3f& scales, const Eigen::Vector4f& rot,
                     float opacity, const Eigen::Vector3f& rgb, int degree) {
  SplatCloud s;
  s.resize(1, degree);
  s.positions.row(0) = mean.transpose();
  s.log_scales.row(0) = scales.array().log().matrix().transpose();
  s.rotations.row(0) = rot.transpose();
  s.opacity_logits[0] = std::log(opacity / (1.f - opacity));
  s.sh_dc.row(0) = ((rgb.array() - 0.5f) / kShC0).matrix().transpose();
  s.sh_rest.setZero();
  return s;
}

SplatCloud random_cloud(size_t n, unsigned seed) { return random_splats(n, seed); }

void append(SplatCloud& a, const SplatCloud& b) {
  SplatCloud c;
  const size_t n = a.size() + b.size();
  c.resize(n, a.sh_degree);
  const auto na = static_cast<Eigen::Index>(a.size()), nb = static_cast<Eigen::Index>(b.size());
  c.positions << a.positions, b.positions;
  c.log_scales << a.log_scales, b.log_scales;
  c.rotations << a.rotations, b.rotations;
  c.opacity_logits << a.opacity_logits, b.opacity_logits;
  c.sh_dc << a.sh_dc, b.sh_dc;
  if (c.sh_rest.cols() > 0) c.sh_rest << a.sh_rest, b.sh_rest;
  (void)na;
  (void)nb;
  a = std::move(c);
}

Diff image_diff(const Image& a, const Image& b) {
  Diff d;
  EXPECT_EQ(a.data.size(), b.data.size());
  for (size_t i = 0; i < a.data.size() && i < b.data.size(); ++i) {
    const int e = std::abs(int(a.data[i]) - int(b.data[i]));
    d.max = std::max(d.max, e);
    d.mean += e;
  }
  d.mean /= static_cast<double>(std::max<size_t>(a.data.size(), 1));
  return d;
}

Eigen::Vector2d mask_centroid(const Image& mask) {
  double sx = 0, sy = 0, sw = 0;
  for (int y = 0; y < mask.height; ++y)
    for (int x = 0; x < mask.width; ++x) {
      const double w = mask.pixel(x, y)[0];
      sx += w * (x + 0.5);
      sy += w * (y + 0.5);
      sw += w;
    }
  return sw > 0 ? Eigen::Vector2d(sx / sw, sy / sw) : Eigen::Vector2d(-1, -1);
}

}  // namespace anamorph::test
