// PlayCanvas / SuperSplat "compressed PLY" (read only). Binary little endian with elements
//   chunk  (one per 256 splats): float min_x..max_z, min_scale_x..max_scale_z, optionally
//          min_r..max_b (newer files; colours are then relative to the chunk's range)
//   vertex: uint packed_position (11-10-11 bits, x in the top bits, lerp in the chunk's box),
//           packed_rotation (2 bits: index of the largest component in w,x,y,z order; 3×10 bits:
//           the other three in order, each in [−1/√2, 1/√2]), packed_scale (11-10-11, log scale
//           lerped in the chunk's range), packed_color (8-8-8-8 RGBA, R in the top byte)
//   sh     (optional): uchar f_rest_0..(9|24|45)−1, channel-major as the Inria layout; value
//           (q + 0.5)/256 (0 and 255 map to 0 and 1) then (t − 0.5)·8.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "anamorph/core/error.h"
#include "ply_extra_elements.h"
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace {

constexpr size_t kChunkSize = 256;

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw FormatError("compressed PLY '" + path.string() + "': " + what);
}

inline float unorm(uint32_t v, int bits) {
  const uint32_t m = (1u << bits) - 1u;
  return static_cast<float>(v & m) / static_cast<float>(m);
}

inline float lerp(float a, float b, float t) { return a * (1.f - t) + b * t; }

// Column of a named float/uint property inside a fixed-size element's rows.
struct Col {
  size_t off = 0;
  ply::Type type = ply::Type::kFloat32;
};

Col column(const std::filesystem::path& path, const ply::Element& e, const char* name, ply::Type want) {
  const int i = e.find(name);
  if (i < 0) fail(path, "element '" + e.name + "' lacks property '" + name + "'");
  Col c;
  for (int k = 0; k < i; ++k) c.off += ply::type_size(e.properties[static_cast<size_t>(k)].type);
  c.type = e.properties[static_cast<size_t>(i)].type;
  if (c.type != want) fail(path, "property '" + std::string(name) + "' has an unexpected type");
  return c;
}

}  // namespace

SplatCloud read_compressed_ply(const std::filesystem::path& path, const FileBytes& bytes,
                               const ply::Header& h, SplatReadInfo* info) {
  if (h.encoding != PlyEncoding::kBinaryLittleEndian)
    fail(path, "only binary_little_endian compressed PLYs exist; this one is not");
  const uint8_t* data = bytes.data.data();
  const size_t size = bytes.size;
  // Locate every element: chunk, vertex and sh are fixed-size; the others (a tool's cameras or
  // metadata) are kept as they are (SplatCloud::extra_elements), lists included, in file order.
  std::vector<size_t> begin(h.elements.size()), end(h.elements.size());
  size_t off = h.body_offset;
  const ply::ErrorPrefix err{"compressed PLY '" + path.string() + "': "};
  std::vector<ExtraElement> others;
  size_t others_before = 0;
  for (size_t e = 0; e < h.elements.size(); ++e) {
    const std::string& nm = h.elements[e].name;
    begin[e] = off;
    if (nm != "chunk" && nm != "vertex" && nm != "sh") {
      others.emplace_back();
      off = end[e] = ply::read_extra_element_binary(h.elements[e], data, size, off,
                                                    !ply::host_is_little_endian(), err, others.back());
      if (static_cast<int>(e) < h.find("vertex")) ++others_before;
      continue;
    }
    if (h.elements[e].has_lists()) fail(path, "element '" + nm + "' has lists");
    off = end[e] = ply::binary_element_end(h, e, data, size, off, path);
  }
  if (off < size)
    info->warnings.push_back(std::to_string(size - off) + " trailing bytes after the last element");

  const auto& ce = h.elements[static_cast<size_t>(h.find("chunk"))];
  const size_t vi = static_cast<size_t>(h.find("vertex"));
  const auto& ve = h.elements[vi];
  const size_t n = static_cast<size_t>(ve.count);
  const size_t chunks = static_cast<size_t>(ce.count);
  if (chunks != (n + kChunkSize - 1) / kChunkSize)
    fail(path, "has " + std::to_string(chunks) + " chunks for " + std::to_string(n) + " splats; expected " +
                   std::to_string((n + kChunkSize - 1) / kChunkSize));

  using T = ply::Type;
  static constexpr std::array<const char*, 12> kBox = {
      "min_x",       "min_y",       "min_z",       "max_x",       "max_y",       "max_z",
      "min_scale_x", "min_scale_y", "min_scale_z", "max_scale_x", "max_scale_y", "max_scale_z"};
  static constexpr std::array<const char*, 6> kColor = {"min_r", "min_g", "min_b", "max_r", "max_g", "max_b"};
  std::array<Col, 12> box;
  for (size_t k = 0; k < kBox.size(); ++k) box[k] = column(path, ce, kBox[k], T::kFloat32);
  const bool chunk_colors = ce.find("min_r") >= 0;
  std::array<Col, 6> col{};
  if (chunk_colors)
    for (size_t k = 0; k < kColor.size(); ++k) col[k] = column(path, ce, kColor[k], T::kFloat32);
  const Col pp = column(path, ve, "packed_position", T::kUInt32);
  const Col pr = column(path, ve, "packed_rotation", T::kUInt32);
  const Col ps = column(path, ve, "packed_scale", T::kUInt32);
  const Col pc = column(path, ve, "packed_color", T::kUInt32);

  int degree = 0;
  const int si = h.find("sh");
  const ply::Element* she = si >= 0 ? &h.elements[static_cast<size_t>(si)] : nullptr;
  if (she) {
    degree = sh_degree_for_rest_count(she->properties.size());
    if (degree < 0)
      fail(path,
           "sh element has " + std::to_string(she->properties.size()) + " properties; expected 9, 24 or 45");
    if (she->count != ve.count)
      fail(path,
           "sh element has " + std::to_string(she->count) + " rows for " + std::to_string(n) + " splats");
    for (size_t k = 0; k < she->properties.size(); ++k) {
      const auto& p = she->properties[k];
      if (p.name != "f_rest_" + std::to_string(k) || p.type != T::kUInt8)
        fail(path, "sh property " + std::to_string(k) + " is '" + p.name + "' (" + p.type_text +
                       "); expected uchar f_rest_" + std::to_string(k));
    }
  }

  auto f32 = [](const uint8_t* p) {
    float v;
    std::memcpy(&v, p, 4);
    return v;
  };
  auto u32 = [](const uint8_t* p) {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
  };
  const size_t crow = ce.row_bytes(), vrow = ve.row_bytes();
  const uint8_t* cdata = data + begin[static_cast<size_t>(h.find("chunk"))];
  const uint8_t* vdata = data + begin[vi];

  SplatCloud c;
  c.resize(n, degree);
  const float kNorm = std::sqrt(2.f);  // (unorm − 0.5)·√2 ∈ [−1/√2, 1/√2]
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* ch = cdata + (i / kChunkSize) * crow;
    const uint8_t* v = vdata + i * vrow;
    const auto row = static_cast<Eigen::Index>(i);
    float b[12];
    for (size_t k = 0; k < 12; ++k) b[k] = f32(ch + box[k].off);

    const uint32_t p = u32(v + pp.off);
    const float t[3] = {unorm(p >> 21, 11), unorm(p >> 11, 10), unorm(p, 11)};
    const uint32_t s = u32(v + ps.off);
    const float ts[3] = {unorm(s >> 21, 11), unorm(s >> 11, 10), unorm(s, 11)};
    for (int k = 0; k < 3; ++k) {
      c.positions(row, k) = lerp(b[k], b[3 + k], t[k]);
      c.log_scales(row, k) = lerp(b[6 + k], b[9 + k], ts[k]);
    }

    const uint32_t r = u32(v + pr.off);
    const float a0 = (unorm(r >> 20, 10) - 0.5f) * kNorm;
    const float a1 = (unorm(r >> 10, 10) - 0.5f) * kNorm;
    const float a2 = (unorm(r, 10) - 0.5f) * kNorm;
    const float m = std::sqrt(std::max(0.f, 1.f - (a0 * a0 + a1 * a1 + a2 * a2)));
    const uint32_t largest = r >> 30;
    float q[4];
    const float rest[3] = {a0, a1, a2};
    for (uint32_t k = 0, j = 0; k < 4; ++k) q[k] = (k == largest) ? m : rest[j++];
    for (int k = 0; k < 4; ++k) c.rotations(row, k) = q[k];  // (w, x, y, z)

    const uint32_t rgba = u32(v + pc.off);
    float cc[3] = {unorm(rgba >> 24, 8), unorm(rgba >> 16, 8), unorm(rgba >> 8, 8)};
    if (chunk_colors)
      for (size_t k = 0; k < 3; ++k) cc[k] = lerp(f32(ch + col[k].off), f32(ch + col[3 + k].off), cc[k]);
    for (int k = 0; k < 3; ++k) c.sh_dc(row, k) = (cc[k] - 0.5f) / kShC0;
    c.opacity_logits[row] = clamped_logit(unorm(rgba, 8));
  }
  if (she) {
    const size_t per = static_cast<size_t>(sh_coeff_count(degree) - 1);
    const size_t srow = she->row_bytes();
    const uint8_t* sdata = data + begin[static_cast<size_t>(si)];
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* q = sdata + i * srow;
      for (size_t k = 0; k < 3 * per; ++k) {
        const uint8_t u = q[k];
        const float t = u == 0 ? 0.f : u == 255 ? 1.f : (static_cast<float>(u) + 0.5f) / 256.f;
        const size_t chn = k / per, coeff = k % per;
        c.sh_rest(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(3 * coeff + chn)) =
            (t - 0.5f) * 8.f;
      }
    }
  }
  c.extra_elements = std::move(others);
  c.extra_elements_before = others_before;
  c.ply_comments = h.comments;
  return c;
}

}  // namespace anamorph::splat_detail
