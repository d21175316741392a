// Bad values inside valid splat files (anamorph/model/splat_validity.h): every kind in every format
// that can carry it is counted, dropped or repaired by its one rule on load, and kept as stored on
// request (SplatReadOptions::keep_invalid), which round-trips the file bit for bit. SPZ stores only
// fixed-point values (24-bit positions, 8-bit scales, alphas, colours, rotations): it cannot carry
// any of these kinds, so it only appears with the shared real files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/splat_validity.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

using test::TempDir;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

size_t of(const SplatDefects& d, SplatDefect k) { return d.of(k); }
size_t first(const SplatDefects& d, SplatDefect k) { return d.first[static_cast<size_t>(k)]; }

bool all_finite(const SplatCloud& c) {
  return c.positions.allFinite() && c.log_scales.allFinite() && c.rotations.allFinite() &&
         c.opacity_logits.allFinite() && c.sh_dc.allFinite() && c.sh_rest.allFinite() &&
         c.normals.allFinite();
}

// 40 plausible splats (degree 2, normals, a per-splat extra holding the row index) with one kind of bad
// value per marked row. Rows dropped: 3 5 6 8 9 10 12 13 28.
SplatCloud bad_cloud() {
  SplatCloud c = test::make_cloud(40, 2, true, 13);
  ExtraProperty label{"label", "ushort", {}};
  for (uint16_t i = 0; i < 40; ++i) {
    label.bytes.push_back(static_cast<uint8_t>(i & 0xff));
    label.bytes.push_back(static_cast<uint8_t>(i >> 8));
  }
  c.extras.push_back(label);
  c.positions(3, 1) = kNaN;
  c.positions(5, 2) = kInf;
  c.positions(6, 0) = -1e19f;  // absurd: beyond 1e18
  c.log_scales(8, 0) = kNaN;
  c.log_scales(9, 1) = kInf;
  c.log_scales(10, 2) = 25.f;  // absurd: beyond 20
  c.opacity_logits[12] = kNaN;
  c.opacity_logits[13] = -kInf;
  c.log_scales(15, 2) = -kInf;  // a zero scale
  c.log_scales(16, 0) = -45.f;  // below e^-40
  c.rotations.row(18).setZero();
  c.rotations(19, 2) = kNaN;
  c.rotations.row(20) << 1e-30f, 0.f, 0.f, 0.f;  // squared norm underflows
  c.rotations.row(21) << 3e19f, 1.f, 0.f, 0.f;   // squared norm overflows
  c.sh_dc(23, 1) = kNaN;
  c.sh_rest(24, 7) = kInf;
  c.normals(26, 0) = kNaN;
  c.positions(28, 0) = kNaN;  // two kinds in one splat: counted in both, dropped once
  c.sh_rest(28, 0) = kNaN;
  return c;
}

void expect_bad_cloud_counts(const SplatDefects& d) {
  EXPECT_EQ(of(d, SplatDefect::kPosition), 4u);
  EXPECT_EQ(first(d, SplatDefect::kPosition), 3u);
  EXPECT_EQ(of(d, SplatDefect::kScale), 3u);
  EXPECT_EQ(first(d, SplatDefect::kScale), 8u);
  EXPECT_EQ(of(d, SplatDefect::kOpacity), 2u);
  EXPECT_EQ(first(d, SplatDefect::kOpacity), 12u);
  EXPECT_EQ(of(d, SplatDefect::kTinyScale), 2u);
  EXPECT_EQ(first(d, SplatDefect::kTinyScale), 15u);
  EXPECT_EQ(of(d, SplatDefect::kRotation), 4u);
  EXPECT_EQ(first(d, SplatDefect::kRotation), 18u);
  EXPECT_EQ(of(d, SplatDefect::kSh), 3u);
  EXPECT_EQ(first(d, SplatDefect::kSh), 23u);
  EXPECT_EQ(of(d, SplatDefect::kNormal), 1u);
  EXPECT_EQ(first(d, SplatDefect::kNormal), 26u);
  EXPECT_EQ(d.dropped, 9u);
}

// The rules applied by hand: the kept rows in order, each bad value replaced as documented, every other
// value bit for bit the source's.
SplatCloud repaired_by_hand(const SplatCloud& src) {
  const std::vector<int> dropped = {3, 5, 6, 8, 9, 10, 12, 13, 28};
  SplatCloud c = src;
  c.log_scales(15, 2) = -40.f;
  c.log_scales(16, 0) = -40.f;
  for (int r : {18, 19, 20, 21}) c.rotations.row(r) << 1.f, 0.f, 0.f, 0.f;
  c.sh_dc(23, 1) = 0.f;
  c.sh_rest(24, 7) = 0.f;
  c.normals.row(26).setZero();
  SplatCloud out;
  const size_t n = src.size() - dropped.size();
  out.resize(n, src.sh_degree, true);
  out.extras = {ExtraProperty{"label", "ushort", {}}};
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(src.size()); ++i) {
    if (std::find(dropped.begin(), dropped.end(), i) != dropped.end()) continue;
    out.positions.row(k) = c.positions.row(i);
    out.log_scales.row(k) = c.log_scales.row(i);
    out.rotations.row(k) = c.rotations.row(i);
    out.opacity_logits[k] = c.opacity_logits[i];
    out.sh_dc.row(k) = c.sh_dc.row(i);
    out.sh_rest.row(k) = c.sh_rest.row(i);
    out.normals.row(k) = c.normals.row(i);
    out.extras[0].bytes.push_back(static_cast<uint8_t>(i));
    out.extras[0].bytes.push_back(0);
    ++k;
  }
  return out;
}

bool has_warning(const SplatReadInfo& info, const std::string& text) {
  for (const auto& w : info.warnings)
    if (w.find(text) != std::string::npos) return true;
  return false;
}

TEST(SplatBadValues, OneRulePerKindOnACloud) {
  const SplatCloud src = bad_cloud();
  SplatCloud c = src;
  const SplatDefects found = find_splat_defects(c);
  expect_bad_cloud_counts(found);
  EXPECT_FALSE(found.repaired);
  test::expect_same_cloud(c, src);  // finding changes nothing
  const SplatDefects fixed = repair_splat_defects(c);
  expect_bad_cloud_counts(fixed);
  EXPECT_TRUE(fixed.repaired);
  test::expect_same_cloud(c, repaired_by_hand(src));
  EXPECT_TRUE(all_finite(c));
  EXPECT_FALSE(find_splat_defects(c).any());  // the rules leave nothing to find

  // A clean cloud is left bit for bit.
  const SplatCloud clean = test::make_cloud(100, 3, true, 2);
  SplatCloud again = clean;
  EXPECT_FALSE(repair_splat_defects(again).any());
  test::expect_same_cloud(again, clean);

  // The messages name the count, the kind, the first splat and the rule.
  const auto lines = describe_splat_defects(fixed);
  ASSERT_EQ(lines.size(), kSplatDefectKinds + 1);  // + "9 splats dropped in all"
  EXPECT_EQ(lines[0], "4 splats with a non-finite or absurd position (|x| > 1e18) (first: splat 3): dropped");
  EXPECT_EQ(lines[4],
            "4 splats with a zero or non-finite quaternion (first: splat 18): rotation set to the identity");
  EXPECT_EQ(lines[6], "1 splat with a non-finite normal (splat 26): normal set to (0, 0, 0)");
  EXPECT_EQ(lines.back(), "9 splats dropped in all");
  EXPECT_NE(describe_splat_defects(found)[0].find("kept as stored"), std::string::npos);
}

TEST(SplatBadValues, BoundsOfTheAbsurdAreExact) {
  SplatCloud c = test::make_cloud(6, 0, false, 3);
  c.positions(0, 0) = 1e18f;  // at the bound: kept
  c.positions(1, 0) = std::nextafter(1e18f, kInf);
  c.log_scales(2, 0) = 20.f;  // at the bound: kept
  c.log_scales(3, 0) = std::nextafter(20.f, kInf);
  c.log_scales(4, 0) = -40.f;  // at the bound: kept, not "tiny"
  c.log_scales(5, 0) = std::nextafter(-40.f, -kInf);
  const SplatDefects d = find_splat_defects(c);
  EXPECT_EQ(of(d, SplatDefect::kPosition), 1u);
  EXPECT_EQ(first(d, SplatDefect::kPosition), 1u);
  EXPECT_EQ(of(d, SplatDefect::kScale), 1u);
  EXPECT_EQ(first(d, SplatDefect::kScale), 3u);
  EXPECT_EQ(of(d, SplatDefect::kTinyScale), 1u);
  EXPECT_EQ(first(d, SplatDefect::kTinyScale), 5u);
  // The smallest quaternion kept: squared norm FLT_MIN (a normal float).
  SplatCloud q = test::make_cloud(2, 0, false, 4);
  q.rotations.row(0) << std::sqrt(FLT_MIN) * 1.0001f, 0.f, 0.f, 0.f;
  q.rotations.row(1) << std::sqrt(FLT_MIN) * 0.5f, 0.f, 0.f, 0.f;
  const SplatDefects dq = find_splat_defects(q);
  EXPECT_EQ(of(dq, SplatDefect::kRotation), 1u);
  EXPECT_EQ(first(dq, SplatDefect::kRotation), 1u);
}

// Binary little endian (streamed), big endian and ASCII (read whole): the same counts and result.
TEST(SplatBadValues, PlyEveryKindCountedAndRepairedOnLoad) {
  TempDir dir;
  const SplatCloud src = bad_cloud();
  const SplatCloud want = repaired_by_hand(src);
  for (PlyEncoding enc :
       {PlyEncoding::kBinaryLittleEndian, PlyEncoding::kBinaryBigEndian, PlyEncoding::kAscii}) {
    SCOPED_TRACE(static_cast<int>(enc));
    write_splats_ply(dir / "bad.ply", src, {.encoding = enc});
    SplatReadInfo info;
    const SplatCloud got = read_splats(dir / "bad.ply", &info);
    expect_bad_cloud_counts(info.defects);
    EXPECT_TRUE(info.defects.repaired);
    test::expect_same_cloud(got, want);
    EXPECT_TRUE(all_finite(got));
    EXPECT_TRUE(has_warning(
        info, "4 splats with a non-finite or absurd position (|x| > 1e18) (first: splat 3): dropped"));
    EXPECT_TRUE(has_warning(
        info, "3 splats with a non-finite SH coefficient (first: splat 23): those coefficients set to 0"));
    EXPECT_TRUE(has_warning(info, "9 splats dropped in all"));
  }
}

TEST(SplatBadValues, PlyKeptAsStoredRoundTripsBitExactly) {
  TempDir dir;
  const SplatCloud src = bad_cloud();
  for (PlyEncoding enc :
       {PlyEncoding::kBinaryLittleEndian, PlyEncoding::kBinaryBigEndian, PlyEncoding::kAscii}) {
    SCOPED_TRACE(static_cast<int>(enc));
    write_splats_ply(dir / "bad.ply", src, {.encoding = enc});
    SplatReadInfo info;
    const SplatCloud got = read_splats(dir / "bad.ply", &info, {.keep_invalid = true});
    expect_bad_cloud_counts(info.defects);  // counted all the same
    EXPECT_FALSE(info.defects.repaired);
    EXPECT_TRUE(has_warning(info, "(first: splat 3): kept as stored"));
    if (enc != PlyEncoding::kAscii) test::expect_same_cloud(got, src);  // ASCII keeps NaN, not its payload
    write_splats_ply(dir / "back.ply", got, {.encoding = enc});
    EXPECT_EQ(test::read_all(dir / "back.ply"), test::read_all(dir / "bad.ply"));
  }
}

// The old policy threw on a NaN position; a file whose every splat is bad now reads as an empty cloud,
// and the first bad row is named in the warning.
TEST(SplatBadValues, AllSplatsBadGivesAnEmptyCloudAndNamesTheRow) {
  TempDir dir;
  SplatCloud c = test::make_cloud(3, 0, false, 9);
  c.positions.col(0).setConstant(kNaN);
  write_splats_ply(dir / "all.ply", c);
  SplatReadInfo info;
  EXPECT_EQ(read_splats(dir / "all.ply", &info).size(), 0u);
  EXPECT_EQ(info.defects.dropped, 3u);
  EXPECT_TRUE(has_warning(
      info, "3 splats with a non-finite or absurd position (|x| > 1e18) (first: splat 0): dropped"));
}

// ---- .splat: positions and linear scales are float32; the quaternion bytes can encode zero ----

std::string dotsplat_row(const float pos[3], const float scale[3], uint8_t alpha, const uint8_t quat[4]) {
  std::string r;
  for (int k = 0; k < 3; ++k) test::put_le(r, pos[k]);
  for (int k = 0; k < 3; ++k) test::put_le(r, scale[k]);
  for (uint8_t b : {uint8_t{200}, uint8_t{100}, uint8_t{50}, alpha}) r.push_back(static_cast<char>(b));
  for (int k = 0; k < 4; ++k) r.push_back(static_cast<char>(quat[k]));
  return r;
}

TEST(SplatBadValues, DotSplatEveryKindItCanCarry) {
  TempDir dir;
  const uint8_t ident[4] = {255, 128, 128, 128}, zero[4] = {128, 128, 128, 128};
  const float ok_pos[3] = {0.5f, -1.f, 2.f}, ok_scale[3] = {1.f, 0.5f, 0.25f};
  // Linear scales of 1, 0.5, 0.25 and the quaternion (1, 0, 0, 0) survive log/exp and the bytes exactly,
  // so the whole file can be compared when the bad values are kept.
  std::string file;
  auto row = [&](const float* p, const float* s, const uint8_t* q) { file += dotsplat_row(p, s, 255, q); };
  row(ok_pos, ok_scale, ident);  // 0 clean
  {
    const float p[3] = {kNaN, 0.f, 0.f};
    row(p, ok_scale, ident);
  }  // 1 position
  {
    const float p[3] = {0.f, -kInf, 0.f};
    row(p, ok_scale, ident);
  }  // 2 position
  {
    const float s[3] = {1.f, kNaN, 1.f};
    row(ok_pos, s, ident);
  }  // 3 scale
  {
    const float s[3] = {kInf, 1.f, 1.f};
    row(ok_pos, s, ident);
  }  // 4 scale
  {
    const float s[3] = {1.f, 1.f, 0.f};
    row(ok_pos, s, ident);
  }                              // 5 zero scale
  row(ok_pos, ok_scale, zero);   // 6 zero quaternion
  row(ok_pos, ok_scale, ident);  // 7 clean
  test::write_all(dir / "bad.splat", file);

  SplatReadInfo info;
  const SplatCloud c = read_splats(dir / "bad.splat", &info);
  EXPECT_EQ(info.format, SplatFormat::kSplat);
  EXPECT_EQ(of(info.defects, SplatDefect::kPosition), 2u);
  EXPECT_EQ(first(info.defects, SplatDefect::kPosition), 1u);
  EXPECT_EQ(of(info.defects, SplatDefect::kScale), 2u);
  EXPECT_EQ(first(info.defects, SplatDefect::kScale), 3u);
  EXPECT_EQ(of(info.defects, SplatDefect::kTinyScale), 1u);
  EXPECT_EQ(of(info.defects, SplatDefect::kRotation), 1u);
  EXPECT_EQ(first(info.defects, SplatDefect::kRotation), 6u);
  EXPECT_EQ(info.defects.dropped, 4u);
  ASSERT_EQ(c.size(), 4u);  // rows 0, 5, 6, 7
  EXPECT_TRUE(all_finite(c));
  EXPECT_EQ(c.log_scales(1, 2), -40.f);  // the zero axis: flat, at the floor
  EXPECT_EQ(c.rotations.row(2), Eigen::RowVector4f(1.f, 0.f, 0.f, 0.f));
  EXPECT_EQ(c.positions.row(3), Eigen::RowVector3f(0.5f, -1.f, 2.f));
  // A negative scale has no log: it reads as NaN and goes with the non-finite scales.
  {
    const float s[3] = {1.f, -2.f, 1.f};
    test::write_all(dir / "neg.splat", dotsplat_row(ok_pos, s, 255, ident));
  }
  SplatReadInfo neg;
  EXPECT_EQ(read_splats(dir / "neg.splat", &neg).size(), 0u);
  EXPECT_EQ(of(neg.defects, SplatDefect::kScale), 1u);

  // Kept as stored: the file comes back byte for byte.
  SplatReadInfo kept;
  const SplatCloud k = read_splats(dir / "bad.splat", &kept, {.keep_invalid = true});
  EXPECT_EQ(k.size(), 8u);
  EXPECT_EQ(kept.defects.dropped, 4u);  // found (what would have been dropped), nothing removed
  write_splats_dotsplat(dir / "back.splat", k);
  EXPECT_EQ(test::read_all(dir / "back.splat"), file);
}

// ---- compressed PLY: the per-chunk float bounds can be NaN or infinite ----

uint32_t unorm_bits(float t, int bits) { return static_cast<uint32_t>(std::lround(t * ((1 << bits) - 1))); }

// 4 chunks of 256 splats. Chunk 1 has a NaN position bound, chunk 2 an infinite scale bound, chunk 3 a
// NaN colour bound; chunk 0 is clean.
std::string compressed_ply_with_bad_chunks() {
  std::string h = "ply\nformat binary_little_endian 1.0\nelement chunk 4\n";
  for (const char* n :
       {"min_x", "min_y", "min_z", "max_x", "max_y", "max_z", "min_scale_x", "min_scale_y", "min_scale_z",
        "max_scale_x", "max_scale_y", "max_scale_z", "min_r", "min_g", "min_b", "max_r", "max_g", "max_b"})
    h += std::string("property float ") + n + "\n";
  h += "element vertex 1024\nproperty uint packed_position\nproperty uint packed_rotation\n"
       "property uint packed_scale\nproperty uint packed_color\nend_header\n";
  for (int chunk = 0; chunk < 4; ++chunk) {
    float b[18] = {-1, -1, -1, 1, 1, 1, -6, -6, -6, -3, -3, -3, 0, 0, 0, 1, 1, 1};
    if (chunk == 1) b[0] = kNaN;   // min_x
    if (chunk == 2) b[10] = kInf;  // max_scale_y
    if (chunk == 3) b[13] = kNaN;  // min_g
    for (float v : b) test::put_le(h, v);
  }
  for (int i = 0; i < 1024; ++i) {
    const float t = static_cast<float>(i % 256) / 255.f;
    test::put_le(h, unorm_bits(t, 11) << 21 | unorm_bits(1 - t, 10) << 11 | unorm_bits(0.5f, 11));
    test::put_le(h, uint32_t{0} << 30 | 512u << 20 | 512u << 10 | 512u);  // w largest, the rest ≈ 0
    test::put_le(h, unorm_bits(t, 11) << 21 | unorm_bits(0.5f, 10) << 11 | unorm_bits(1.f, 11));
    test::put_le(h, uint32_t{200} << 24 | uint32_t{100} << 16 | uint32_t{50} << 8 | uint32_t{180});
  }
  return h;
}

TEST(SplatBadValues, CompressedPlyBadChunkBounds) {
  TempDir dir;
  test::write_all(dir / "c.ply", compressed_ply_with_bad_chunks());
  SplatReadInfo info;
  const SplatCloud c = read_splats(dir / "c.ply", &info);
  EXPECT_EQ(info.format, SplatFormat::kCompressedPly);
  EXPECT_EQ(of(info.defects, SplatDefect::kPosition), 256u);
  EXPECT_EQ(first(info.defects, SplatDefect::kPosition), 256u);
  EXPECT_EQ(of(info.defects, SplatDefect::kScale), 256u);
  EXPECT_EQ(first(info.defects, SplatDefect::kScale), 512u);
  EXPECT_EQ(of(info.defects, SplatDefect::kSh), 256u);
  EXPECT_EQ(first(info.defects, SplatDefect::kSh), 768u);
  EXPECT_EQ(info.defects.dropped, 512u);
  ASSERT_EQ(c.size(), 512u);  // chunks 0 and 3
  EXPECT_TRUE(all_finite(c));
  for (Eigen::Index i = 256; i < 512; ++i) {  // chunk 3: the NaN green channel is 0, red and blue kept
    ASSERT_EQ(c.sh_dc(i, 1), 0.f) << i;
    ASSERT_EQ(c.sh_dc(i, 0), c.sh_dc(i - 256, 0)) << i;
  }
  SplatReadInfo kept;
  const SplatCloud k = read_splats(dir / "c.ply", &kept, {.keep_invalid = true});
  EXPECT_EQ(k.size(), 1024u);
  EXPECT_TRUE(std::isnan(k.positions(300, 0)));
}

// The real files load without a single bad value left, whatever they held.
TEST(SplatBadValues, SharedRealFilesLoadClean) {
  const auto dir = test::shared_splats();
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "shared data absent: " << dir;
  for (const char* name : {"pc_short.ply", "donut_fused.ply", "guitar.compressed.ply", "biker.spz"}) {
    SCOPED_TRACE(name);
    SplatReadInfo info, kept;
    const SplatCloud c = read_splats(dir / name, &info);
    const SplatCloud k = read_splats(dir / name, &kept, {.keep_invalid = true});
    EXPECT_TRUE(all_finite(c));
    EXPECT_FALSE(find_splat_defects(c).any());
    EXPECT_EQ(k.size(), c.size() + info.defects.dropped);
    EXPECT_EQ(kept.defects.count, info.defects.count);
  }
}

}  // namespace
}  // namespace anamorph
