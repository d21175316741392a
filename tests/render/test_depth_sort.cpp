// Radix depth sort against std::stable_sort.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/depth_sort.h"

namespace anamorph {
namespace {

std::vector<uint32_t> reference_order(const std::vector<float>& depths, const std::vector<uint32_t>& ids) {
  std::vector<size_t> perm(ids.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::stable_sort(perm.begin(), perm.end(), [&](size_t a, size_t b) { return depths[a] > depths[b]; });
  std::vector<uint32_t> out(ids.size());
  for (size_t k = 0; k < perm.size(); ++k) out[k] = ids[perm[k]];
  return out;
}

TEST(DepthSort, FloatKeyIsMonotone) {
  const std::vector<float> v = {-1e30f, -5.f, -1.f, -1e-20f, 0.f, 1e-20f, 0.2f, 1.f, 3.5f, 1e30f};
  for (size_t i = 1; i < v.size(); ++i) EXPECT_LT(float_order_key(v[i - 1]), float_order_key(v[i])) << i;
}

class DepthSortSizes : public ::testing::TestWithParam<size_t> {};

TEST_P(DepthSortSizes, MatchesStableSort) {
  const size_t n = GetParam();
  std::mt19937 rng(static_cast<unsigned>(n));
  std::uniform_real_distribution<float> depth(0.2f, 50.f);
  std::vector<float> depths(n);
  std::vector<uint32_t> ids(n);
  for (size_t i = 0; i < n; ++i) {
    depths[i] = depth(rng);
    if (i % 7 == 3 && i > 0) depths[i] = depths[i - 1];  // ties: stability matters
    ids[i] = static_cast<uint32_t>(rng());
  }
  const auto expected = reference_order(depths, ids);
  sort_by_depth(depths, ids);
  EXPECT_EQ(ids, expected);
}

INSTANTIATE_TEST_SUITE_P(Sizes, DepthSortSizes, ::testing::Values(0, 1, 2, 17, 1000, 70000, 300001));

TEST(DepthSort, NegativeAndNarrowRangesAndReuse) {
  DepthSorter sorter;
  std::mt19937 rng(5);
  for (int round = 0; round < 3; ++round) {
    const size_t n = 50000 + 1000 * static_cast<size_t>(round);
    std::vector<float> depths(n);
    std::vector<uint32_t> ids(n);
    // Round 0: signs mixed; 1: a narrow range (upper key bytes equal, passes skipped); 2: constant.
    std::uniform_real_distribution<float> mixed(-10.f, 10.f), narrow(3.f, 3.001f);
    for (size_t i = 0; i < n; ++i) {
      depths[i] = round == 0 ? mixed(rng) : round == 1 ? narrow(rng) : 2.f;
      ids[i] = static_cast<uint32_t>(i);
    }
    const auto expected = reference_order(depths, ids);
    sorter.sort(depths, ids);
    EXPECT_EQ(ids, expected) << "round " << round;
  }
}

TEST(DepthSort, SizeMismatchThrows) {
  std::vector<float> d(3, 1.f);
  std::vector<uint32_t> ids(2);
  EXPECT_THROW(sort_by_depth(d, ids), InputError);
}

}  // namespace
}  // namespace anamorph
