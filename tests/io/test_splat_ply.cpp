// Inria 3DGS PLY reading and writing: bit-exact round trips, by-name property lookup, type
// conversion, extras, other elements, the SH layout conversion and format detection.
#include <gtest/gtest.h>

#include <cmath>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

using test::TempDir;

std::string standard_header(size_t n, int degree, bool normals, const char* format) {
  std::string h = std::string("ply\nformat ") + format + " 1.0\nelement vertex " + std::to_string(n) + "\n";
  auto p = [&](const std::string& name) { h += "property float " + name + "\n"; };
  p("x");
  p("y");
  p("z");
  if (normals) {
    p("nx");
    p("ny");
    p("nz");
  }
  for (int i = 0; i < 3; ++i) p("f_dc_" + std::to_string(i));
  for (int i = 0; i < 3 * (sh_coeff_count(degree) - 1); ++i) p("f_rest_" + std::to_string(i));
  p("opacity");
  for (int i = 0; i < 3; ++i) p("scale_" + std::to_string(i));
  for (int i = 0; i < 4; ++i) p("rot_" + std::to_string(i));
  return h + "end_header\n";
}

TEST(SplatPly, PcShortReadsExactlyTheDeclaredRowsAndRewritesBitExactly) {
  const auto src = test::shared_splats() / "pc_short.ply";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  SplatReadInfo info;
  const SplatCloud c = read_splats(src, &info);
  EXPECT_EQ(info.format, SplatFormat::kPly);
  ASSERT_EQ(c.size(), 100u);
  EXPECT_EQ(c.sh_degree, 3);
  EXPECT_EQ(c.normals.rows(), 100);
  EXPECT_TRUE(c.extras.empty());
  const std::string original = test::read_all(src);
  const size_t header_len = original.find("end_header\n") + 11;
  const size_t body = 100 * 62 * 4;
  ASSERT_EQ(info.warnings.size(), 1u);
  EXPECT_EQ(info.warnings[0],
            std::to_string(original.size() - header_len - body) + " trailing bytes after the last element");

  TempDir dir;
  write_splats_ply(dir / "out.ply", c);
  const std::string written = test::read_all(dir / "out.ply");
  ASSERT_EQ(written.size(), header_len + body);
  EXPECT_TRUE(written == original.substr(0, header_len + body)) << "round trip is not bit-exact";
  // Spot-check the coefficient-major conversion against the raw file: f_rest_15 is green coeff 1.
  const size_t row0 = header_len;
  EXPECT_EQ(c.sh_rest(0, 1), test::get_f32(original, row0 + 4 * (9 + 15)));
  EXPECT_EQ(c.sh_rest(0, 0), test::get_f32(original, row0 + 4 * 9));
  EXPECT_EQ(c.sh_rest(0, 3), test::get_f32(original, row0 + 4 * 10));
  EXPECT_EQ(c.sh_rest(0, 44), test::get_f32(original, row0 + 4 * (9 + 44)));
}

TEST(SplatPly, GeneratedCloudsOfEachDegreeRoundTripBitExactly) {
  TempDir dir;
  for (int degree = 0; degree <= 3; ++degree) {
    for (bool normals : {false, true}) {
      const SplatCloud c = test::make_cloud(257, degree, normals, 10 + degree);
      const auto p1 = dir / ("a" + std::to_string(degree) + ".ply");
      const auto p2 = dir / ("b" + std::to_string(degree) + ".ply");
      write_splats_ply(p1, c);
      const std::string bytes = test::read_all(p1);
      const std::string header = standard_header(257, degree, normals, "binary_little_endian");
      ASSERT_EQ(bytes.substr(0, header.size()), header);
      const size_t floats = (normals ? 17 : 14) + 3 * (sh_coeff_count(degree) - 1);
      EXPECT_EQ(bytes.size(), header.size() + 257 * floats * 4);
      SplatReadInfo info;
      const SplatCloud r = read_splats(p1, &info);
      EXPECT_TRUE(info.warnings.empty());
      test::expect_same_cloud(c, r);
      write_splats_ply(p2, r);
      EXPECT_TRUE(test::read_all(p2) == bytes) << "degree " << degree;
    }
  }
}

// The unrolled standard-layout decoder (streamed in several 4 MiB blocks here) against the generic
// per-property decoder, which an extra property forces.
TEST(SplatPly, StandardFastPathMatchesTheGenericDecoder) {
  TempDir dir;
  for (int degree : {0, 3}) {
    SplatCloud c = test::make_cloud(20000, degree, degree == 3, 90 + degree);  // > 16912 rows: 2 blocks
    write_splats_ply(dir / "fast.ply", c);
    c.extras.push_back({"id", "int", std::vector<uint8_t>(4 * c.size(), 7)});
    write_splats_ply(dir / "generic.ply", c);
    SplatCloud fast = read_splats(dir / "fast.ply");
    const SplatCloud generic = read_splats(dir / "generic.ply");
    ASSERT_EQ(generic.extras.size(), 1u);
    EXPECT_EQ(generic.extras[0].bytes, c.extras[0].bytes);
    fast.extras = generic.extras;
    test::expect_same_cloud(generic, fast);
    test::expect_same_cloud(c, fast);
  }
}

TEST(SplatPly, FRestIsWrittenChannelMajor) {
  SplatCloud c = test::make_cloud(2, 1, false);
  for (int k = 0; k < 3; ++k)       // coefficient k+1
    for (int ch = 0; ch < 3; ++ch)  // channel
      c.sh_rest(1, 3 * k + ch) = static_cast<float>(100 * ch + k);
  TempDir dir;
  write_splats_ply(dir / "c.ply", c);
  const std::string s = test::read_all(dir / "c.ply");
  const size_t row1 = s.find("end_header\n") + 11 + 23 * 4;
  for (int j = 0; j < 9; ++j) {  // f_rest_j = channel j/3, coefficient j%3 + 1
    const int channel = j / 3, coefficient = j % 3;
    EXPECT_EQ(test::get_f32(s, row1 + 4 * (6 + j)), static_cast<float>(100 * channel + coefficient)) << j;
  }
}

TEST(SplatPly, AsciiAndBigEndianRoundTripValueExactly) {
  TempDir dir;
  for (int degree = 0; degree <= 3; ++degree) {
    SplatCloud c = test::make_cloud(50, degree, degree % 2 == 1, 40 + degree);
    c.positions(3, 0) = 1e-30f;  // extreme but finite values survive the text form
    c.opacity_logits[4] = -3.4e38f;
    ExtraProperty e{"label", "ushort", {}};
    for (int i = 0; i < 50; ++i) {
      const uint16_t v = static_cast<uint16_t>(1000 * i + 7);
      e.bytes.push_back(static_cast<uint8_t>(v & 0xff));
      e.bytes.push_back(static_cast<uint8_t>(v >> 8));
    }
    c.extras.push_back(e);
    for (PlyEncoding enc : {PlyEncoding::kAscii, PlyEncoding::kBinaryBigEndian}) {
      const auto p = dir / "v.ply";
      write_splats_ply(p, c, {.encoding = enc});
      const std::string s = test::read_all(p);
      EXPECT_NE(s.find(enc == PlyEncoding::kAscii ? "format ascii 1.0" : "format binary_big_endian 1.0"),
                std::string::npos);
      const SplatCloud r = read_splats(p);
      test::expect_same_cloud(c, r);
    }
  }
}

TEST(SplatPly, DonutPropertiesAreFoundByName) {
  const auto src = test::shared_splats() / "donut_fused.ply";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  SplatReadInfo info;
  const SplatCloud c = read_splats(src, &info);
  ASSERT_EQ(c.size(), 45624u);
  EXPECT_EQ(c.sh_degree, 0);
  EXPECT_EQ(c.normals.rows(), 0);
  EXPECT_TRUE(c.extras.empty());
  EXPECT_TRUE(info.warnings.empty());
  // Raw order: x y z f_dc_0..2 opacity scale_0..2 rot_0..3.
  const std::string raw = test::read_all(src);
  const size_t body = raw.find("end_header\n") + 11;
  for (size_t row : {size_t{0}, size_t{12345}, size_t{45623}}) {
    const size_t o = body + row * 14 * 4;
    const auto i = static_cast<Eigen::Index>(row);
    EXPECT_EQ(c.positions(i, 2), test::get_f32(raw, o + 8));
    EXPECT_EQ(c.sh_dc(i, 1), test::get_f32(raw, o + 16));
    EXPECT_EQ(c.opacity_logits[i], test::get_f32(raw, o + 24));
    EXPECT_EQ(c.log_scales(i, 0), test::get_f32(raw, o + 28));
    EXPECT_EQ(c.rotations(i, 0), test::get_f32(raw, o + 40));
    EXPECT_EQ(c.rotations(i, 3), test::get_f32(raw, o + 52));
  }
  for (Eigen::Index i = 0; i < c.positions.rows(); ++i) ASSERT_TRUE(c.positions.row(i).allFinite());
}

// A hand-made file with a scrambled order, mixed types, extras and elements around the vertices.
std::string scrambled_ply(bool big_endian) {
  std::string h = std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\ncomment made by a test\n"
                  "element camera 2\nproperty list uchar int ids\nproperty float fov\n"
                  "element vertex 2\n"
                  "property double z\nproperty uchar tag\nproperty float rot_3\nproperty short f_dc_1\n"
                  "property float opacity\nproperty float x\nproperty float rot_0\nproperty float rot_1\n"
                  "property float rot_2\nproperty int8 scale_2\nproperty uint16 scale_1\nproperty float "
                  "scale_0\n"
                  "property float f_dc_0\nproperty float f_dc_2\nproperty float32 y\nproperty float weight\n"
                  "element face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n";
  auto put = [&](auto v) { big_endian ? test::put_be(h, v) : test::put_le(h, v); };
  // camera rows: a list of 3 and of 0 ints, then a float
  put(uint8_t{3});
  put(int32_t{1});
  put(int32_t{2});
  put(int32_t{3});
  put(45.f);
  put(uint8_t{0});
  put(60.f);
  for (int r = 0; r < 2; ++r) {
    put(static_cast<double>(0.25 + r));  // z
    put(static_cast<uint8_t>(200 + r));  // tag (extra)
    put(0.4f);                           // rot_3
    put(static_cast<int16_t>(-3 - r));   // f_dc_1
    put(1.5f);                           // opacity
    put(static_cast<float>(10 + r));     // x
    put(1.f);
    put(0.2f);
    put(0.3f);                      // rot_0..2
    put(static_cast<int8_t>(-5));   // scale_2
    put(static_cast<uint16_t>(7));  // scale_1
    put(-2.f);                      // scale_0
    put(0.5f);
    put(0.7f);                           // f_dc_0, f_dc_2
    put(static_cast<float>(-r));         // y
    put(static_cast<float>(0.125 * r));  // weight (extra)
  }
  put(uint8_t{3});
  put(int32_t{0});
  put(int32_t{1});
  put(int32_t{0});
  return h;
}

TEST(SplatPly, ScrambledOrderMixedTypesExtrasAndOtherElements) {
  TempDir dir;
  for (bool be : {false, true}) {
    test::write_all(dir / "s.ply", scrambled_ply(be));
    SplatReadInfo info;
    const SplatCloud c = read_splats(dir / "s.ply", &info);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.sh_degree, 0);
    for (Eigen::Index r = 0; r < 2; ++r) {
      EXPECT_EQ(c.positions.row(r), Eigen::RowVector3f(10.f + r, -static_cast<float>(r), 0.25f + r));
      EXPECT_EQ(c.rotations.row(r), Eigen::RowVector4f(1.f, 0.2f, 0.3f, 0.4f));
      EXPECT_EQ(c.log_scales.row(r), Eigen::RowVector3f(-2.f, 7.f, -5.f));
      EXPECT_EQ(c.sh_dc.row(r), Eigen::RowVector3f(0.5f, -3.f - r, 0.7f));
      EXPECT_EQ(c.opacity_logits[r], 1.5f);
    }
    ASSERT_EQ(c.extras.size(), 2u);
    EXPECT_EQ(c.extras[0].name, "tag");
    EXPECT_EQ(c.extras[0].type, "uchar");
    EXPECT_EQ(c.extras[0].bytes, (std::vector<uint8_t>{200, 201}));
    EXPECT_EQ(c.extras[1].name, "weight");
    float w1;
    std::memcpy(&w1, c.extras[1].bytes.data() + 4, 4);
    EXPECT_EQ(w1, 0.125f);
    // The other elements and the comment are kept, in host byte order.
    EXPECT_TRUE(info.warnings.empty());
    EXPECT_EQ(c.ply_comments, std::vector<std::string>{"comment made by a test"});
    ASSERT_EQ(c.extra_elements.size(), 2u);
    EXPECT_EQ(c.extra_elements_before, 1u);
    EXPECT_EQ(c.extra_elements[0].name, "camera");
    EXPECT_EQ(c.extra_elements[0].count, 2u);
    EXPECT_EQ(c.extra_elements[0].bytes.size(), (1 + 12 + 4) + (1 + 4));
    EXPECT_EQ(c.extra_elements[1].name, "face");
    ASSERT_EQ(c.extra_elements[1].properties.size(), 1u);
    EXPECT_EQ(c.extra_elements[1].properties[0].count_type, "uchar");
    EXPECT_EQ(c.extra_elements[1].properties[0].type, "int");
    int32_t second;
    std::memcpy(&second, c.extra_elements[1].bytes.data() + 1 + 4, 4);
    EXPECT_EQ(second, 1);
    // Extras are written back after the standard properties and survive another read.
    write_splats_ply(dir / "w.ply", c);
    const std::string s = test::read_all(dir / "w.ply");
    EXPECT_EQ(s.rfind("ply\nformat binary_little_endian 1.0\ncomment made by a test\n"
                      "element camera 2\nproperty list uchar int ids\nproperty float fov\nelement vertex 2\n",
                      0),
              0u);
    EXPECT_NE(s.find("property float rot_3\nproperty uchar tag\nproperty float weight\n"
                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n"),
              std::string::npos);
    test::expect_same_cloud(c, read_splats(dir / "w.ply"));
  }
}

TEST(SplatPly, AsciiFileWithElementsBeforeTheVertices) {
  TempDir dir;
  std::string s =
      "ply\r\nformat ascii 1.0\r\nelement camera 1\r\nproperty list uchar float m\r\n"
      "element vertex 2\r\n";
  for (const char* n : {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
                        "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    s += std::string("property float ") + n + "\r\n";
  s += "end_header\r\n2 0.5 0.25\r\n1 2 3 0.1 0.2 0.3 -1 -4 -4 -4 1 0 0 0\r\n"
       "+4 5 6e0 0.1 0.2 0.3 2 -3 -3 -3 0.5 0.5 0.5 0.5\r\n";
  test::write_all(dir / "a.ply", s);
  const SplatCloud c = read_splats(dir / "a.ply");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions.row(1), Eigen::RowVector3f(4.f, 5.f, 6.f));
  EXPECT_EQ(c.sh_dc(0, 2), 0.3f);
  EXPECT_EQ(c.rotations.row(1), Eigen::RowVector4f(0.5f, 0.5f, 0.5f, 0.5f));
}

TEST(SplatPly, IsSplatPlyAndDetectionLookOnlyAtTheHeader) {
  TempDir dir;
  write_splats_ply(dir / "s.ply", test::make_cloud(3, 1, true));
  EXPECT_TRUE(is_splat_ply(dir / "s.ply"));
  EXPECT_EQ(detect_splat_format(dir / "s.ply"), SplatFormat::kPly);
  EXPECT_STREQ(splat_format_name(SplatFormat::kCompressedPly), "compressed-ply");
  write_splats_dotsplat(dir / "d.splat", test::make_cloud(3, 0, false));
  EXPECT_EQ(detect_splat_format(dir / "d.splat"), SplatFormat::kSplat);
  EXPECT_FALSE(is_splat_ply(dir / "d.splat"));
  test::write_all(dir / "mesh.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_FALSE(is_splat_ply(dir / "mesh.ply"));
  test::write_all(dir / "junk.ply", "not a ply at all");
  EXPECT_FALSE(is_splat_ply(dir / "junk.ply"));
  EXPECT_THROW(is_splat_ply(dir / "missing.ply"), IoError);
  const auto guitar = test::shared_splats() / "guitar.compressed.ply";
  if (std::filesystem::exists(guitar)) {
    EXPECT_TRUE(is_splat_ply(guitar));
    EXPECT_EQ(detect_splat_format(guitar), SplatFormat::kCompressedPly);
  }
  const auto biker = test::shared_splats() / "biker.spz";
  if (std::filesystem::exists(biker)) {
    EXPECT_EQ(detect_splat_format(biker), SplatFormat::kSpz);
  }
}

}  // namespace
}  // namespace anamorph
