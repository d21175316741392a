// CPU reference splat rasteriser (see anamorph/render/splat_reference.h).
#include "anamorph/render/splat_reference.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/depth_sort.h"
#include "anamorph/render/splat_projection.h"

namespace anamorph {

RenderResult render_splats_reference(const SplatCloud& splats, const Camera& cam, const Eigen::Vector3f& bg,
                                     std::optional<Eigen::Vector2f> depth_range, const float* sh_rotation) {
  if (cam.width < 1 || cam.height < 1 || cam.width > 16384 || cam.height > 16384)
    throw InputError("render_splats_reference: image size must be between 1 and 16384 px, got " +
                     std::to_string(cam.width) + "x" + std::to_string(cam.height));
  const int w = cam.width, h = cam.height;
  const float z_lo = depth_range ? (*depth_range)[0] : 0.f;
  const float z_hi = depth_range ? (*depth_range)[1] : std::numeric_limits<float>::infinity();
  std::vector<ProjectedSplat> proj(splats.size());
  tbb::parallel_for(size_t{0}, splats.size(), [&](size_t i) {
    proj[i] = sh_rotation
                  ? project_splat(splats, i, cam, Eigen::Map<const Eigen::Vector4f>(sh_rotation + 4 * i))
                  : project_splat(splats, i, cam);
  });
  std::vector<uint32_t> ids;
  std::vector<float> depths;
  for (size_t i = 0; i < proj.size(); ++i)
    if (proj[i].visible && proj[i].depth >= z_lo && proj[i].depth <= z_hi) {
      ids.push_back(static_cast<uint32_t>(i));
      depths.push_back(proj[i].depth);
    }
  sort_by_depth(depths, ids);  // back to front

  // Premultiplied accumulation, one row band per task; every band walks all splats in order.
  std::vector<Eigen::Vector4f> acc(static_cast<size_t>(w) * h, Eigen::Vector4f::Zero());
  tbb::parallel_for(tbb::blocked_range<int>(0, h, 8), [&](const tbb::blocked_range<int>& band) {
    for (uint32_t id : ids) {
      const ProjectedSplat& p = proj[id];
      const Eigen::Vector2f half = p.axis0.cwiseAbs() + p.axis1.cwiseAbs();
      const int y0 = std::max(band.begin(), static_cast<int>(std::floor(p.center.y() - half.y())));
      const int y1 = std::min(band.end() - 1, static_cast<int>(std::ceil(p.center.y() + half.y())));
      const int x0 = std::max(0, static_cast<int>(std::floor(p.center.x() - half.x())));
      const int x1 = std::min(w - 1, static_cast<int>(std::ceil(p.center.x() + half.x())));
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const float dx = x + 0.5f - p.center.x(), dy = y + 0.5f - p.center.y();
          const float power =
              -0.5f * (p.conic(0, 0) * dx * dx + p.conic(1, 1) * dy * dy) - p.conic(0, 1) * dx * dy;
          const float alpha = std::min(kSplatMaxAlpha, p.opacity * std::exp(power));
          if (alpha < kSplatMinAlpha) continue;
          Eigen::Vector4f& a = acc[static_cast<size_t>(y) * w + x];
          const Eigen::Vector4f src(p.color.x() * alpha, p.color.y() * alpha, p.color.z() * alpha, alpha);
          a = src + (1.f - alpha) * a;
        }
    }
  });
  RenderResult r;
  r.rgba = Image(w, h, 4);
  r.mask = Image(w, h, 1);
  auto to_byte = [](float v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f)); };
  const Eigen::Vector3f b = bg.cwiseMax(0.f).cwiseMin(1.f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector4f& a = acc[static_cast<size_t>(y) * w + x];
      const float cov = std::clamp(a[3], 0.f, 1.f);
      uint8_t* px = r.rgba.pixel(x, y);
      for (int c = 0; c < 3; ++c) px[c] = to_byte(a[c] + (1.f - cov) * b[c]);
      px[3] = to_byte(cov);
      r.mask.pixel(x, y)[0] = px[3];
    }
  return r;
}

}  // namespace anamorph
