// CPU side of splat rendering: covariances per upload, culling per frame, reference projection.
#include "anamorph/render/splat_projection.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// What geometry updates keep: opacity, DC and higher-order SH.
bool splat_attributes_valid(const SplatCloud& s, Eigen::Index i) {
  if (std::isnan(s.opacity_logits[i]) || !s.sh_dc.row(i).allFinite()) return false;
  if (s.sh_rest.cols() > 0 && !s.sh_rest.row(i).allFinite()) return false;
  return true;
}

bool splat_geometry_valid(const SplatCloud& s, Eigen::Index i) {
  return s.positions.row(i).allFinite() && s.log_scales.row(i).allFinite() && s.rotations.row(i).allFinite();
}

bool splat_is_valid(const SplatCloud& s, Eigen::Index i) {
  return splat_geometry_valid(s, i) && splat_attributes_valid(s, i);
}

// Frustum half-extents in tangent space for x/z and y/z, as the limits of the J clamp.
struct TanLimits {
  float x_lo, x_hi, y_lo, y_hi;
};
TanLimits tan_limits(const Camera& c) {
  const float k = kSplatFrustumClamp;
  return {static_cast<float>(-k * c.cx / c.fx), static_cast<float>(k * (c.width - c.cx) / c.fx),
          static_cast<float>(-k * c.cy / c.fy), static_cast<float>(k * (c.height - c.cy) / c.fy)};
}

}  // namespace

float splat_extent_sigmas(float opacity) {
  if (!(opacity * 255.f > 1.f)) return 0.f;
  return std::sqrt(2.f * std::log(255.f * opacity));
}

SplatUploadData prepare_splats(const SplatCloud& s) {
  const size_t n = s.size();
  SplatUploadData d;
  d.cov6.resize(6 * n);
  d.extent.resize(n);
  d.opacity.resize(n);
  d.attributes_invalid.assign(n, 0);
  std::vector<uint8_t> bad(n, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      float* c = &d.cov6[6 * i];
      const bool attributes_ok = splat_attributes_valid(s, row);
      d.attributes_invalid[i] = attributes_ok ? 0 : 1;
      // A splat invalid by its geometry only keeps its opacity: a geometry update may revive it.
      d.opacity[i] = attributes_ok ? s.opacity(i) : 0.f;
      if (!attributes_ok || !splat_geometry_valid(s, row)) {
        std::fill(c, c + 6, kNaN);
        d.extent[i] = kNaN;
        bad[i] = 1;
        continue;
      }
      const Eigen::Matrix3f sigma = s.covariance(i);
      const Eigen::Vector3f sc = s.scale(i);
      if (!sigma.allFinite() || !sc.allFinite()) {
        std::fill(c, c + 6, kNaN);
        d.extent[i] = kNaN;
        bad[i] = 1;
        continue;
      }
      c[0] = sigma(0, 0);
      c[1] = sigma(0, 1);
      c[2] = sigma(0, 2);
      c[3] = sigma(1, 1);
      c[4] = sigma(1, 2);
      c[5] = sigma(2, 2);
      d.extent[i] = sc.maxCoeff();
    }
  });
  for (uint8_t b : bad) d.invalid += b;
  return d;
}

void cull_splats(const RowMatrix3f& positions, const SplatUploadData& data, const Camera& cam, float z_min,
                 float z_max, SplatCullResult& out) {
  const size_t n = static_cast<size_t>(positions.rows());
  if (data.extent.size() != n || data.opacity.size() != n || data.cov6.size() != 6 * n)
    throw InputError("cull_splats: upload data for " + std::to_string(data.extent.size()) +
                     " splats, positions for " + std::to_string(n));
  out.ids.resize(n);
  out.depths.resize(n);
  if (n == 0) return;
  const Eigen::Matrix3f R = cam.R.cast<float>();
  const Eigen::Vector3f t = cam.t.cast<float>();
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const float w = static_cast<float>(cam.width), h = static_cast<float>(cam.height);
  const float lo = std::max(z_min, kSplatNearZ);
  const TanLimits lim = tan_limits(cam);
  // |J row| ≤ f/z·sqrt(1 + tan²) with the clamped tangents; k ≤ sqrt(2 ln 255) ≈ 3.33.
  const float tx = std::max(std::abs(lim.x_lo), std::abs(lim.x_hi));
  const float ty = std::max(std::abs(lim.y_lo), std::abs(lim.y_hi));
  const float gain = std::max(fx * std::sqrt(1.f + tx * tx), fy * std::sqrt(1.f + ty * ty));
  const float k_max = 3.33f;

  // Compact in blocks: each block writes its survivors at its own start, then blocks are packed.
  constexpr size_t kBlock = 1 << 14;
  const size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<size_t> counts(blocks, 0);
  tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
    const size_t begin = b * kBlock, end = std::min(n, begin + kBlock);
    size_t k = begin;
    for (size_t i = begin; i < end; ++i) {
      const float ext = data.extent[i];
      if (std::isnan(ext) || !(data.opacity[i] * 255.f > 1.f)) continue;
      const auto row = static_cast<Eigen::Index>(i);
      const Eigen::Vector3f p = R * positions.row(row).transpose() + t;
      const float z = p.z();
      if (!(z > lo) || !(z <= z_max)) continue;
      const float u = fx * p.x() / z + cx, v = fy * p.y() / z + cy;
      const float sigma_px = ext * gain / z;
      const float r = k_max * std::sqrt(sigma_px * sigma_px + kSplatLowPass) + 1.f;
      if (u + r < 0.f || u - r > w || v + r < 0.f || v - r > h) continue;
      out.ids[k] = static_cast<uint32_t>(i);
      out.depths[k] = z;
      ++k;
    }
    counts[b] = k - begin;
  });
  size_t total = 0;
  for (size_t b = 0; b < blocks; ++b) {
    const size_t begin = b * kBlock;
    if (total != begin) {
      std::copy_n(out.ids.begin() + static_cast<std::ptrdiff_t>(begin), counts[b],
                  out.ids.begin() + static_cast<std::ptrdiff_t>(total));
      std::copy_n(out.depths.begin() + static_cast<std::ptrdiff_t>(begin), counts[b],
                  out.depths.begin() + static_cast<std::ptrdiff_t>(total));
    }
    total += counts[b];
  }
  out.ids.resize(total);
  out.depths.resize(total);
}

void bin_splats(const RowMatrix3f& positions, const SplatUploadData& data, const Camera& cam,
                const std::vector<uint32_t>& ids, int tile_size, TileBins& out, size_t max_entries) {
  if (tile_size < 1) throw InputError("bin_splats: tile size must be positive");
  const size_t n = static_cast<size_t>(positions.rows());
  if (data.extent.size() != n || data.cov6.size() != 6 * n)
    throw InputError("bin_splats: upload data does not match the positions");
  out.tile_size = tile_size;
  out.tiles_x = (cam.width + tile_size - 1) / tile_size;
  out.tiles_y = (cam.height + tile_size - 1) / tile_size;
  const size_t tiles = static_cast<size_t>(out.tiles_x) * out.tiles_y;
  const size_t m = ids.size();
  const Eigen::Matrix3f W = cam.R.cast<float>();
  const Eigen::Vector3f t = cam.t.cast<float>();
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
  const TanLimits lim = tan_limits(cam);

  // Tile rectangle of each sorted splat (empty: x0 > x1), from the exact Σ₂ of the GPU pass.
  std::vector<std::array<int32_t, 4>> rects(m);
  const size_t blocks =
      std::clamp<size_t>(std::min(m / 4096, (size_t{1} << 24) / std::max<size_t>(tiles, 1)), 1, 64);
  const size_t block_size = (m + blocks - 1) / std::max<size_t>(blocks, 1);
  std::vector<uint32_t> counts(blocks * tiles, 0);
  std::vector<size_t> block_entries(blocks, 0);
  tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
    uint32_t* cnt = counts.data() + b * tiles;
    size_t total = 0;
    for (size_t k = b * block_size, e = std::min(m, (b + 1) * block_size); k < e; ++k) {
      auto& r = rects[k];
      r = {1, 0, 1, 0};
      const uint32_t id = ids[k];
      const float* c6 = &data.cov6[6 * static_cast<size_t>(id)];
      if (std::isnan(c6[0])) continue;
      const Eigen::Vector3f p = W * positions.row(id).transpose() + t;
      const float z = p.z();
      if (!(z > kSplatNearZ)) continue;
      const float tx = std::clamp(p.x() / z, lim.x_lo, lim.x_hi) * z;
      const float ty = std::clamp(p.y() / z, lim.y_lo, lim.y_hi) * z;
      Eigen::Matrix<float, 2, 3> J;
      J << fx / z, 0.f, -fx * tx / (z * z), 0.f, fy / z, -fy * ty / (z * z);
      const Eigen::Matrix<float, 2, 3> T = J * W;
      Eigen::Matrix3f V;
      V << c6[0], c6[1], c6[2], c6[1], c6[3], c6[4], c6[2], c6[4], c6[5];
      const Eigen::Matrix2f cov = T * V * T.transpose();
      const float kk = splat_extent_sigmas(data.opacity[id]);
      if (kk == 0.f) continue;
      const float hx = kk * std::sqrt(std::max(cov(0, 0) + kSplatLowPass, 0.f)) + 1.f;
      const float hy = kk * std::sqrt(std::max(cov(1, 1) + kSplatLowPass, 0.f)) + 1.f;
      const float u = fx * p.x() / z + cx, v = fy * p.y() / z + cy;
      const float x0 = std::floor((u - hx) / tile_size), x1 = std::floor((u + hx) / tile_size);
      const float y0 = std::floor((v - hy) / tile_size), y1 = std::floor((v + hy) / tile_size);
      const float nx = static_cast<float>(out.tiles_x), ny = static_cast<float>(out.tiles_y);
      r = {static_cast<int32_t>(std::clamp(x0, 0.f, nx)),
           static_cast<int32_t>(std::clamp(x1, -1.f, nx - 1.f)),
           static_cast<int32_t>(std::clamp(y0, 0.f, ny)),
           static_cast<int32_t>(std::clamp(y1, -1.f, ny - 1.f))};
      for (int32_t ty_ = r[2]; ty_ <= r[3]; ++ty_)
        for (int32_t tx_ = r[0]; tx_ <= r[1]; ++tx_) ++cnt[static_cast<size_t>(ty_) * out.tiles_x + tx_];
      if (r[0] <= r[1] && r[2] <= r[3]) total += static_cast<size_t>(r[1] - r[0] + 1) * (r[3] - r[2] + 1);
    }
    block_entries[b] = total;
  });
  size_t total = 0;
  for (size_t e : block_entries) total += e;
  if (total > max_entries)
    throw InputError("bin_splats: " + std::to_string(total) + " tile entries exceed the limit of " +
                     std::to_string(max_entries));
  // Offsets tile-major, then block: each tile's entries stay in ascending k.
  out.offsets.assign(tiles + 1, 0);
  std::vector<uint32_t> cursor(blocks * tiles);
  uint32_t running = 0;
  for (size_t tile = 0; tile < tiles; ++tile) {
    out.offsets[tile] = running;
    for (size_t b = 0; b < blocks; ++b) {
      cursor[b * tiles + tile] = running;
      running += counts[b * tiles + tile];
    }
  }
  out.offsets[tiles] = running;
  out.entries.resize(running);
  tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
    uint32_t* cur = cursor.data() + b * tiles;
    for (size_t k = b * block_size, e = std::min(m, (b + 1) * block_size); k < e; ++k) {
      const auto& r = rects[k];
      for (int32_t ty_ = r[2]; ty_ <= r[3]; ++ty_)
        for (int32_t tx_ = r[0]; tx_ <= r[1]; ++tx_)
          out.entries[cur[static_cast<size_t>(ty_) * out.tiles_x + tx_]++] = static_cast<uint32_t>(k);
    }
  });
}

Eigen::Vector3f sh_frame_direction(const Eigen::Vector4f& q, const Eigen::Vector3f& d) {
  const float n2 = q.squaredNorm();
  if (!(n2 > 0.f)) return d;
  // Rᵀd = q̄ d q for the unit quaternion: v' = v + w t + u × t, t = 2 u × v with u = −(x, y, z).
  const Eigen::Vector4f qn = q / std::sqrt(n2);
  const Eigen::Vector3f u = -qn.tail<3>();
  const Eigen::Vector3f t = 2.f * u.cross(d);
  return (d + qn[0] * t + u.cross(t)).normalized();
}

namespace {

ProjectedSplat project_splat_impl(const SplatCloud& s, size_t i, const Camera& cam,
                                  const Eigen::Vector4f* q) {
  ProjectedSplat ps;
  const auto row = static_cast<Eigen::Index>(i);
  if (!splat_is_valid(s, row)) return ps;
  if (q && !q->allFinite()) return ps;
  const Eigen::Matrix3f W = cam.R.cast<float>();
  const Eigen::Vector3f mu = s.positions.row(row).transpose();
  const Eigen::Vector3f p = W * mu + cam.t.cast<float>();
  if (!(p.z() > kSplatNearZ)) return ps;
  const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  const TanLimits lim = tan_limits(cam);
  const float z = p.z();
  const float tx = std::clamp(p.x() / z, lim.x_lo, lim.x_hi) * z;
  const float ty = std::clamp(p.y() / z, lim.y_lo, lim.y_hi) * z;
  Eigen::Matrix<float, 2, 3> J;
  J << fx / z, 0.f, -fx * tx / (z * z), 0.f, fy / z, -fy * ty / (z * z);
  const Eigen::Matrix<float, 2, 3> T = J * W;
  Eigen::Matrix2f cov = T * s.covariance(i) * T.transpose();
  cov(0, 0) += kSplatLowPass;
  cov(1, 1) += kSplatLowPass;
  const float det = cov.determinant();
  if (!(det > 0.f)) return ps;
  ps.opacity = s.opacity(i);
  const float k = splat_extent_sigmas(ps.opacity);
  if (k == 0.f) return ps;
  ps.center = cam.project_camera(p.cast<double>()).cast<float>();
  ps.depth = z;
  ps.cov2d = cov;
  ps.conic = cov.inverse();
  const Eigen::Vector3f dir = (mu - cam.eye().cast<float>()).normalized();
  ps.color = s.color(i, q ? sh_frame_direction(*q, dir) : dir);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2f> es(cov);
  const Eigen::Vector2f lambda = es.eigenvalues().cwiseMax(0.f);  // ascending
  ps.radius = static_cast<int>(std::ceil(3.f * std::sqrt(lambda[1])));
  ps.axis0 = k * std::sqrt(lambda[1]) * es.eigenvectors().col(1);
  ps.axis1 = k * std::sqrt(lambda[0]) * es.eigenvectors().col(0);
  ps.visible = true;
  return ps;
}

}  // namespace

ProjectedSplat project_splat(const SplatCloud& s, size_t i, const Camera& cam) {
  return project_splat_impl(s, i, cam, nullptr);
}

ProjectedSplat project_splat(const SplatCloud& s, size_t i, const Camera& cam, const Eigen::Vector4f& q) {
  return project_splat_impl(s, i, cam, &q);
}

}  // namespace anamorph
