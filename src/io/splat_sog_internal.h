// Internal to anamorph::io: what SOG's reader (splat_sog.cpp) and writer (splat_sog_write.cpp) share,
// and the writer's quantisers (sog_codebook.cpp): the 1-D codebooks of log scales, DC colours and SH
// values, and the SH palette (a k-means tree). See design.md §21 and splat_sog.cpp's head.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace anamorph::sog_detail {

constexpr int kCodebookSize = 256;
constexpr int kMaxSide = 16383;  // WebP's limit on either side
constexpr int kPaletteRow = 64;  // palette entries per row of shN_centroids
constexpr float kSqrt2 = 1.41421356237309504880f;
constexpr const char* kMeta = "meta.json";

// SH coefficients per channel beyond DC for a band count (0..3).
constexpr int sh_coeffs(int bands) { return (bands + 1) * (bands + 1) - 1; }

inline std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// A codebook of kCodebookSize entries and the nearest-entry search.
struct Codebook {
  std::vector<float> entries;  // ascending, kCodebookSize
  std::vector<float> mids;     // kCodebookSize − 1 midpoints, for the nearest-entry search
  uint8_t label(float v) const {
    return static_cast<uint8_t>(std::upper_bound(mids.begin(), mids.end(), v) - mids.begin());
  }
};

// A 1-D codebook of the values (any order; weighted k-means, deterministic).
Codebook make_codebook(std::vector<float> v);

using MatrixXfR = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The SH palette of the points' rows `rows` with at most k entries: appends the entries to `palette`
// (in order) and (row, entry index) for every row to `assigned`. Deterministic (TBB inside).
void sh_palette(const MatrixXfR& points, std::vector<uint32_t> rows, int k, int iterations,
                std::vector<std::vector<float>>& palette,
                std::vector<std::pair<uint32_t, uint32_t>>& assigned);

}  // namespace anamorph::sog_detail
