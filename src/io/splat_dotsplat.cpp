// antimatter15 `.splat`: 32 bytes per splat, no header, little endian:
//   position f32×3 · linear scale f32×3 · RGBA u8×4 (colour 0.5 + SH_C0·f_dc, alpha
//   sigmoid(opacity)) · quaternion u8×4 (w x y z of the unit quaternion, stored as q·128 + 128,
//   clamped to 0..255).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "splat_internal.h"

namespace anamorph {

namespace {
constexpr size_t kBytesPerSplat = 32;

uint8_t to_u8(float v) {
  if (!(v == v)) return 0;  // NaN
  return static_cast<uint8_t>(std::clamp(std::round(v), 0.f, 255.f));
}

float load_f32_le(const uint8_t* p) {
  float v;
  if (ply::host_is_little_endian()) {
    std::memcpy(&v, p, 4);
  } else {
    const uint8_t b[4] = {p[3], p[2], p[1], p[0]};
    std::memcpy(&v, b, 4);
  }
  return v;
}

void store_f32_le(uint8_t* p, float v) {
  std::memcpy(p, &v, 4);
  if (!ply::host_is_little_endian()) std::reverse(p, p + 4);
}
}  // namespace

namespace splat_detail {

SplatCloud read_dotsplat(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* /*info*/) {
  if (bytes.size % kBytesPerSplat != 0)
    throw FormatError(".splat file '" + path.string() + "': size " + std::to_string(bytes.size) +
                      " is not a multiple of 32 bytes per splat (truncated or not a .splat file)");
  const size_t n = bytes.size / kBytesPerSplat;
  SplatCloud c;
  c.resize(n, 0);
  const uint8_t* d = bytes.data.data();
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* r = d + i * kBytesPerSplat;
    const auto row = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      c.positions(row, k) = load_f32_le(r + 4 * k);
      const float s = load_f32_le(r + 12 + 4 * k);
      // A zero scale gives −inf, a negative or NaN one NaN: read_splats' value rules see them.
      c.log_scales(row, k) = std::log(s);
    }
    for (int k = 0; k < 3; ++k) c.sh_dc(row, k) = (static_cast<float>(r[24 + k]) / 255.f - 0.5f) / kShC0;
    c.opacity_logits[row] = clamped_logit(static_cast<float>(r[27]) / 255.f);
    for (int k = 0; k < 4; ++k) c.rotations(row, k) = (static_cast<float>(r[28 + k]) - 128.f) / 128.f;
  }
  return c;
}

}  // namespace splat_detail

void write_splats_dotsplat(const std::filesystem::path& path, const SplatCloud& c) {
  const size_t n = c.size();
  if (c.log_scales.rows() != c.positions.rows() || c.rotations.rows() != c.positions.rows() ||
      c.opacity_logits.size() != c.positions.rows() || c.sh_dc.rows() != c.positions.rows())
    throw InputError("cannot write '" + path.string() + "': the cloud's arrays differ in length");
  std::string out(n * kBytesPerSplat, '\0');
  auto* d = reinterpret_cast<uint8_t*>(out.data());
  for (size_t i = 0; i < n; ++i) {
    uint8_t* r = d + i * kBytesPerSplat;
    const auto row = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      store_f32_le(r + 4 * k, c.positions(row, k));
      store_f32_le(r + 12 + 4 * k, std::exp(c.log_scales(row, k)));
    }
    for (int k = 0; k < 3; ++k) r[24 + k] = to_u8((0.5f + kShC0 * c.sh_dc(row, k)) * 255.f);
    r[27] = to_u8(splat_detail::sigmoid(c.opacity_logits[row]) * 255.f);
    const Eigen::Quaternionf q = c.unit_rotation(i);
    const float wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
    // A zero quaternion kept as read (SplatReadOptions::keep_invalid) is written as the zero it was.
    const auto stored = c.rotations.row(row);
    const bool zero = stored.squaredNorm() == 0.f;
    for (int k = 0; k < 4; ++k) r[28 + k] = zero ? 128 : to_u8(wxyz[k] * 128.f + 128.f);
  }
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw IoError("cannot open '" + tmp.string() + "' for writing");
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
    f.flush();
    if (!f) throw IoError("cannot write '" + tmp.string() + "'");
  });
}

}  // namespace anamorph
