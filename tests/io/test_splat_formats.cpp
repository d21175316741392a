// The lossy splat formats: antimatter15 .splat (read/write), PlayCanvas compressed PLY and Niantic
// SPZ v2/v3/v4 (read). SPZ files are encoded here by an independent test encoder (gzip / ZSTD).
#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cmath>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

using test::TempDir;

float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

uint8_t q8(float v) { return static_cast<uint8_t>(std::clamp(std::round(v), 0.f, 255.f)); }

// |<a, b>| of the normalised quaternions: 1 when they are the same rotation.
float quat_agreement(const Eigen::Quaternionf& a, const Eigen::Quaternionf& b) {
  return std::abs(a.normalized().dot(b.normalized()));
}

// Real files keep some SH DC colours outside [0, 1] (higher bands bring them back), so "mostly".
void expect_plausible(const SplatCloud& c, float max_extent) {
  ASSERT_GT(c.size(), 0u);
  size_t colour_in_range = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    ASSERT_TRUE(c.positions.row(r).allFinite()) << i;
    ASSERT_TRUE(c.log_scales.row(r).allFinite()) << i;
    ASSERT_TRUE(std::isfinite(c.opacity_logits[r])) << i;
    ASSERT_TRUE(c.sh_dc.row(r).allFinite()) << i;
    ASSERT_NEAR(c.rotations.row(r).norm(), 1.f, 2e-3f) << i;
    ASSERT_LT(c.positions.row(r).cwiseAbs().maxCoeff(), max_extent) << i;
    ASSERT_LT(c.log_scales.row(r).maxCoeff(), 5.f) << i;
    const Eigen::Array3f rgb = 0.5f + kShC0 * c.sh_dc.row(r).array();
    colour_in_range += (rgb >= -0.01f).all() && (rgb <= 1.01f).all();
    ASSERT_TRUE((rgb > -1.f).all() && (rgb < 2.f).all()) << i;
  }
  EXPECT_GT(colour_in_range, c.size() * 85 / 100);
}

// ---- .splat ----

TEST(SplatFormats, DotSplatRoundTripWithinQuantisation) {
  TempDir dir;
  SplatCloud c = test::make_cloud(300, 2, false);
  c.sh_dc(5, 0) = 100.f;  // colour far above 1 clamps to 255
  write_splats_dotsplat(dir / "a.splat", c);
  EXPECT_EQ(std::filesystem::file_size(dir / "a.splat"), 300u * 32u);
  SplatReadInfo info;
  const SplatCloud r = read_splats(dir / "a.splat", &info);
  EXPECT_EQ(info.format, SplatFormat::kSplat);
  ASSERT_EQ(r.size(), 300u);
  EXPECT_EQ(r.sh_degree, 0);
  EXPECT_TRUE(test::same_bits(r.positions, c.positions));
  for (Eigen::Index i = 0; i < 300; ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(r.log_scales(i, k), c.log_scales(i, k), 1e-5f);
      const float want = std::clamp(0.5f + kShC0 * c.sh_dc(i, k), 0.f, 1.f);
      EXPECT_NEAR(0.5f + kShC0 * r.sh_dc(i, k), want, 0.5f / 255.f + 1e-5f);
    }
    EXPECT_NEAR(sigmoid(r.opacity_logits[i]), sigmoid(c.opacity_logits[i]), 0.5f / 255.f + 1e-5f);
    EXPECT_GT(
        quat_agreement(r.unit_rotation(static_cast<size_t>(i)), c.unit_rotation(static_cast<size_t>(i))),
        0.999f);
  }
  // Raw layout: bytes 24..27 RGBA, 28..31 quaternion w x y z.
  const std::string raw = test::read_all(dir / "a.splat");
  EXPECT_EQ(static_cast<uint8_t>(raw[5 * 32 + 24]), 255);
  const Eigen::Quaternionf q0 = c.unit_rotation(0);
  EXPECT_EQ(static_cast<uint8_t>(raw[28]), q8(q0.w() * 128.f + 128.f));
  EXPECT_EQ(static_cast<uint8_t>(raw[29]), q8(q0.x() * 128.f + 128.f));
}

// ---- compressed PLY ----

uint32_t pack_unorm(float t, int bits) { return static_cast<uint32_t>(std::lround(t * ((1 << bits) - 1))); }

TEST(SplatFormats, CompressedPlyDecodesAHandPackedFile) {
  std::string h = "ply\nformat binary_little_endian 1.0\nelement chunk 1\n";
  for (const char* n :
       {"min_x", "min_y", "min_z", "max_x", "max_y", "max_z", "min_scale_x", "min_scale_y", "min_scale_z",
        "max_scale_x", "max_scale_y", "max_scale_z", "min_r", "min_g", "min_b", "max_r", "max_g", "max_b"})
    h += std::string("property float ") + n + "\n";
  h += "element vertex 2\nproperty uint packed_position\nproperty uint packed_rotation\n"
       "property uint packed_scale\nproperty uint packed_color\nelement sh 2\n";
  for (int i = 0; i < 9; ++i) h += "property uchar f_rest_" + std::to_string(i) + "\n";
  h += "end_header\n";
  for (float v :
       {-1.f, -2.f, -3.f, 1.f, 2.f, 5.f, -8.f, -7.f, -6.f, -2.f, -1.f, 0.f, -0.5f, 0.f, 0.f, 1.5f, 1.f, 1.f})
    test::put_le(h, v);
  const Eigen::Quaternionf q = Eigen::Quaternionf(0.3f, -0.8f, 0.4f, 0.2f).normalized();  // x largest
  auto rot_bits = [](float v) { return pack_unorm(v / std::sqrt(2.f) + 0.5f, 10); };
  // The largest component is implied positive: encode −q, the same rotation.
  const uint32_t rot = 1u << 30 | rot_bits(-q.w()) << 20 | rot_bits(-q.y()) << 10 | rot_bits(-q.z());
  for (int r = 0; r < 2; ++r) {
    test::put_le(h, (2047u << 21) | (0u << 11) | 1023u);                  // position
    test::put_le(h, rot);                                                 // rotation
    test::put_le(h, (0u << 21) | (1023u << 11) | pack_unorm(0.25f, 11));  // scale
    test::put_le(h, (255u << 24) | (0u << 16) | (51u << 8) | 128u);       // RGBA
  }
  for (int r = 0; r < 2; ++r)
    for (uint8_t v : {0, 255, 128, 10, 20, 30, 40, 50, 60}) test::put_le(h, v);
  TempDir dir;
  test::write_all(dir / "c.ply", h);
  SplatReadInfo info;
  const SplatCloud c = read_splats(dir / "c.ply", &info);
  EXPECT_EQ(info.format, SplatFormat::kCompressedPly);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.sh_degree, 1);
  EXPECT_NEAR(c.positions(1, 0), 1.f, 1e-6f);
  EXPECT_NEAR(c.positions(1, 1), -2.f, 1e-6f);
  EXPECT_NEAR(c.positions(1, 2), -3.f + 8.f * 1023.f / 2047.f, 1e-5f);
  EXPECT_NEAR(c.log_scales(0, 0), -8.f, 1e-6f);
  EXPECT_NEAR(c.log_scales(0, 1), -1.f, 1e-6f);
  EXPECT_NEAR(c.log_scales(0, 2), -6.f + 6.f * 0.25f, 2e-3f);
  EXPECT_GT(quat_agreement(c.unit_rotation(0), q), 0.99999f);
  EXPECT_GT(c.rotations(0, 1), 0.f);  // the implied largest component comes back positive
  EXPECT_NEAR(c.rotations.row(0).norm(), 1.f, 1e-5f);
  EXPECT_NEAR(0.5f + kShC0 * c.sh_dc(0, 0), 1.5f, 1e-5f);  // R = max_r
  EXPECT_NEAR(0.5f + kShC0 * c.sh_dc(0, 1), 0.f, 1e-5f);   // G = min_g
  EXPECT_NEAR(0.5f + kShC0 * c.sh_dc(0, 2), 0.2f, 1e-5f);  // B = 51/255 of [0, 1]
  EXPECT_NEAR(sigmoid(c.opacity_logits[0]), 128.f / 255.f, 1e-5f);
  // sh: f_rest_0..2 red coefficients 1..3 → columns 0, 3, 6; f_rest_3 green coeff 1 → column 1.
  EXPECT_FLOAT_EQ(c.sh_rest(1, 0), -4.f);
  EXPECT_FLOAT_EQ(c.sh_rest(1, 3), 4.f);
  EXPECT_FLOAT_EQ(c.sh_rest(1, 6), (128.5f / 256.f - 0.5f) * 8.f);
  EXPECT_FLOAT_EQ(c.sh_rest(1, 1), (10.5f / 256.f - 0.5f) * 8.f);
  EXPECT_FLOAT_EQ(c.sh_rest(1, 8), (60.5f / 256.f - 0.5f) * 8.f);
}

// Elements beyond chunk / vertex / sh (a tool's cameras with a list, metadata) are kept, in order,
// with the header's comments, and a PLY written from the cloud holds them byte for byte.
TEST(SplatFormats, CompressedPlyKeepsItsOtherElements) {
  std::string h =
      "ply\nformat binary_little_endian 1.0\ncomment made by a test\nelement camera 2\n"
      "property float fx\nproperty list uchar int ids\nelement chunk 1\n";
  for (const char* n : {"min_x", "min_y", "min_z", "max_x", "max_y", "max_z", "min_scale_x", "min_scale_y",
                        "min_scale_z", "max_scale_x", "max_scale_y", "max_scale_z"})
    h += std::string("property float ") + n + "\n";
  h += "element vertex 1\nproperty uint packed_position\nproperty uint packed_rotation\n"
       "property uint packed_scale\nproperty uint packed_color\nelement meta 1\nproperty ushort version\n"
       "end_header\n";
  test::put_le(h, 500.f);  // camera 0: fx 500, ids [7]
  test::put_le(h, uint8_t{1});
  test::put_le(h, int32_t{7});
  test::put_le(h, 600.f);  // camera 1: fx 600, ids [-1, 2]
  test::put_le(h, uint8_t{2});
  test::put_le(h, int32_t{-1});
  test::put_le(h, int32_t{2});
  for (float v : {-1.f, -1.f, -1.f, 1.f, 1.f, 1.f, -4.f, -4.f, -4.f, -2.f, -2.f, -2.f}) test::put_le(h, v);
  for (uint32_t v : {0u, 1u << 30 | 512u << 20 | 512u << 10 | 512u, 0u, 0xff8040c0u}) test::put_le(h, v);
  test::put_le(h, uint16_t{3});
  TempDir dir;
  test::write_all(dir / "c.ply", h);
  SplatReadInfo info;
  const SplatCloud c = read_splats(dir / "c.ply", &info);
  EXPECT_EQ(info.format, SplatFormat::kCompressedPly);
  EXPECT_TRUE(info.warnings.empty()) << info.warnings.front();
  ASSERT_EQ(c.size(), 1u);
  ASSERT_EQ(c.extra_elements.size(), 2u);
  EXPECT_EQ(c.extra_elements_before, 1u);  // camera came before the splats
  EXPECT_EQ(c.extra_elements[0].name, "camera");
  EXPECT_EQ(c.extra_elements[0].count, 2u);
  ASSERT_EQ(c.extra_elements[0].properties.size(), 2u);
  EXPECT_EQ(c.extra_elements[0].properties[1].count_type, "uchar");
  EXPECT_EQ(c.extra_elements[0].bytes.size(), 4u + 1 + 4 + 4 + 1 + 8);
  EXPECT_EQ(c.extra_elements[1].name, "meta");
  EXPECT_EQ(c.extra_elements[1].bytes, (std::vector<uint8_t>{3, 0}));
  EXPECT_EQ(c.ply_comments, std::vector<std::string>{"comment made by a test"});
  // Written as a standard PLY and read again: the same elements, bytes and comments.
  write_splats_ply(dir / "s.ply", c);
  const SplatCloud s = read_splats(dir / "s.ply");
  ASSERT_EQ(s.extra_elements.size(), 2u);
  EXPECT_EQ(s.extra_elements_before, 1u);
  for (size_t k = 0; k < 2; ++k) EXPECT_EQ(s.extra_elements[k].bytes, c.extra_elements[k].bytes);
  EXPECT_EQ(s.ply_comments, c.ply_comments);
  // A list that runs past the end is a one-line error naming the file.
  test::write_all(dir / "t.ply", h.substr(0, h.find("end_header\n") + 11 + 6));
  try {
    read_splats(dir / "t.ply");
    ADD_FAILURE() << "a truncated camera element was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("t.ply"), std::string::npos) << e.what();
  }
}

TEST(SplatFormats, CompressedPlyGuitar) {
  const auto src = test::shared_splats() / "guitar.compressed.ply";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  SplatReadInfo info;
  const SplatCloud c = read_splats(src, &info);
  EXPECT_EQ(info.format, SplatFormat::kCompressedPly);
  ASSERT_EQ(c.size(), 90854u);
  EXPECT_EQ(c.sh_degree, 0);
  expect_plausible(c, 100.f);
  EXPECT_LT(c.positions.col(1).maxCoeff(), 0.2f);  // y down: the guitar extends towards −y
  EXPECT_LT(c.positions.col(1).minCoeff(), -2.f);
}

// ---- SPZ ----

// Independent SPZ encoder (PLY/RDF cloud → SPZ/RUB), after the published format description.
std::string spz_payload(const SplatCloud& c, int version) {
  const size_t n = c.size();
  const int dim = sh_coeff_count(c.sh_degree) - 1;
  std::string pos, alpha, col, scale, rot, sh;
  const float flip[3] = {1.f, -1.f, -1.f};
  const float sh_flip[15] = {-1, -1, 1, -1, 1, 1, -1, 1, -1, 1, -1, -1, 1, -1, 1};
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<int32_t>(std::lround(flip[k] * c.positions(r, k) * 4096.f));
      for (int b = 0; b < 3; ++b) pos.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
      col.push_back(static_cast<char>(q8(c.sh_dc(r, k) * 0.15f * 255.f + 127.5f)));
      scale.push_back(static_cast<char>(q8((c.log_scales(r, k) + 10.f) * 16.f)));
    }
    alpha.push_back(static_cast<char>(q8(sigmoid(c.opacity_logits[r]) * 255.f)));
    const Eigen::Quaternionf u = c.unit_rotation(i);
    float xyzw[4] = {u.x(), -u.y(), -u.z(), u.w()};  // RUB
    if (version == 2) {
      const float s = xyzw[3] < 0 ? -1.f : 1.f;
      for (int k = 0; k < 3; ++k) rot.push_back(static_cast<char>(q8(s * xyzw[k] * 127.5f + 127.5f)));
    } else {
      int big = 0;
      for (int k = 1; k < 4; ++k)
        if (std::abs(xyzw[k]) > std::abs(xyzw[big])) big = k;
      const bool neg = xyzw[big] < 0;
      uint32_t comp = static_cast<uint32_t>(big);
      for (int k = 0; k < 4; ++k) {
        if (k == big) continue;
        const uint32_t sign = (xyzw[k] < 0) != neg;
        const auto mag = static_cast<uint32_t>(std::lround(511.f * std::abs(xyzw[k]) / std::sqrt(0.5f)));
        comp = comp << 10 | sign << 9 | mag;
      }
      test::put_le(rot, comp);
    }
    for (int k = 0; k < dim; ++k)
      for (int ch = 0; ch < 3; ++ch)
        sh.push_back(static_cast<char>(q8(sh_flip[k] * c.sh_rest(r, 3 * k + ch) * 128.f + 128.f)));
  }
  return pos + alpha + col + scale + rot + sh;
}

std::string spz_header(const SplatCloud& c, uint32_t version) {
  std::string h;
  test::put_le(h, uint32_t{0x5053474e});
  test::put_le(h, version);
  test::put_le(h, static_cast<uint32_t>(c.size()));
  h.push_back(static_cast<char>(c.sh_degree));
  h.push_back(12);  // fractional bits
  h.push_back(0);   // flags
  h.push_back(0);   // reserved (v4: number of streams, set by the caller)
  return h;
}

std::string gzip(const std::string& raw) {
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY),
            Z_OK);
  std::string out(deflateBound(&zs, raw.size()) + 64, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
  zs.avail_in = static_cast<uInt>(raw.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

std::string spz_v4(const SplatCloud& c) {
  const std::string all = spz_payload(c, 4);
  const size_t n = c.size();
  const size_t sizes[6] = {9 * n, n,     3 * n,
                           3 * n, 4 * n, 3 * static_cast<size_t>(sh_coeff_count(c.sh_degree) - 1) * n};
  const size_t streams = c.sh_degree > 0 ? 6 : 5;
  std::string h = spz_header(c, 4);
  h[15] = static_cast<char>(streams);
  test::put_le(h, uint32_t{32});
  h.resize(32, '\0');
  std::string toc, body;
  size_t off = 0;
  for (size_t k = 0; k < streams; ++k) {
    std::string z(ZSTD_compressBound(sizes[k]), '\0');
    const size_t zn = ZSTD_compress(z.data(), z.size(), all.data() + off, sizes[k], 3);
    EXPECT_FALSE(ZSTD_isError(zn));
    z.resize(zn);
    test::put_le(toc, uint64_t{zn});
    test::put_le(toc, uint64_t{sizes[k]});
    body += z;
    off += sizes[k];
  }
  return h + toc + body;
}

void expect_spz_close(const SplatCloud& want, const SplatCloud& got, int version) {
  ASSERT_EQ(got.size(), want.size());
  ASSERT_EQ(got.sh_degree, want.sh_degree);
  for (size_t i = 0; i < want.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(got.positions(r, k), want.positions(r, k), 0.6f / 4096.f);
      EXPECT_NEAR(got.log_scales(r, k), want.log_scales(r, k), 0.5f / 16.f + 1e-5f);
      EXPECT_NEAR(got.sh_dc(r, k), want.sh_dc(r, k), 0.5f / (0.15f * 255.f) + 1e-4f);
    }
    EXPECT_NEAR(sigmoid(got.opacity_logits[r]), sigmoid(want.opacity_logits[r]), 0.5f / 255.f + 1e-5f);
    EXPECT_GT(quat_agreement(got.unit_rotation(i), want.unit_rotation(i)), version == 2 ? 0.995f : 0.9999f);
    for (Eigen::Index k = 0; k < want.sh_rest.cols(); ++k)
      EXPECT_NEAR(got.sh_rest(r, k), want.sh_rest(r, k), 0.5f / 128.f + 1e-5f);
  }
}

TEST(SplatFormats, SpzVersions2To4RoundTripFromATestEncoder) {
  TempDir dir;
  for (int degree = 0; degree <= 3; ++degree) {
    const SplatCloud c = test::make_cloud(200, degree, false, 70 + degree);
    for (uint32_t version : {2u, 3u, 4u}) {
      const std::string file =
          version == 4 ? spz_v4(c) : gzip(spz_header(c, version) + spz_payload(c, static_cast<int>(version)));
      const auto p = dir / (std::string("v") += std::to_string(version) + ".spz");
      test::write_all(p, file);
      SplatReadInfo info;
      const SplatCloud r = read_splats(p, &info);
      EXPECT_EQ(info.format, SplatFormat::kSpz);
      EXPECT_TRUE(info.warnings.empty());
      SCOPED_TRACE("version " + std::to_string(version) + " degree " + std::to_string(degree));
      expect_spz_close(c, r, static_cast<int>(version));
    }
  }
}

TEST(SplatFormats, SpzDegree4IsCutToDegree3AndExtensionRecordsAreSkipped) {
  TempDir dir;
  const SplatCloud c = test::make_cloud(30, 3, false, 5);
  const std::string payload = spz_payload(c, 3);
  const size_t sh_bytes = 45 * c.size();
  std::string deg4 = payload.substr(0, payload.size() - sh_bytes);
  for (size_t i = 0; i < c.size(); ++i) {  // 24 coefficients per channel instead of 15
    deg4 += payload.substr(payload.size() - sh_bytes + 45 * i, 45);
    deg4 += std::string(27, static_cast<char>(128));
  }
  std::string header = spz_header(c, 3);
  header[12] = 4;
  header[14] = 0x2;                                  // has extension records...
  const std::string extension = "EXTENSION-RECORD";  // ...that sit between header and data
  test::write_all(dir / "d4.spz", gzip(header + extension + deg4));
  SplatReadInfo info;
  const SplatCloud r = read_splats(dir / "d4.spz", &info);
  EXPECT_EQ(r.sh_degree, 3);
  expect_spz_close(c, r, 3);
  ASSERT_EQ(info.warnings.size(), 2u);
  EXPECT_NE(info.warnings[0].find("degree 4"), std::string::npos);
  EXPECT_NE(info.warnings[1].find("extension"), std::string::npos);
}

TEST(SplatFormats, SpzBikerVersion4) {
  const auto src = test::shared_splats() / "biker.spz";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  SplatReadInfo info;
  const SplatCloud c = read_splats(src, &info);
  EXPECT_EQ(info.format, SplatFormat::kSpz);
  EXPECT_TRUE(info.warnings.empty());
  ASSERT_EQ(c.size(), 152746u);
  EXPECT_EQ(c.sh_degree, 0);
  expect_plausible(c, 1000.f);
  // SPZ's RUB is converted to the PLY convention (y down): the biker stands on y = 0 and extends
  // towards −y, as guitar.compressed.ply (stored in the PLY convention) does.
  EXPECT_LT(c.positions.col(1).maxCoeff(), 0.05f);
  EXPECT_LT(c.positions.col(1).minCoeff(), -2.f);
}

TEST(SplatFormats, BadSpzFiles) {
  TempDir dir;
  const SplatCloud c = test::make_cloud(100, 1, false);
  const std::string raw = spz_header(c, 3) + spz_payload(c, 3);
  auto message = [&](const std::string& bytes) -> std::string {
    test::write_all(dir / "b.spz", bytes);
    try {
      read_splats(dir / "b.spz");
    } catch (const FormatError& e) {
      return e.what();
    }
    return "NO FORMAT ERROR";
  };
  const std::string gz = gzip(raw);
  EXPECT_NE(message(gz.substr(0, gz.size() / 2)).find("truncated"), std::string::npos);
  std::string lying = raw;
  lying[10] = 0x40;  // numPoints ≈ 4 million for a payload of 100
  const std::string ml = message(gzip(lying));
  EXPECT_NE(ml.find("need"), std::string::npos) << ml;
  std::string v9 = raw;
  v9[4] = 9;
  EXPECT_NE(message(gzip(v9)).find("version 9"), std::string::npos);
  std::string v4 = spz_v4(c);
  EXPECT_NE(message(v4.substr(0, v4.size() - 10)).find("stream 5"), std::string::npos);
  std::string toc = v4;
  toc[32 + 8] = 1;  // positions stream claims a wrong uncompressed size
  EXPECT_NE(message(toc).find("stream 0"), std::string::npos);
}

}  // namespace
}  // namespace anamorph
