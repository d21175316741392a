// GaussianSplats3D `.ksplat` (its SplatBuffer, version 0.1+), read at compression levels 0, 1 and 2.
// Little endian throughout. A 4096-byte main header, then maxSectionCount section headers of 1024
// bytes, then each section's storage in order:
//   main header: u8 major (0) · u8 minor (≥ 1) · u32@4 maxSectionCount · u32@8 sectionCount ·
//     u32@12 maxSplatCount · u32@16 splatCount · u16@20 compression level · f32@24 scene centre ×3 ·
//     f32@36 / f32@40 min / max of the 8-bit SH range (0 means the default ±1.5)
//   section header: u32@0 splatCount · u32@4 maxSplatCount · u32@8 bucket capacity · u32@12 bucket
//     count · f32@16 bucket block size · u16@20 bytes per bucket centre (12) · u32@24 position
//     quantisation range (0: 32767) · u32@32 full buckets · u32@36 partial buckets · u16@40 SH degree
//   section storage: u32 × partial buckets (their lengths) · bucket centres (f32 ×3 each) ·
//     maxSplatCount splat records
//   splat record: level 0: centre f32×3 · scale f32×3 · rotation f32×4 (w x y z) · RGBA u8×4 · SH f32;
//     levels 1 and 2: centre u16×3 (c − range)·(block/2)/range + the bucket's centre · scale, rotation
//     as halves · RGBA u8×4 · SH as halves (1) or u8 over [min, max] (2).
// Scales are linear, colours 0.5 + SH_C0·f_dc in 8 bits, alpha sigmoid(opacity) in 8 bits. SH (degree
// ≤ 2, the format's most) per band, each channel's coefficients together: R1 R2 R3 G1 G2 G3 B1 B2 B3,
// then the five of band 2 likewise.
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "anamorph/core/error.h"
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace {

constexpr size_t kMainHeader = 4096;
constexpr size_t kSectionHeader = 1024;
constexpr int kMaxDegree = 2;
constexpr float kDefaultShHalfRange = 1.5f;

uint16_t u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
float f32(const uint8_t* p) {
  const uint32_t b = u32(p);
  float v;
  std::memcpy(&v, &b, 4);
  return v;
}

// IEEE half → float, exactly (every half is a float).
float f16(const uint8_t* p) {
  const uint32_t h = u16(p);
  const uint32_t sign = (h & 0x8000u) << 16;
  const uint32_t exp = (h >> 10) & 0x1f;
  uint32_t mant = h & 0x3ff;
  uint32_t bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (mant << 13);  // infinity or NaN
  } else if (exp != 0) {
    bits = sign | ((exp + 112) << 23) | (mant << 13);
  } else if (mant == 0) {
    bits = sign;
  } else {  // subnormal: normalise
    int e = -1;
    do {
      ++e;
      mant <<= 1;
    } while ((mant & 0x400) == 0);
    bits = sign | (static_cast<uint32_t>(112 - e) << 23) | ((mant & 0x3ff) << 13);
  }
  float v;
  std::memcpy(&v, &bits, 4);
  return v;
}

struct Section {
  uint32_t count, max_count, bucket_capacity, bucket_count, full_buckets, partial_buckets;
  float block_size;
  uint32_t range;
  int degree;
  uint64_t base;         // first byte of its storage
  uint64_t data;         // first byte of its splat records
  uint64_t record_size;  // bytes per splat
};

}  // namespace

SplatCloud read_ksplat(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info) {
  const auto fail = [&](const std::string& what) {
    throw FormatError(".ksplat file '" + path.string() + "': " + what);
  };
  const uint8_t* d = bytes.data.data();
  const uint64_t size = bytes.size;
  if (size < kMainHeader)
    fail("is " + std::to_string(size) +
         " bytes, shorter than the 4096-byte header (truncated or not a .ksplat)");
  if (d[0] != 0 || d[1] < 1)
    fail("unsupported version " + std::to_string(d[0]) + "." + std::to_string(d[1]) +
         " (expected 0.1 or later)");
  const uint32_t max_sections = u32(d + 4);
  const uint32_t total = u32(d + 16);
  const int level = u16(d + 20);
  if (level > 2) fail("unknown compression level " + std::to_string(level) + " (expected 0, 1 or 2)");
  float sh_min = f32(d + 36), sh_max = f32(d + 40);
  if (sh_min == 0.f) sh_min = -kDefaultShHalfRange;
  if (sh_max == 0.f) sh_max = kDefaultShHalfRange;
  if (level == 2 && !(std::isfinite(sh_min) && std::isfinite(sh_max)))
    fail("the 8-bit SH range [" + std::to_string(sh_min) + ", " + std::to_string(sh_max) + "] is not finite");
  if (max_sections > (size - kMainHeader) / kSectionHeader)
    fail("announces " + std::to_string(max_sections) + " section headers of 1024 bytes but only " +
         std::to_string(size - kMainHeader) + " bytes follow the header (truncated file?)");

  // Every section's layout, checked against the file before anything is allocated.
  const size_t center_bytes = level == 0 ? 12 : 6, half = level == 0 ? 4 : 2;
  const size_t sh_bytes = level == 0 ? 4 : level == 1 ? 2 : 1;
  std::vector<Section> sections(max_sections);
  uint64_t base = kMainHeader + uint64_t{max_sections} * kSectionHeader;
  uint64_t sum = 0;
  int degree = 0;
  for (uint32_t s = 0; s < max_sections; ++s) {
    const uint8_t* h = d + kMainHeader + size_t{s} * kSectionHeader;
    Section& sec = sections[s];
    const std::string name = "section " + std::to_string(s);
    sec.count = u32(h);
    sec.max_count = u32(h + 4);
    sec.bucket_capacity = u32(h + 8);
    sec.bucket_count = u32(h + 12);
    sec.block_size = f32(h + 16);
    const uint32_t bucket_bytes = u16(h + 20);
    sec.range = u32(h + 24);
    if (sec.range == 0) sec.range = level == 0 ? 1 : 32767;
    sec.full_buckets = u32(h + 32);
    sec.partial_buckets = u32(h + 36);
    sec.degree = u16(h + 40);
    if (sec.degree > kMaxDegree)
      fail(name + ": SH degree " + std::to_string(sec.degree) + " (the format stores at most degree 2)");
    if (sec.count > sec.max_count)
      fail(name + ": holds " + std::to_string(sec.count) + " splats, more than its capacity " +
           std::to_string(sec.max_count));
    sec.record_size = center_bytes + 3 * half + 4 * half + 4 +
                      3 * static_cast<uint64_t>(sh_coeff_count(sec.degree) - 1) * sh_bytes;
    if (level > 0 && sec.bucket_count > 0 && bucket_bytes != 12)
      fail(name + ": bucket centres of " + std::to_string(bucket_bytes) + " bytes (expected 12)");
    const uint64_t avail = size - base;  // base <= size holds from the previous section
    const uint64_t buckets = uint64_t{sec.partial_buckets} * 4 + uint64_t{sec.bucket_count} * bucket_bytes;
    if (buckets > avail || uint64_t{sec.max_count} > (avail - buckets) / sec.record_size)
      fail(name + ": " + std::to_string(sec.max_count) + " splats of " + std::to_string(sec.record_size) +
           " bytes and " + std::to_string(buckets) + " bytes of buckets at byte " + std::to_string(base) +
           " run past the end of the file (" + std::to_string(size) + " bytes; truncated file?)");
    sec.base = base;
    sec.data = base + buckets;
    base = sec.data + uint64_t{sec.max_count} * sec.record_size;
    if (level > 0 && sec.count > 0) {
      if (uint64_t{sec.full_buckets} + sec.partial_buckets > sec.bucket_count)
        fail(name + ": " + std::to_string(sec.full_buckets) + " full and " +
             std::to_string(sec.partial_buckets) + " partial buckets exceed its " +
             std::to_string(sec.bucket_count) + " buckets");
      uint64_t covered = uint64_t{sec.full_buckets} * sec.bucket_capacity;
      for (uint32_t b = 0; b < sec.partial_buckets; ++b) covered += u32(d + sec.base + 4 * size_t{b});
      if (covered < sec.count)
        fail(name + ": its buckets hold " + std::to_string(covered) + " splats, fewer than its " +
             std::to_string(sec.count));
      if (!(std::isfinite(sec.block_size) && sec.block_size > 0.f))
        fail(name + ": bucket block size " + std::to_string(sec.block_size) + " is not a positive number");
    }
    sum += sec.count;
    if (sec.count > 0) degree = std::max(degree, sec.degree);
  }
  if (sum != total)
    fail("the header announces " + std::to_string(total) + " splats but its sections hold " +
         std::to_string(sum));
  if (base < size)
    info->warnings.push_back(std::to_string(size - base) + " trailing bytes after the last section");

  SplatCloud c;
  c.resize(static_cast<size_t>(total), degree);
  c.sh_rest.setZero();
  const auto ordinary = [&](const uint8_t* p) { return level == 0 ? f32(p) : f16(p); };
  const float smallest = std::numeric_limits<float>::denorm_min();
  Eigen::Index row = 0;
  for (size_t s = 0; s < sections.size(); ++s) {
    const Section& sec = sections[s];
    const float step = sec.block_size / 2.f / static_cast<float>(sec.range);
    uint64_t bucket = 0, bucket_end = uint64_t{sec.full_buckets} * sec.bucket_capacity;
    uint32_t partial = 0;
    for (uint32_t i = 0; i < sec.count; ++i, ++row) {
      const uint8_t* r = d + sec.data + uint64_t{i} * sec.record_size;
      if (level == 0) {
        for (int k = 0; k < 3; ++k) c.positions(row, k) = f32(r + 4 * k);
      } else {
        if (i < uint64_t{sec.full_buckets} * sec.bucket_capacity) {
          bucket = i / sec.bucket_capacity;
        } else {
          while (i >= bucket_end) {  // the next partial bucket (the check above: they cover count)
            bucket = sec.full_buckets + partial;
            bucket_end += u32(d + sec.base + 4 * size_t{partial});
            ++partial;
          }
        }
        const uint8_t* centre = d + sec.base + 4 * uint64_t{sec.partial_buckets} + 12 * bucket;
        for (int k = 0; k < 3; ++k)
          c.positions(row, k) = (static_cast<float>(u16(r + 2 * k)) - static_cast<float>(sec.range)) * step +
                                f32(centre + 4 * k);
      }
      const uint8_t* p = r + center_bytes;
      for (int k = 0; k < 3; ++k) {
        // Linear scales; a zero (a half too small to hold one) becomes the smallest positive float.
        const float v = std::fabs(ordinary(p + half * k));
        c.log_scales(row, k) = std::log(v == 0.f ? smallest : v);
      }
      p += 3 * half;
      for (int k = 0; k < 4; ++k) c.rotations(row, k) = ordinary(p + half * k);
      p += 4 * half;
      for (int k = 0; k < 3; ++k) c.sh_dc(row, k) = (static_cast<float>(p[k]) / 255.f - 0.5f) / kShC0;
      c.opacity_logits[row] = clamped_logit(static_cast<float>(p[3]) / 255.f);
      p += 4;
      // Band by band, channel-major within a band; sh_rest is coefficient-major (3·(k−1) + channel).
      int first = 0;  // first coefficient (0-based, beyond DC) of the band
      for (int band = 1; band <= sec.degree; ++band) {
        const int width = 2 * band + 1;
        for (int ch = 0; ch < 3; ++ch)
          for (int k = 0; k < width; ++k) {
            const uint8_t* v = p + sh_bytes * static_cast<size_t>(3 * first + ch * width + k);
            const float x = level == 0   ? f32(v)
                            : level == 1 ? f16(v)
                                         : sh_min + static_cast<float>(*v) / 255.f * (sh_max - sh_min);
            c.sh_rest(row, 3 * (first + k) + ch) = x;
          }
        first += width;
      }
    }
  }
  return c;
}

}  // namespace anamorph::splat_detail
