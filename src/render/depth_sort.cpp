// Parallel LSD radix sort of (32-bit key, 32-bit value) pairs packed in 64-bit words.
#include "anamorph/render/depth_sort.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

uint32_t float_order_key(float f) {
  const uint32_t bits = std::bit_cast<uint32_t>(f);
  // Negative floats: flip every bit (larger magnitude → smaller key); positive: set the sign bit.
  return (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
}

namespace {

constexpr int kRadixBits = 8;
constexpr int kBuckets = 1 << kRadixBits;
constexpr size_t kMinBlock = 1 << 15;  // items per block below which threads do not pay
constexpr size_t kMaxBlocks = 64;

using Histogram = std::array<uint32_t, kBuckets>;

inline uint32_t digit(uint64_t item, int pass) {
  return static_cast<uint32_t>(item >> (32 + pass * kRadixBits)) & (kBuckets - 1);
}

}  // namespace

void radix_sort_by_high_key(std::vector<uint64_t>& items, std::vector<uint64_t>& scratch) {
  const size_t n = items.size();
  scratch.resize(n);
  if (n < 2) return;
  const size_t blocks = std::clamp<size_t>(n / kMinBlock, 1, kMaxBlocks);
  const size_t block_size = (n + blocks - 1) / blocks;
  auto block_begin = [&](size_t b) { return std::min(n, b * block_size); };

  // Per-block histograms of all four digits in one read: decides which passes can be skipped.
  std::vector<std::array<Histogram, 4>> all(blocks);
  tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
    auto& h = all[b];
    for (auto& d : h) d.fill(0);
    for (size_t i = block_begin(b), e = block_begin(b + 1); i < e; ++i) {
      const uint64_t it = items[i];
      ++h[0][digit(it, 0)];
      ++h[1][digit(it, 1)];
      ++h[2][digit(it, 2)];
      ++h[3][digit(it, 3)];
    }
  });

  std::vector<Histogram> hist(blocks);
  std::vector<Histogram> offsets(blocks);
  uint64_t* src = items.data();
  uint64_t* dst = scratch.data();
  bool first_pass = true;
  for (int pass = 0; pass < 4; ++pass) {
    // Skip a pass when every item has the same digit (common for the exponent byte of depths).
    Histogram global{};
    for (size_t b = 0; b < blocks; ++b)
      for (int k = 0; k < kBuckets; ++k) global[k] += all[b][pass][k];
    if (std::any_of(global.begin(), global.end(), [&](uint32_t c) { return c == n; })) continue;

    if (first_pass) {
      for (size_t b = 0; b < blocks; ++b) hist[b] = all[b][pass];
      first_pass = false;
    } else {
      tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
        Histogram& h = hist[b];
        h.fill(0);
        for (size_t i = block_begin(b), e = block_begin(b + 1); i < e; ++i) ++h[digit(src[i], pass)];
      });
    }
    // Exclusive prefix sum, digit-major then block: keeps the sort stable.
    uint32_t running = 0;
    for (int k = 0; k < kBuckets; ++k)
      for (size_t b = 0; b < blocks; ++b) {
        offsets[b][k] = running;
        running += hist[b][k];
      }
    tbb::parallel_for(size_t{0}, blocks, [&](size_t b) {
      Histogram off = offsets[b];
      for (size_t i = block_begin(b), e = block_begin(b + 1); i < e; ++i) {
        const uint64_t it = src[i];
        dst[off[digit(it, pass)]++] = it;
      }
    });
    std::swap(src, dst);
  }
  if (src != items.data()) std::memcpy(items.data(), src, n * sizeof(uint64_t));
}

void DepthSorter::sort(std::span<const float> depths, std::span<uint32_t> ids) {
  if (depths.size() != ids.size())
    throw InputError("sort_by_depth: " + std::to_string(depths.size()) + " depths but " +
                     std::to_string(ids.size()) + " ids");
  const size_t n = ids.size();
  items_.resize(n);
  // Descending depth = ascending inverted key.
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i)
      items_[i] = (static_cast<uint64_t>(~float_order_key(depths[i])) << 32) | ids[i];
  });
  radix_sort_by_high_key(items_, scratch_);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) ids[i] = static_cast<uint32_t>(items_[i]);
  });
}

void sort_by_depth(std::span<const float> depths, std::span<uint32_t> ids) {
  DepthSorter sorter;
  sorter.sort(depths, ids);
}

}  // namespace anamorph
