// Finding and repairing bad values in splat clouds (see anamorph/model/splat_validity.h).
#include "anamorph/model/splat_validity.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

constexpr uint8_t bit(SplatDefect d) { return static_cast<uint8_t>(1u << static_cast<unsigned>(d)); }
constexpr uint8_t kDropMask =
    bit(SplatDefect::kPosition) | bit(SplatDefect::kScale) | bit(SplatDefect::kOpacity);

// Finite by the exponent bits: integer work that the compiler vectorises over a row of SH.
inline uint32_t nonfinite_bits(const float* v, Eigen::Index count) {
  uint32_t bad = 0;
  for (Eigen::Index k = 0; k < count; ++k) {
    uint32_t b;
    std::memcpy(&b, v + k, 4);
    bad |= static_cast<uint32_t>((b & 0x7f800000u) == 0x7f800000u);
  }
  return bad;
}

inline bool log_scale_droppable(float ls) { return !(ls <= kMaxSplatLogScale); }  // NaN, +inf, too big
inline bool log_scale_tiny(float ls) { return ls < kMinSplatLogScale; }           // −inf included

inline bool quaternion_degenerate(const float* q) {
  const float n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  return !(n2 >= FLT_MIN && n2 <= FLT_MAX);
}

void check_shapes(const SplatCloud& c) {
  const Eigen::Index n = c.positions.rows();
  const bool ok = c.log_scales.rows() == n && c.rotations.rows() == n && c.opacity_logits.rows() == n &&
                  c.sh_dc.rows() == n && (c.sh_rest.cols() == 0 || c.sh_rest.rows() == n) &&
                  (c.normals.rows() == 0 || c.normals.rows() == n);
  if (!ok) throw InputError("splat defects: the cloud's per-splat arrays differ in length");
}

// Per splat, a bit per defect kind.
std::vector<uint8_t> defect_masks(const SplatCloud& c) {
  const size_t n = c.size();
  std::vector<uint8_t> masks(n, 0);
  const Eigen::Index ksh = c.sh_rest.rows() == static_cast<Eigen::Index>(n) ? c.sh_rest.cols() : 0;
  const bool normals = c.normals.rows() > 0;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t>& r) {
    // SH are most of the bytes: one long vectorised scan per block, rows looked at only when it finds one.
    const auto b = static_cast<Eigen::Index>(r.begin()), len = static_cast<Eigen::Index>(r.size());
    const bool sh_clean = !nonfinite_bits(c.sh_dc.data() + 3 * b, 3 * len) &&
                          !nonfinite_bits(c.sh_rest.data() + ksh * b, ksh * len);
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      const float* p = c.positions.data() + 3 * i;
      const float* s = c.log_scales.data() + 3 * i;
      uint8_t m = 0;
      if (!(std::abs(p[0]) <= kMaxSplatCoordinate && std::abs(p[1]) <= kMaxSplatCoordinate &&
            std::abs(p[2]) <= kMaxSplatCoordinate))
        m |= bit(SplatDefect::kPosition);
      if (log_scale_droppable(s[0]) || log_scale_droppable(s[1]) || log_scale_droppable(s[2]))
        m |= bit(SplatDefect::kScale);
      if (log_scale_tiny(s[0]) || log_scale_tiny(s[1]) || log_scale_tiny(s[2]))
        m |= bit(SplatDefect::kTinyScale);
      if (!std::isfinite(c.opacity_logits[row])) m |= bit(SplatDefect::kOpacity);
      if (quaternion_degenerate(c.rotations.data() + 4 * i)) m |= bit(SplatDefect::kRotation);
      if (!sh_clean &&
          (nonfinite_bits(c.sh_dc.data() + 3 * i, 3) | nonfinite_bits(c.sh_rest.data() + ksh * row, ksh)))
        m |= bit(SplatDefect::kSh);
      if (normals && nonfinite_bits(c.normals.data() + 3 * i, 3)) m |= bit(SplatDefect::kNormal);
      masks[i] = m;
    }
  });
  return masks;
}

SplatDefects summarise(const std::vector<uint8_t>& masks) {
  SplatDefects d;
  for (size_t i = 0; i < masks.size(); ++i) {
    const uint8_t m = masks[i];
    if (m == 0) continue;
    for (size_t k = 0; k < kSplatDefectKinds; ++k) {
      if (!(m & (1u << k))) continue;
      if (d.count[k]++ == 0) d.first[k] = i;
    }
    d.dropped += (m & kDropMask) != 0;
  }
  return d;
}

// Keeps the rows whose mask has no drop bit, in order, in every per-splat array.
void drop_rows(SplatCloud& c, const std::vector<uint8_t>& masks, size_t kept) {
  const size_t n = c.size();
  auto compact = [&](float* data, size_t width) {
    size_t out = 0;
    for (size_t i = 0; i < n; ++i) {
      if (masks[i] & kDropMask) continue;
      if (out != i) std::memmove(data + width * out, data + width * i, width * sizeof(float));
      ++out;
    }
  };
  compact(c.positions.data(), 3);
  compact(c.log_scales.data(), 3);
  compact(c.rotations.data(), 4);
  compact(c.opacity_logits.data(), 1);
  compact(c.sh_dc.data(), 3);
  if (c.sh_rest.cols() > 0) compact(c.sh_rest.data(), static_cast<size_t>(c.sh_rest.cols()));
  if (c.normals.rows() > 0) compact(c.normals.data(), 3);
  for (ExtraProperty& e : c.extras) {
    if (n == 0 || e.bytes.size() % n != 0) continue;  // not per splat: nothing to align
    const size_t w = e.bytes.size() / n;
    size_t out = 0;
    for (size_t i = 0; i < n; ++i) {
      if (masks[i] & kDropMask) continue;
      if (out != i) std::memmove(e.bytes.data() + w * out, e.bytes.data() + w * i, w);
      ++out;
    }
    e.bytes.resize(w * kept);
  }
  // conservativeResize keeps the leading rows of row-major storage.
  const auto rows = static_cast<Eigen::Index>(kept);
  c.positions.conservativeResize(rows, 3);
  c.log_scales.conservativeResize(rows, 3);
  c.rotations.conservativeResize(rows, 4);
  c.opacity_logits.conservativeResize(rows);
  c.sh_dc.conservativeResize(rows, 3);
  c.sh_rest.conservativeResize(c.sh_rest.rows() == 0 ? 0 : rows, c.sh_rest.cols());
  if (c.normals.rows() > 0) c.normals.conservativeResize(rows, 3);
}

}  // namespace

bool SplatDefects::any() const {
  return std::any_of(count.begin(), count.end(), [](size_t c) { return c > 0; });
}

const char* splat_defect_name(SplatDefect d) {
  switch (d) {
    case SplatDefect::kPosition:
      return "a non-finite or absurd position (|x| > 1e18)";
    case SplatDefect::kScale:
      return "a non-finite or absurd scale (log scale NaN, +inf or > 20)";
    case SplatDefect::kOpacity:
      return "a non-finite opacity";
    case SplatDefect::kTinyScale:
      return "a zero or tiny scale (log scale < -40)";
    case SplatDefect::kRotation:
      return "a zero or non-finite quaternion";
    case SplatDefect::kSh:
      return "a non-finite SH coefficient";
    case SplatDefect::kNormal:
      return "a non-finite normal";
  }
  return "?";
}

const char* splat_defect_rule(SplatDefect d) {
  switch (d) {
    case SplatDefect::kPosition:
    case SplatDefect::kScale:
    case SplatDefect::kOpacity:
      return "dropped";
    case SplatDefect::kTinyScale:
      return "log scale raised to -40";
    case SplatDefect::kRotation:
      return "rotation set to the identity";
    case SplatDefect::kSh:
      return "those coefficients set to 0";
    case SplatDefect::kNormal:
      return "normal set to (0, 0, 0)";
  }
  return "?";
}

SplatDefects find_splat_defects(const SplatCloud& cloud) {
  check_shapes(cloud);
  return summarise(defect_masks(cloud));
}

SplatDefects repair_splat_defects(SplatCloud& c) {
  check_shapes(c);
  const std::vector<uint8_t> masks = defect_masks(c);
  SplatDefects d = summarise(masks);
  d.repaired = true;
  if (!d.any()) return d;
  const size_t n = c.size();
  const Eigen::Index ksh = c.sh_rest.rows() == static_cast<Eigen::Index>(n) ? c.sh_rest.cols() : 0;
  for (size_t i = 0; i < n; ++i) {
    const uint8_t m = masks[i];
    if (m == 0 || (m & kDropMask)) continue;
    const auto row = static_cast<Eigen::Index>(i);
    if (m & bit(SplatDefect::kTinyScale))
      for (int k = 0; k < 3; ++k) c.log_scales(row, k) = std::max(c.log_scales(row, k), kMinSplatLogScale);
    if (m & bit(SplatDefect::kRotation)) c.rotations.row(row) << 1.f, 0.f, 0.f, 0.f;
    if (m & bit(SplatDefect::kSh)) {
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(c.sh_dc(row, k))) c.sh_dc(row, k) = 0.f;
      for (Eigen::Index k = 0; k < ksh; ++k)
        if (!std::isfinite(c.sh_rest(row, k))) c.sh_rest(row, k) = 0.f;
    }
    if (m & bit(SplatDefect::kNormal)) c.normals.row(row).setZero();
  }
  if (d.dropped > 0) drop_rows(c, masks, n - d.dropped);
  return d;
}

std::vector<std::string> describe_splat_defects(const SplatDefects& d) {
  std::vector<std::string> out;
  size_t drop_kinds = 0;
  for (size_t k = 0; k < kSplatDefectKinds; ++k) {
    if (d.count[k] == 0) continue;
    const auto kind = static_cast<SplatDefect>(k);
    drop_kinds += (bit(kind) & kDropMask) != 0;
    const size_t c = d.count[k];
    out.push_back(std::to_string(c) + (c == 1 ? " splat" : " splats") + " with " + splat_defect_name(kind) +
                  (c == 1 ? " (splat " : " (first: splat ") + std::to_string(d.first[k]) +
                  "): " + (d.repaired ? splat_defect_rule(kind) : "kept as stored"));
  }
  if (d.repaired && drop_kinds > 1) out.push_back(std::to_string(d.dropped) + " splats dropped in all");
  return out;
}

}  // namespace anamorph
