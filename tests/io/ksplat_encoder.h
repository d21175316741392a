// A small GaussianSplats3D .ksplat encoder for the tests of our reader (no peer tool we pin writes
// .ksplat), written from the format's documented layout (see src/io/splat_ksplat.cpp's header): a
// 4096-byte header, 1024-byte section headers, per section the partial buckets' lengths, the bucket
// centres and the splat records at compression level 0 (floats), 1 (halves, 16-bit positions about
// bucket centres) or 2 (as 1, SH in 8 bits over [sh_min, sh_max]).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "anamorph/model/splat_cloud.h"

namespace anamorph::test {

struct KsplatOptions {
  int level = 0;
  int sections = 1;                   // the splats split evenly over this many sections
  uint32_t bucket_capacity = 16;      // levels 1–2: about half of a section's splats go to full buckets,
                                      // the rest to partial buckets of 1, 2, 3, ... splats
  float block_size = 16.f;            // bucket block: positions within ±block/2 of the bucket centre
  uint32_t range = 32767;             // position quantisation range (written; 0 would mean 32767)
  uint32_t spare = 3;                 // unused splat slots per section (maxSplatCount − splatCount)
  float sh_min = -1.f, sh_max = 1.f;  // level 2; both 0 writes the default (±1.5)
};

inline void ks_put_u16(std::string& s, size_t at, uint16_t v) {
  s[at] = static_cast<char>(v & 0xff);
  s[at + 1] = static_cast<char>(v >> 8);
}
inline void ks_put_u32(std::string& s, size_t at, uint32_t v) {
  for (int k = 0; k < 4; ++k) s[at + k] = static_cast<char>((v >> (8 * k)) & 0xff);
}
inline void ks_put_f32(std::string& s, size_t at, float v) {
  uint32_t b;
  std::memcpy(&b, &v, 4);
  ks_put_u32(s, at, b);
}

// float → IEEE half, rounding to nearest (ties away from zero); overflow to infinity.
inline uint16_t ks_half(float f) {
  uint32_t b;
  std::memcpy(&b, &f, 4);
  const uint32_t sign = (b >> 16) & 0x8000u;
  const int exp = static_cast<int>((b >> 23) & 0xff) - 127 + 15;
  uint32_t mant = b & 0x7fffffu;
  if (exp >= 31) return static_cast<uint16_t>(sign | 0x7c00u);
  if (exp <= 0) {
    if (exp < -10) return static_cast<uint16_t>(sign);
    mant |= 0x800000u;
    const int shift = 14 - exp;
    uint32_t h = mant >> shift;
    if ((mant >> (shift - 1)) & 1u) ++h;
    return static_cast<uint16_t>(sign | h);
  }
  uint32_t h = (static_cast<uint32_t>(exp) << 10) | (mant >> 13);
  if (mant & 0x1000u) ++h;  // may carry into the exponent: still the nearest half
  return static_cast<uint16_t>(sign | h);
}

inline uint8_t ks_u8(float v) { return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

// The .ksplat bytes of c (SH degree ≤ 2) with options o.
inline std::string encode_ksplat(const SplatCloud& c, const KsplatOptions& o) {
  const int level = o.level, degree = c.sh_degree;
  const size_t n = c.size();
  const size_t per = static_cast<size_t>(sh_coeff_count(degree) - 1);
  const size_t half = level == 0 ? 4 : 2, sh_bytes = level == 0 ? 4 : level == 1 ? 2 : 1;
  const size_t record = (level == 0 ? 12 : 6) + 7 * half + 4 + 3 * per * sh_bytes;
  const auto sections = static_cast<size_t>(o.sections);
  std::string out(4096 + 1024 * sections, '\0');
  out[0] = 0;
  out[1] = 1;
  ks_put_u32(out, 4, static_cast<uint32_t>(sections));
  ks_put_u32(out, 8, static_cast<uint32_t>(sections));
  ks_put_u32(out, 12, static_cast<uint32_t>(n + sections * o.spare));
  ks_put_u32(out, 16, static_cast<uint32_t>(n));
  ks_put_u16(out, 20, static_cast<uint16_t>(level));
  ks_put_f32(out, 36, o.sh_min);
  ks_put_f32(out, 40, o.sh_max);
  const float sh_lo = o.sh_min == 0.f ? -1.5f : o.sh_min, sh_hi = o.sh_max == 0.f ? 1.5f : o.sh_max;
  size_t first = 0;
  for (size_t s = 0; s < sections; ++s) {
    const size_t count = n / sections + (s < n % sections ? 1 : 0);
    // Buckets: full ones first, then partial ones of 1, 2, 3, ... splats (the last one what is left).
    std::vector<uint32_t> partial;
    uint32_t full = 0;
    if (level > 0) {
      full = static_cast<uint32_t>(count / 2 / o.bucket_capacity);
      size_t left = count - size_t{full} * o.bucket_capacity;
      for (uint32_t len = 1; left > 0; ++len) {
        const auto take = static_cast<uint32_t>(std::min<size_t>(len, left));
        partial.push_back(take);
        left -= take;
      }
    }
    const uint32_t buckets = full + static_cast<uint32_t>(partial.size());
    // Each bucket's centre: the mean of its splats.
    std::vector<float> centres(3 * buckets, 0.f);
    std::vector<uint32_t> bucket_of(count);
    {
      size_t i = 0;
      for (uint32_t b = 0; b < buckets; ++b) {
        const uint32_t len = b < full ? o.bucket_capacity : partial[b - full];
        for (uint32_t k = 0; k < len; ++k, ++i) {
          bucket_of[i] = b;
          for (int a = 0; a < 3; ++a)
            centres[3 * b + a] +=
                c.positions(static_cast<Eigen::Index>(first + i), a) / static_cast<float>(len);
        }
      }
    }
    const size_t h = 4096 + 1024 * s;
    ks_put_u32(out, h, static_cast<uint32_t>(count));
    ks_put_u32(out, h + 4, static_cast<uint32_t>(count + o.spare));
    if (level > 0) {
      ks_put_u32(out, h + 8, o.bucket_capacity);
      ks_put_u32(out, h + 12, buckets);
      ks_put_f32(out, h + 16, o.block_size);
      ks_put_u16(out, h + 20, 12);
      ks_put_u32(out, h + 24, o.range);
      ks_put_u32(out, h + 32, full);
      ks_put_u32(out, h + 36, static_cast<uint32_t>(partial.size()));
    }
    ks_put_u16(out, h + 40, static_cast<uint16_t>(degree));
    std::string body(4 * partial.size() + 12 * size_t{buckets} + record * (count + o.spare), '\0');
    for (size_t b = 0; b < partial.size(); ++b) ks_put_u32(body, 4 * b, partial[b]);
    for (size_t k = 0; k < centres.size(); ++k) ks_put_f32(body, 4 * partial.size() + 4 * k, centres[k]);
    const size_t data = 4 * partial.size() + 12 * size_t{buckets};
    const float step = o.block_size / 2.f / static_cast<float>(o.range);
    for (size_t i = 0; i < count; ++i) {
      const auto r = static_cast<Eigen::Index>(first + i);
      size_t p = data + record * i;
      const auto value = [&](float v) {
        if (level == 0)
          ks_put_f32(body, p, v);
        else
          ks_put_u16(body, p, ks_half(v));
        p += half;
      };
      for (int a = 0; a < 3; ++a) {
        if (level == 0) {
          value(c.positions(r, a));
        } else {
          const float q =
              (c.positions(r, a) - centres[3 * bucket_of[i] + a]) / step + static_cast<float>(o.range);
          ks_put_u16(body, p, static_cast<uint16_t>(std::clamp(std::lround(q), 0L, 65535L)));
          p += 2;
        }
      }
      for (int a = 0; a < 3; ++a) value(std::exp(c.log_scales(r, a)));
      for (int a = 0; a < 4; ++a) value(c.rotations(r, a));
      for (int a = 0; a < 3; ++a)
        body[p++] = static_cast<char>(ks_u8((0.5f + kShC0 * c.sh_dc(r, a)) * 255.f));
      body[p++] = static_cast<char>(ks_u8(255.f / (1.f + std::exp(-c.opacity_logits[r]))));
      // Band by band, each channel's coefficients of the band together.
      int band_first = 0;
      for (int band = 1; band <= degree; ++band) {
        const int width = 2 * band + 1;
        for (int ch = 0; ch < 3; ++ch)
          for (int k = 0; k < width; ++k) {
            const float v = c.sh_rest(r, 3 * (band_first + k) + ch);
            if (level == 0) {
              ks_put_f32(body, p, v);
            } else if (level == 1) {
              ks_put_u16(body, p, ks_half(v));
            } else {
              body[p] = static_cast<char>(ks_u8((v - sh_lo) / (sh_hi - sh_lo) * 255.f));
            }
            p += sh_bytes;
          }
        band_first += width;
      }
    }
    out += body;
    first += count;
  }
  return out;
}

}  // namespace anamorph::test
