// The GaussianSplats3D .ksplat reader: files of compression levels 0, 1 and 2 and SH degrees 0–2
// written by the tests' own encoder (ksplat_encoder.h, from the documented layout: sections,
// full and partial buckets, halves, 8-bit SH) read back within each level's quantisation, and
// malformed files refused with one line naming the file and the item.
#include <gtest/gtest.h>

#include <cmath>

#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "ksplat_encoder.h"
#include "test_splat_util.h"

using namespace anamorph;
using test::TempDir;

namespace {

float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

// The largest |a − b| over two arrays of the same shape.
template <typename M>
float max_diff(const M& a, const M& b) {
  return a.size() == 0 ? 0.f : (a - b).cwiseAbs().maxCoeff();
}

void expect_within_level(const SplatCloud& src, const SplatCloud& got, const test::KsplatOptions& o) {
  ASSERT_EQ(got.size(), src.size());
  ASSERT_EQ(got.sh_degree, src.sh_degree);
  const float rel = o.level == 0 ? 1e-6f : 1.f / 2048.f;  // a half keeps 11 significant bits
  const float pos = o.level == 0 ? 0.f : 0.51f * o.block_size / 2.f / static_cast<float>(o.range) + 1e-6f;
  EXPECT_LE(max_diff(got.positions, src.positions), pos);
  // Stored linear: log of a value within rel of exp(log σ).
  EXPECT_LE(max_diff(got.log_scales, src.log_scales), rel * 1.01f + 1e-6f);
  EXPECT_LE(max_diff(got.rotations, src.rotations), 1.5f * rel);  // |q| components ≤ 1.5
  // Colour and alpha in 8 bits, as .splat.
  EXPECT_LE(max_diff(got.sh_dc, src.sh_dc), 0.51f / 255.f / kShC0);
  for (size_t i = 0; i < src.size(); ++i)
    EXPECT_NEAR(sigmoid(got.opacity_logits[static_cast<Eigen::Index>(i)]),
                sigmoid(src.opacity_logits[static_cast<Eigen::Index>(i)]), 0.51f / 255.f)
        << i;
  const float sh = o.level == 0   ? 0.f
                   : o.level == 1 ? 0.4f * rel
                                  : 0.51f * (o.sh_max - o.sh_min) / 255.f + 1e-6f;
  EXPECT_LE(max_diff(got.sh_rest, src.sh_rest), sh);
  if (o.level == 0) {
    EXPECT_TRUE(test::same_bits(got.positions, src.positions));
    EXPECT_TRUE(test::same_bits(got.rotations, src.rotations));
    EXPECT_TRUE(test::same_bits(got.sh_rest, src.sh_rest));
  }
}

}  // namespace

TEST(Ksplat, EveryLevelAndDegreeReadsBackWithinItsQuantisation) {
  TempDir dir;
  for (int level : {0, 1, 2})
    for (int degree : {0, 1, 2})
      for (int sections : {1, 3}) {
        SCOPED_TRACE("level " + std::to_string(level) + " degree " + std::to_string(degree) + " sections " +
                     std::to_string(sections));
        const SplatCloud src =
            test::make_cloud(200, degree, false, static_cast<unsigned>(10 * level + degree));
        test::KsplatOptions o;
        o.level = level;
        o.sections = sections;
        test::write_all(dir / "a.ksplat", test::encode_ksplat(src, o));
        SplatReadInfo info;
        const SplatCloud got = read_splats(dir / "a.ksplat", &info);
        EXPECT_EQ(info.format, SplatFormat::kKsplat);
        EXPECT_TRUE(info.warnings.empty()) << info.warnings.front();
        expect_within_level(src, got, o);
        EXPECT_EQ(detect_splat_format(dir / "a.ksplat"), SplatFormat::kKsplat);
      }
}

// Level 2 with the header's SH range left 0: the format's default, ±1.5.
TEST(Ksplat, Level2DefaultShRangeAndCoarseBuckets) {
  TempDir dir;
  const SplatCloud src = test::make_cloud(300, 2, false, 7);
  test::KsplatOptions o;
  o.level = 2;
  o.sh_min = o.sh_max = 0.f;
  o.bucket_capacity = 7;
  o.range = 1000;  // a coarser position grid than the default: the reader uses the header's
  o.spare = 0;
  test::write_all(dir / "d.ksplat", test::encode_ksplat(src, o));
  o.sh_min = -1.5f;
  o.sh_max = 1.5f;
  expect_within_level(src, read_splats(dir / "d.ksplat"), o);
}

TEST(Ksplat, LoadsAsAModelAndConvertsToPly) {
  TempDir dir;
  const SplatCloud src = test::make_cloud(50, 1, false, 3);
  test::write_all(dir / "m.ksplat", test::encode_ksplat(src, {.level = 1}));
  ModelReadInfo info;
  const Model m = load_model(dir / "m.ksplat", &info);
  EXPECT_TRUE(info.splats);
  EXPECT_EQ(info.splat_format, SplatFormat::kKsplat);
  ASSERT_EQ(m.splats.size(), 50u);
  save_model(dir / "m.ply", m);
  test::expect_same_cloud(m.splats, read_splats(dir / "m.ply"));
  EXPECT_STREQ(splat_format_name(SplatFormat::kKsplat), "ksplat");
}

namespace {

// The reader's one-line message for the file, or "" when it reads.
std::string error_of(const std::filesystem::path& p) {
  try {
    read_splats(p);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Ksplat, MalformedFilesAreOneLineErrorsNamingTheFileAndTheItem) {
  TempDir dir;
  const std::string good = test::encode_ksplat(test::make_cloud(40, 1, false, 5),
                                               {.level = 1, .sections = 2, .bucket_capacity = 4});
  struct Case {
    std::string name, bytes, expect;
  };
  std::vector<Case> cases;
  auto with = [&](auto edit) {
    std::string s = good;
    edit(s);
    return s;
  };
  cases.push_back({"short", good.substr(0, 1000), "shorter than the 4096-byte header"});
  cases.push_back({"major", with([](std::string& s) { s[0] = 1; }), "unsupported version 1.1"});
  cases.push_back({"minor", with([](std::string& s) { s[1] = 0; }), "unsupported version 0.0"});
  cases.push_back({"level", with([](std::string& s) { test::ks_put_u16(s, 20, 3); }), "compression level 3"});
  cases.push_back(
      {"sections", with([](std::string& s) { test::ks_put_u32(s, 4, 1000000); }), "1000000 section headers"});
  cases.push_back({"truncated", good.substr(0, good.size() - 10), "section 1: "});
  cases.push_back({"capacity", with([](std::string& s) { test::ks_put_u32(s, 4096 + 4, 0x7fffffff); }),
                   "section 0: 2147483647 splats"});
  cases.push_back({"count", with([](std::string& s) { test::ks_put_u32(s, 16, 41); }),
                   "announces 41 splats but its sections hold 40"});
  cases.push_back({"overfull", with([](std::string& s) { test::ks_put_u32(s, 4096, 30); }),
                   "section 0: holds 30 splats, more than its capacity 23"});
  cases.push_back(
      {"degree", with([](std::string& s) { test::ks_put_u16(s, 4096 + 40, 3); }), "section 0: SH degree 3"});
  cases.push_back({"buckets", with([](std::string& s) { test::ks_put_u32(s, 4096 + 32, 0); }),
                   "section 0: its buckets hold"});
  cases.push_back(
      {"partials", with([](std::string& s) { test::ks_put_u32(s, 4096 + 36, 500); }), "section 0: "});
  cases.push_back({"block", with([](std::string& s) { test::ks_put_f32(s, 4096 + 16, -1.f); }),
                   "section 0: bucket block size"});
  cases.push_back({"centre", with([](std::string& s) { test::ks_put_u16(s, 4096 + 20, 16); }),
                   "section 0: bucket centres of 16 bytes"});
  for (const Case& c : cases) {
    const auto p = dir / (c.name + ".ksplat");
    test::write_all(p, c.bytes);
    const std::string e = error_of(p);
    EXPECT_NE(e.find(p.string()), std::string::npos) << c.name << ": " << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << c.name << ": " << e;
  }
}

// A real .ksplat from the shared data, when there is one: it reads, and its values are sane.
TEST(Ksplat, SharedDataFileReads) {
  std::filesystem::path found;
  if (std::filesystem::exists(ANAMORPH_SHARED_DATA))
    for (const auto& e : std::filesystem::recursive_directory_iterator(ANAMORPH_SHARED_DATA))
      if (e.path().extension() == ".ksplat") {
        found = e.path();
        break;
      }
  if (found.empty()) GTEST_SKIP() << "optional: no .ksplat in the shared data " << ANAMORPH_SHARED_DATA;
  const SplatCloud c = read_splats(found);
  EXPECT_GT(c.size(), 0u);
  EXPECT_TRUE(c.positions.allFinite());
}
