// The .spz writer (write_splats_spz): what read_splats gives back is within the format's quantisation
// step per value, for versions 2–4 and SH degrees 0–3; writing what was read gives the same bytes
// again; empty clouds, capacity limits, bad values and out-of-range coordinates; real captures, and
// the streams of a file written by another SPZ writer (biker.spz) reproduced byte for byte.
#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

using test::TempDir;
namespace fs = std::filesystem;

float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

// Rotation angle (radians) between the rotations of two quaternions.
float angle_between(const Eigen::Quaternionf& a, const Eigen::Quaternionf& b) {
  const float d = std::min(1.f, std::abs(a.normalized().dot(b.normalized())));
  return 2.f * std::acos(d);
}

std::string gunzip(const std::string& z) {
  z_stream zs{};
  EXPECT_EQ(inflateInit2(&zs, 16 + MAX_WBITS), Z_OK);
  std::string out;
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(z.data()));
  zs.avail_in = static_cast<uInt>(z.size());
  int ret = Z_OK;
  while (ret == Z_OK) {
    const size_t old = out.size();
    out.resize(old + 65536);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + old);
    zs.avail_out = 65536;
    ret = inflate(&zs, Z_NO_FLUSH);
    out.resize(out.size() - zs.avail_out);
  }
  EXPECT_EQ(ret, Z_STREAM_END);
  inflateEnd(&zs);
  return out;
}

uint32_t u32(const std::string& s, size_t off) {
  uint32_t v;
  std::memcpy(&v, s.data() + off, 4);
  return v;
}
uint64_t u64(const std::string& s, size_t off) {
  uint64_t v;
  std::memcpy(&v, s.data() + off, 8);
  return v;
}

// The attribute streams of a version 4 file, decompressed (positions, alphas, colours, scales,
// rotations[, SH]).
std::vector<std::string> v4_streams(const std::string& file) {
  const size_t count = static_cast<uint8_t>(file[15]);
  const size_t toc = u32(file, 16);
  std::vector<std::string> out;
  size_t off = toc + 16 * count;
  for (size_t k = 0; k < count; ++k) {
    const uint64_t csize = u64(file, toc + 16 * k), usize = u64(file, toc + 16 * k + 8);
    std::string s(usize, '\0');
    EXPECT_EQ(ZSTD_decompress(s.data(), s.size(), file.data() + off, csize), usize);
    out.push_back(std::move(s));
    off += csize;
  }
  return out;
}

// The bounds stated in splat_io.h, per value, for values inside the format's range: half a
// quantisation step (SH: half a bucket plus half of the 8-bit step). Rotations: 9 bits per component
// (v3/v4) keep them within 0.35°; v2's 8 bits with w recomputed from x y z lose up to ≈ 13.3° where
// w ≈ 0 (1 − Σ x'² can be 2·√3·(0.5/127.5) too small, so w' ≤ 0.117), ≈ 1° on average.
struct Bounds {
  float position = 0.5f / 4096.f + 1e-6f;
  float log_scale = 0.5f / 16.f + 1e-5f;
  float opacity = 0.5f / 255.f + 1e-6f;
  float dc = 0.5f / (0.15f * 255.f) + 1e-5f;
  float sh1 = 4.5f / 128.f + 1e-6f;      // 5 bits: buckets of 8
  float sh_rest = 8.5f / 128.f + 1e-6f;  // 4 bits: buckets of 16
  float angle = 0.35f * 3.14159265f / 180.f;
  float mean_angle = 0.35f * 3.14159265f / 180.f;
};

Bounds bounds_for(int version, const SpzWriteOptions& o = {}) {
  Bounds b;
  b.sh1 = (0.5f * static_cast<float>(1 << (8 - o.sh1_bits)) + 0.5f) / 128.f + 1e-6f;
  b.sh_rest = (0.5f * static_cast<float>(1 << (8 - o.sh_rest_bits)) + 0.5f) / 128.f + 1e-6f;
  if (version == 2) {
    b.angle = 13.5f * 3.14159265f / 180.f;
    b.mean_angle = 1.5f * 3.14159265f / 180.f;
  }
  return b;
}

void expect_within(const SplatCloud& want, const SplatCloud& got, const Bounds& b) {
  ASSERT_EQ(got.size(), want.size());
  ASSERT_EQ(got.sh_degree, want.sh_degree);
  float worst_angle = 0.f, sum_angle = 0.f;
  for (size_t i = 0; i < want.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      ASSERT_NEAR(got.positions(r, k), want.positions(r, k), b.position) << i;
      // Stored ranges: log scale 0..255 / 16 − 10, DC colour (0..255 / 255 − 0.5) / 0.15.
      ASSERT_NEAR(got.log_scales(r, k), std::clamp(want.log_scales(r, k), -10.f, 255.f / 16.f - 10.f),
                  b.log_scale)
          << i;
      ASSERT_NEAR(got.sh_dc(r, k), std::clamp(want.sh_dc(r, k), -0.5f / 0.15f, 0.5f / 0.15f), b.dc) << i;
    }
    ASSERT_NEAR(sigmoid(got.opacity_logits[r]), sigmoid(want.opacity_logits[r]), b.opacity) << i;
    const float angle = angle_between(got.unit_rotation(i), want.unit_rotation(i));
    worst_angle = std::max(worst_angle, angle);
    sum_angle += angle;
    for (Eigen::Index k = 0; k < want.sh_rest.cols(); ++k)  // stored: (0..255 − 128) / 128
      ASSERT_NEAR(got.sh_rest(r, k), std::clamp(want.sh_rest(r, k), -1.f, 127.f / 128.f),
                  k < 9 ? b.sh1 : b.sh_rest)
          << i << " " << k;
  }
  EXPECT_LE(worst_angle, b.angle);
  if (want.empty()) return;
  const float mean_angle = sum_angle / static_cast<float>(want.size());
  EXPECT_LE(mean_angle, b.mean_angle);
  std::printf("  rotation error: worst %.3f°, mean %.4f° over %zu splats\n", worst_angle * 180 / 3.14159265,
              mean_angle * 180 / 3.14159265, want.size());
}

// make_cloud plus the cases that stress the encoders: rotations whose two largest components tie or
// nearly tie, a zero-w rotation, and every 8-bit colour and alpha code.
SplatCloud hard_cloud(size_t n, int degree, unsigned seed) {
  SplatCloud c = test::make_cloud(n, degree, false, seed);
  const float ties[][4] = {{1, 1, 0, 0}, {0.5f, 0.5f, 0.5f, 0.5f}, {1, 1.0004f, 0, 0},
                           {0, 1, 1, 1}, {0, 0.7f, -0.7f, 0.1f},   {1, -1, 1, -1.0003f},
                           {0, 0, 0, 1}, {0.6f, 0.6f, 0.52f, 0.1f}};
  for (size_t t = 0; t < std::size(ties) && t < n; ++t)
    for (int k = 0; k < 4; ++k) c.rotations(static_cast<Eigen::Index>(t), k) = ties[t][k];
  for (size_t i = 0; i < n && i < 256; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    c.sh_dc(r, 0) = (static_cast<float>(i) / 255.f - 0.5f) / 0.15f;
    const float p = std::clamp(static_cast<float>(i) / 255.f, 1e-4f, 1.f - 1e-4f);
    c.opacity_logits[r] = std::log(p / (1.f - p));
  }
  return c;
}

TEST(SpzWrite, RoundTripWithinTheQuantisationStepForEveryVersionAndDegree) {
  TempDir dir;
  for (int version : {2, 3, 4}) {
    for (int degree = 0; degree <= 3; ++degree) {
      SCOPED_TRACE("version " + std::to_string(version) + " degree " + std::to_string(degree));
      const SplatCloud c = hard_cloud(400, degree, 10 + static_cast<unsigned>(degree));
      const fs::path p = dir / "a.spz";
      write_splats_spz(p, c, {.version = version});
      SplatReadInfo info;
      const SplatCloud r = read_splats(p, &info);
      EXPECT_EQ(info.format, SplatFormat::kSpz);
      EXPECT_TRUE(info.warnings.empty());
      expect_within(c, r, bounds_for(version));
      // The header says what was written.
      const std::string file = test::read_all(p);
      const std::string raw = version == 4 ? file : gunzip(file);
      ASSERT_GE(raw.size(), 16u);
      EXPECT_EQ(raw.substr(0, 4), "NGSP");
      EXPECT_EQ(u32(raw, 4), static_cast<uint32_t>(version));
      EXPECT_EQ(u32(raw, 8), 400u);
      EXPECT_EQ(raw[12], degree);
      EXPECT_EQ(raw[13], 12);  // fractional bits
      EXPECT_EQ(raw[14], 0);   // flags
      if (version == 4) {
        EXPECT_EQ(raw[15], degree > 0 ? 6 : 5);  // streams (an empty SH stream is left out)
        EXPECT_EQ(u32(raw, 16), 32u);
      } else {
        const size_t rot = version == 2 ? 3 : 4;
        EXPECT_EQ(raw.size(), 16 + 400 * (9 + 1 + 3 + 3 + rot + 3 * (sh_coeff_count(degree) - 1)));
      }
    }
  }
}

TEST(SpzWrite, FullSh8BitsKeepsHalfAStep) {
  TempDir dir;
  const SpzWriteOptions o{.version = 3, .sh1_bits = 8, .sh_rest_bits = 8};
  const SplatCloud c = test::make_cloud(300, 3, false, 4);
  write_splats_spz(dir / "sh8.spz", c, o);
  const Bounds b = bounds_for(3, o);
  EXPECT_NEAR(b.sh1, 0.5f / 128.f + 0.5f / 128.f, 1e-5f);  // the bound itself: one 8-bit step
  expect_within(c, read_splats(dir / "sh8.spz"), b);
  // Finer SH costs bytes: the default bits compress better.
  write_splats_spz(dir / "sh54.spz", c);
  EXPECT_LT(fs::file_size(dir / "sh54.spz"), fs::file_size(dir / "sh8.spz"));
}

TEST(SpzWrite, WritingWhatWasReadGivesTheSameBytes) {
  TempDir dir;
  for (int version : {2, 3, 4}) {
    for (int degree = 0; degree <= 3; ++degree) {
      SCOPED_TRACE("version " + std::to_string(version) + " degree " + std::to_string(degree));
      const SpzWriteOptions o{.version = version};
      // Random quaternions: near ties of the two largest components happen by chance too.
      write_splats_spz(dir / "1.spz", hard_cloud(3000, degree, 50 + static_cast<unsigned>(version)), o);
      const SplatCloud once = read_splats(dir / "1.spz");
      write_splats_spz(dir / "2.spz", once, o);
      EXPECT_EQ(test::read_all(dir / "1.spz"), test::read_all(dir / "2.spz"));
      test::expect_same_cloud(once, read_splats(dir / "2.spz"));
    }
  }
}

TEST(SpzWrite, EmptyCloud) {
  TempDir dir;
  for (int version : {2, 3, 4}) {
    for (int degree : {0, 2}) {
      SCOPED_TRACE("version " + std::to_string(version) + " degree " + std::to_string(degree));
      SplatCloud c;
      c.resize(0, degree);
      write_splats_spz(dir / "e.spz", c, {.version = version});
      const SplatCloud r = read_splats(dir / "e.spz");
      EXPECT_EQ(r.size(), 0u);
      EXPECT_EQ(r.sh_degree, degree);
      const std::string file = test::read_all(dir / "e.spz");
      if (version == 4) {
        EXPECT_EQ(file.size(), 32u);  // no streams, an empty table
        EXPECT_EQ(file[15], 0);
      } else {
        EXPECT_EQ(gunzip(file).size(), 16u);
      }
    }
  }
}

TEST(SpzWrite, CountsBeyondTheFormatAreClearErrors) {
  const fs::path p = "/nonexistent/big.spz";
  auto message = [&](uint64_t n, int degree, int version) -> std::string {
    try {
      check_spz_capacity(p, n, degree, {.version = version});
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  // The header's count is 32-bit.
  const std::string m32 = message(uint64_t{1} << 32, 0, 3);
  EXPECT_NE(m32.find("4294967295"), std::string::npos) << m32;
  EXPECT_NE(m32.find("big.spz"), std::string::npos) << m32;
  // read_splats caps SPZ at 4 GiB decompressed: version 3, degree 3 is 65 bytes a splat after a
  // 16-byte header; version 4 has no header inside the streams.
  const uint64_t cap = uint64_t{4} << 30;
  const uint64_t v3d3 = (cap - 16) / 65, v4d0 = cap / 20;
  EXPECT_EQ(message(v3d3, 3, 3), "");
  const std::string m = message(v3d3 + 1, 3, 3);
  EXPECT_NE(m.find("at most " + std::to_string(v3d3)), std::string::npos) << m;
  EXPECT_EQ(message(v4d0, 0, 4), "");
  EXPECT_NE(message(v4d0 + 1, 0, 4), "");
  EXPECT_EQ(message(1000, 0, 3), "");
  // Options and degrees outside the format.
  EXPECT_NE(message(10, 0, 5).find("version 5"), std::string::npos);
  EXPECT_NE(message(10, 4, 3).find("degree 4"), std::string::npos);
  TempDir dir;
  const SplatCloud c = test::make_cloud(10, 1, false);
  EXPECT_THROW(write_splats_spz(dir / "x.spz", c, {.version = 1}), InputError);
  EXPECT_THROW(write_splats_spz(dir / "x.spz", c, {.sh1_bits = 0}), InputError);
  EXPECT_THROW(write_splats_spz(dir / "x.spz", c, {.sh_rest_bits = 9}), InputError);
  EXPECT_FALSE(fs::exists(dir / "x.spz"));
}

TEST(SpzWrite, BadValuesAreRefusedAndNothingIsWritten) {
  TempDir dir;
  const fs::path p = dir / "bad.spz";
  test::write_all(p, "previous content");
  auto message = [&](const SplatCloud& c) -> std::string {
    try {
      write_splats_spz(p, c);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  SplatCloud c = test::make_cloud(20, 1, false);
  c.positions(7, 1) = std::nanf("");
  std::string m = message(c);
  EXPECT_NE(m.find("splat 7"), std::string::npos) << m;
  EXPECT_NE(m.find("bad.spz"), std::string::npos) << m;
  c = test::make_cloud(20, 1, false);
  c.sh_rest(3, 4) = std::numeric_limits<float>::infinity();
  c.rotations.row(5).setZero();
  m = message(c);
  EXPECT_NE(m.find("splat 3"), std::string::npos) << m;
  EXPECT_NE(m.find("splat 5"), std::string::npos) << m;
  c = test::make_cloud(20, 1, false);
  c.log_scales.resize(19, 3);
  EXPECT_NE(message(c).find("rows"), std::string::npos);
  // A coordinate beyond the 24-bit range at 0 fractional bits.
  c = test::make_cloud(20, 1, false);
  c.positions(2, 0) = -9e6f;
  m = message(c);
  EXPECT_NE(m.find("splat 2"), std::string::npos) << m;
  EXPECT_NE(m.find("24-bit"), std::string::npos) << m;
  EXPECT_EQ(test::read_all(p), "previous content");
  // A tiny scale (−inf: a zero axis) saturates to the smallest stored scale instead.
  c = test::make_cloud(20, 1, false);
  c.log_scales(4, 2) = -std::numeric_limits<float>::infinity();
  write_splats_spz(p, c);
  EXPECT_FLOAT_EQ(read_splats(p).log_scales(4, 2), -10.f);
}

TEST(SpzWrite, LargeCoordinatesLowerTheFractionalBits) {
  TempDir dir;
  SplatCloud c = test::make_cloud(50, 0, false);
  c.positions(3, 2) = 3000.f;   // beyond ±2048: 11 bits
  c.positions(9, 0) = -2047.f;  // fits 12 bits alone
  write_splats_spz(dir / "far.spz", c);
  const std::string raw = gunzip(test::read_all(dir / "far.spz"));
  EXPECT_EQ(raw[13], 11);
  const SplatCloud r = read_splats(dir / "far.spz");
  Bounds b;
  b.position = 0.5f / 2048.f + 1e-6f;
  expect_within(c, r, b);
  write_splats_spz(dir / "far2.spz", r);
  EXPECT_EQ(test::read_all(dir / "far.spz"), test::read_all(dir / "far2.spz"));
  // The largest coordinate 0 fractional bits hold.
  c.positions(3, 2) = 8388607.f;
  write_splats_spz(dir / "edge.spz", c);
  EXPECT_EQ(gunzip(test::read_all(dir / "edge.spz"))[13], 0);
  EXPECT_EQ(read_splats(dir / "edge.spz").positions(3, 2), 8388607.f);
}

// Real captures: a Niantic-format v4 file (degree 0) and trained PLYs (degree 0 and 3).
TEST(SpzWrite, RealCapturesRoundTrip) {
  TempDir dir;
  bool any = false;
  for (const char* name : {"biker.spz", "donut_fused.ply", "pc_short.ply"}) {
    const fs::path src = test::shared_splats() / name;
    if (!fs::exists(src)) {
      std::printf("shared data absent, skipped: %s\n", src.string().c_str());
      continue;
    }
    any = true;
    SCOPED_TRACE(name);
    const SplatCloud c = read_splats(src);
    for (int version : {3, 4}) {
      write_splats_spz(dir / "r.spz", c, {.version = version});
      const SplatCloud r = read_splats(dir / "r.spz");
      expect_within(c, r, bounds_for(version));
      write_splats_spz(dir / "r2.spz", r, {.version = version});
      EXPECT_EQ(test::read_all(dir / "r.spz"), test::read_all(dir / "r2.spz"));
    }
  }
  if (!any) GTEST_SKIP() << "shared data absent: " << test::shared_splats();
}

// biker.spz was written by another SPZ encoder from float data: our re-encoding of what we decode
// from it must give back its bytes (every stream but rotations exactly; rotations except where our
// decode-then-encode fixed point moves a near tie).
TEST(SpzWrite, ReproducesTheStreamsOfAnotherWritersFile) {
  const fs::path src = test::shared_splats() / "biker.spz";
  if (!fs::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  TempDir dir;
  write_splats_spz(dir / "b.spz", read_splats(src), {.version = 4});
  const std::vector<std::string> theirs = v4_streams(test::read_all(src));
  const std::vector<std::string> ours = v4_streams(test::read_all(dir / "b.spz"));
  ASSERT_EQ(theirs.size(), 5u);
  ASSERT_EQ(ours.size(), 5u);
  const char* names[] = {"positions", "alphas", "colours", "scales", "rotations"};
  for (size_t k = 0; k < 4; ++k) {
    size_t bytes_differ = 0;
    for (size_t i = 0; i < std::min(theirs[k].size(), ours[k].size()); ++i)
      bytes_differ += theirs[k][i] != ours[k][i];
    EXPECT_TRUE(theirs[k] == ours[k]) << names[k] << ": " << bytes_differ << " bytes differ";
  }
  ASSERT_EQ(theirs[4].size(), ours[4].size());
  size_t differ = 0;
  for (size_t i = 0; i < ours[4].size(); i += 4) differ += theirs[4].compare(i, 4, ours[4], i, 4) != 0;
  std::printf("rotations re-encoded differently: %zu of %zu\n", differ, ours[4].size() / 4);
  EXPECT_LE(differ, ours[4].size() / 4 / 10000);
}

}  // namespace
}  // namespace anamorph
