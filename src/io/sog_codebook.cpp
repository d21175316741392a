// The SOG writer's quantisers: 1-D codebooks by weighted Lloyd's k-means and the SH palette by a
// k-means tree (sog_codebook.h; design.md §21).
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "splat_sog_internal.h"

namespace anamorph::sog_detail {

// A 1-D codebook of up to 256 entries: weighted Lloyd's k-means on the sorted values (each iteration
// is a binary search per boundary and a mean from prefix sums, so exact and cheap), from quantile seeds.
// Fewer distinct values than entries are kept exactly. Padded to 256 with the last entry.

Codebook make_codebook(std::vector<float> v) {
  Codebook cb;
  if (v.empty()) v.push_back(0.f);
  tbb::parallel_sort(v.begin(), v.end());
  std::vector<float> c;
  std::vector<float> distinct;
  for (size_t i = 0; i < v.size() && distinct.size() <= kCodebookSize; ++i)
    if (i == 0 || v[i] != v[i - 1]) distinct.push_back(v[i]);
  if (distinct.size() <= kCodebookSize) {
    c = distinct;
  } else {
    // Weighted by density^(−½): a value's weight is the square root of the local spacing of the
    // sorted values (over ±m ranks), so that a dense region gets entries by the square root of its
    // count rather than by its count, and sparse tails (the largest splats, the brightest colours,
    // whose errors show most in a render) keep entries of their own.
    const size_t n = v.size();
    const size_t m = std::max<size_t>(1, n / 2048);
    const double floor = std::max(1e-12, 1e-7 * static_cast<double>(v.back() - v.front()));
    std::vector<double> wsum(n + 1, 0.0), wvsum(n + 1, 0.0);
    for (size_t i = 0; i < n; ++i) {
      const size_t a = i >= m ? i - m : 0, b = std::min(n - 1, i + m);
      const double spacing = std::max(floor, static_cast<double>(v[b] - v[a]) / static_cast<double>(b - a));
      const double w = std::sqrt(spacing);
      wsum[i + 1] = wsum[i] + w;
      wvsum[i + 1] = wvsum[i] + w * v[i];
    }
    for (int i = 0; i < kCodebookSize; ++i) {  // seeds at the weighted quantiles
      const double target = (2.0 * i + 1.0) / (2.0 * kCodebookSize) * wsum[n];
      const auto at = std::min(
          n - 1,
          static_cast<size_t>(std::lower_bound(wsum.begin() + 1, wsum.end(), target) - (wsum.begin() + 1)));
      if (c.empty() || v[at] != c.back()) c.push_back(v[at]);
    }
    std::vector<size_t> bounds(c.size() + 1);
    for (int iter = 0; iter < 300; ++iter) {
      bounds[0] = 0;
      bounds[c.size()] = n;
      for (size_t k = 1; k < c.size(); ++k) {
        const float mid = 0.5f * (c[k - 1] + c[k]);
        bounds[k] = static_cast<size_t>(std::upper_bound(v.begin(), v.end(), mid) - v.begin());
      }
      bool changed = false;
      for (size_t k = 0; k < c.size(); ++k) {
        const size_t a = bounds[k], b = bounds[k + 1];
        if (b <= a) continue;  // empty: keep the entry
        const auto mean = static_cast<float>((wvsum[b] - wvsum[a]) / (wsum[b] - wsum[a]));
        if (mean != c[k]) changed = true;
        c[k] = mean;
      }
      std::sort(c.begin(), c.end());
      if (!changed) break;
    }
  }
  cb.entries = c;
  cb.entries.resize(kCodebookSize, c.back());
  for (int k = 0; k + 1 < kCodebookSize; ++k) cb.mids.push_back(0.5f * (cb.entries[k] + cb.entries[k + 1]));
  return cb;
}

// Nearest of the rows of `centroids` for each of the rows `rows` of `points` (squared distance,
// ties to the lower index), through one matrix product per block.
namespace {

void assign_nearest(const MatrixXfR& points, const std::vector<uint32_t>& rows, const MatrixXfR& centroids,
                    std::vector<uint32_t>& labels) {
  const auto k = centroids.rows(), d = centroids.cols();
  const Eigen::VectorXf cn = centroids.rowwise().squaredNorm();
  constexpr size_t kBlock = 1024;
  MatrixXfR block, dots;
  for (size_t start = 0; start < rows.size(); start += kBlock) {
    const size_t len = std::min(kBlock, rows.size() - start);
    block.resize(static_cast<Eigen::Index>(len), d);
    for (size_t i = 0; i < len; ++i) block.row(static_cast<Eigen::Index>(i)) = points.row(rows[start + i]);
    dots.noalias() = block * centroids.transpose();
    for (size_t i = 0; i < len; ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      Eigen::Index best = 0;
      float best_d = cn(0) - 2.f * dots(r, 0);
      for (Eigen::Index j = 1; j < k; ++j) {
        const float dd = cn(j) - 2.f * dots(r, j);
        if (dd < best_d) {
          best_d = dd;
          best = j;
        }
      }
      labels[start + i] = static_cast<uint32_t>(best);
    }
  }
}

// Flat k-means of the points `rows` into k centroids: seeds spread over the rows (they come in
// Morton order, so spread in space too), then Lloyd iterations. Deterministic.
MatrixXfR kmeans(const MatrixXfR& points, const std::vector<uint32_t>& rows, int k, int iterations,
                 std::vector<uint32_t>& labels) {
  const auto d = points.cols();
  MatrixXfR c(k, d);
  for (int j = 0; j < k; ++j) {
    const auto at = static_cast<size_t>((j + 0.5) * static_cast<double>(rows.size()) / k);
    c.row(j) = points.row(rows[std::min(at, rows.size() - 1)]);
  }
  labels.assign(rows.size(), 0);
  Eigen::MatrixXd sums(k, d);
  std::vector<size_t> counts(static_cast<size_t>(k));
  for (int it = 0; it < iterations; ++it) {
    assign_nearest(points, rows, c, labels);
    sums.setZero();
    std::fill(counts.begin(), counts.end(), 0);
    for (size_t i = 0; i < rows.size(); ++i) {
      sums.row(labels[i]) += points.row(rows[i]).cast<double>();
      ++counts[labels[i]];
    }
    for (int j = 0; j < k; ++j)
      if (counts[static_cast<size_t>(j)] > 0)
        c.row(j) = (sums.row(j) / static_cast<double>(counts[static_cast<size_t>(j)])).cast<float>();
  }
  assign_nearest(points, rows, c, labels);
  return c;
}

// The SH palette: a k-means tree. A set of points with a budget of k entries is split into up to
// kFanout clusters by k-means, the budget shared among them by their sizes, and each part split again,
// until a budget is small enough for one flat k-means (kLeaf). Its cost grows with n·(kFanout·depth +
// kLeaf) instead of the n·k of one flat k-means over 65536 entries, which is out of reach on a CPU.
constexpr int kFanout = 16;
constexpr int kLeaf = 64;

void sh_palette_node(const MatrixXfR& points, std::vector<uint32_t> rows, int k, int iterations,
                     std::vector<std::vector<float>>& leaves,
                     std::vector<std::pair<uint32_t, uint32_t>>& out) {
  // out: (row, index within this node's own entries); leaves: this node's entries, in order.
  const auto d = points.cols();
  if (static_cast<size_t>(k) >= rows.size()) {  // every point its own entry
    for (size_t i = 0; i < rows.size(); ++i) {
      leaves.emplace_back(points.row(rows[i]).data(), points.row(rows[i]).data() + d);
      out.emplace_back(rows[i], static_cast<uint32_t>(i));
    }
    return;
  }
  std::vector<uint32_t> labels;
  if (k <= kLeaf) {
    const MatrixXfR c = kmeans(points, rows, k, iterations, labels);
    for (int j = 0; j < k; ++j) leaves.emplace_back(c.row(j).data(), c.row(j).data() + d);
    for (size_t i = 0; i < rows.size(); ++i) out.emplace_back(rows[i], labels[i]);
    return;
  }
  const int parts = std::min(kFanout, k);
  kmeans(points, rows, parts, iterations, labels);
  std::vector<std::vector<uint32_t>> members(static_cast<size_t>(parts));
  for (size_t i = 0; i < rows.size(); ++i) members[labels[i]].push_back(rows[i]);
  rows.clear();
  rows.shrink_to_fit();
  // Budgets by size (largest remainders), at least 1 for a non-empty part, 1 for a part of identical
  // points, never more than the part's size.
  std::vector<int> budget(static_cast<size_t>(parts), 0);
  size_t total = 0;
  for (const auto& m : members) total += m.size();
  auto identical = [&](const std::vector<uint32_t>& m) {
    for (size_t i = 1; i < m.size(); ++i)
      if (points.row(m[i]) != points.row(m[0])) return false;
    return true;
  };
  int given = 0;
  std::vector<std::pair<double, int>> remainders;
  for (int j = 0; j < parts; ++j) {
    const auto& m = members[static_cast<size_t>(j)];
    if (m.empty()) continue;
    if (identical(m)) {
      budget[static_cast<size_t>(j)] = 1;
    } else {
      const double share =
          static_cast<double>(k) * static_cast<double>(m.size()) / static_cast<double>(total);
      budget[static_cast<size_t>(j)] = std::clamp(static_cast<int>(share), 1, static_cast<int>(m.size()));
      remainders.emplace_back(share - std::floor(share), j);
    }
    given += budget[static_cast<size_t>(j)];
  }
  std::stable_sort(remainders.begin(), remainders.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (bool progress = true; given < k && progress;) {
    progress = false;
    for (const auto& r : remainders) {
      auto& b = budget[static_cast<size_t>(r.second)];
      if (given < k && b < static_cast<int>(members[static_cast<size_t>(r.second)].size())) {
        ++b;
        ++given;
        progress = true;
      }
    }
  }
  while (given > k) {  // only when more parts than budget: take back from the largest
    auto it = std::max_element(budget.begin(), budget.end());
    --*it;
    --given;
  }
  // Children in parallel; each is deterministic, and their results are joined in order.
  std::vector<std::vector<std::vector<float>>> child_leaves(static_cast<size_t>(parts));
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> child_out(static_cast<size_t>(parts));
  tbb::parallel_for(0, parts, [&](int j) {
    const auto u = static_cast<size_t>(j);
    if (members[u].empty() || budget[u] == 0) return;
    sh_palette_node(points, std::move(members[u]), budget[u], iterations, child_leaves[u], child_out[u]);
  });
  for (int j = 0; j < parts; ++j) {
    const auto u = static_cast<size_t>(j);
    const auto base = static_cast<uint32_t>(leaves.size());
    for (auto& l : child_leaves[u]) leaves.push_back(std::move(l));
    for (const auto& [row, idx] : child_out[u]) out.emplace_back(row, base + idx);
  }
}

}  // namespace

void sh_palette(const MatrixXfR& points, std::vector<uint32_t> rows, int k, int iterations,
                std::vector<std::vector<float>>& palette,
                std::vector<std::pair<uint32_t, uint32_t>>& assigned) {
  sh_palette_node(points, std::move(rows), k, iterations, palette, assigned);
}

}  // namespace anamorph::sog_detail
