// Bad splat input: each case must end in a typed error whose message says what is wrong (and for
// lying headers, before any gigantic allocation), never a crash or garbage.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

using test::TempDir;

// Runs read_splats and returns the FormatError message ("" when nothing or something else threw).
std::string format_error(const std::filesystem::path& p) {
  try {
    read_splats(p);
  } catch (const FormatError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG EXCEPTION: ") + e.what();
  }
  return "NO EXCEPTION";
}

std::string with_count(std::string file, const std::string& from, const std::string& to) {
  const size_t at = file.find(from);
  EXPECT_NE(at, std::string::npos);
  return file.replace(at, from.size(), to);
}

class SplatErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    write_splats_ply(dir / "good.ply", test::make_cloud(10, 1, false));
    write_splats_ply(dir / "good_ascii.ply", test::make_cloud(10, 1, false),
                     {.encoding = PlyEncoding::kAscii});
    good = test::read_all(dir / "good.ply");
    good_ascii = test::read_all(dir / "good_ascii.ply");
  }
  TempDir dir;
  std::string good, good_ascii;
};

TEST_F(SplatErrors, TruncatedBinaryNamesExpectedAndAvailableSizes) {
  test::write_all(dir / "t.ply", good.substr(0, good.size() - 100));
  const std::string m = format_error(dir / "t.ply");
  EXPECT_NE(m.find("t.ply"), std::string::npos) << m;
  const size_t body = 10 * 23 * 4;
  EXPECT_NE(m.find(std::to_string(body) + " bytes"), std::string::npos) << m;
  EXPECT_NE(m.find(std::to_string(body - 100) + " bytes follow"), std::string::npos) << m;
}

TEST_F(SplatErrors, TruncatedAsciiNamesTheRow) {
  const size_t cut = good_ascii.rfind('\n', good_ascii.size() - 2);  // drop the last row
  test::write_all(dir / "t.ply", good_ascii.substr(0, cut + 1));
  const std::string m = format_error(dir / "t.ply");
  EXPECT_NE(m.find("row 9"), std::string::npos) << m;
}

TEST_F(SplatErrors, HeaderThatLiesAboutTheCount) {
  test::write_all(dir / "l.ply", with_count(good, "element vertex 10\n", "element vertex 11\n"));
  const std::string m = format_error(dir / "l.ply");
  EXPECT_NE(m.find("11"), std::string::npos) << m;
  EXPECT_NE(m.find(std::to_string(11 * 92)), std::string::npos) << m;
  EXPECT_NE(m.find(std::to_string(10 * 92)), std::string::npos) << m;
}

TEST_F(SplatErrors, AbsurdCountsFailBeforeAllocating) {
  const std::string huge = "element vertex 1000000000000000\n";
  test::write_all(dir / "b.ply", with_count(good, "element vertex 10\n", huge));
  EXPECT_NE(format_error(dir / "b.ply").find("1000000000000000"), std::string::npos);
  test::write_all(dir / "a.ply", with_count(good_ascii, "element vertex 10\n", huge));
  EXPECT_NE(format_error(dir / "a.ply").find("1000000000000000"), std::string::npos);
  test::write_all(dir / "o.ply",
                  with_count(good, "element vertex 10\n", "element vertex 99999999999999999999999\n"));
  EXPECT_NE(format_error(dir / "o.ply").find("invalid count"), std::string::npos);
}

TEST_F(SplatErrors, UnknownFormatsAndEmptyFiles) {
  std::mt19937 rng(7);
  std::string junk(4096, '\0');
  for (auto& ch : junk) ch = static_cast<char>(rng() & 0xff);
  junk[0] = 'X';  // not gzip, not "ply", not "NGSP"
  for (const char* name : {"r.ply", "r.bin", "r.spz"}) {
    test::write_all(dir / name, junk);
    EXPECT_NE(format_error(dir / name).find("unknown format"), std::string::npos) << name;
    EXPECT_THROW(detect_splat_format(dir / name), FormatError);
  }
  test::write_all(dir / "e.ply", "");
  EXPECT_NE(format_error(dir / "e.ply").find("empty"), std::string::npos);
  EXPECT_THROW(read_splats(dir / "missing.ply"), IoError);
  test::write_all(dir / "h.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1\n");
  EXPECT_NE(format_error(dir / "h.ply").find("end_header"), std::string::npos);
}

// Bad values are no format error: their splats are dropped (or repaired) with a warning naming the row
// (all kinds: test_splat_bad_values.cpp), or kept as stored on request.
TEST_F(SplatErrors, NonFinitePositionsNameTheRow) {
  SplatCloud c = test::make_cloud(10, 0, false);
  c.positions(3, 1) = std::numeric_limits<float>::quiet_NaN();
  write_splats_ply(dir / "n.ply", c);
  SplatReadInfo info;
  EXPECT_EQ(read_splats(dir / "n.ply", &info).size(), 9u);
  ASSERT_EQ(info.warnings.size(), 1u);
  EXPECT_NE(info.warnings[0].find("splat 3"), std::string::npos);
  c.positions(3, 1) = 0.f;
  c.positions(7, 2) = std::numeric_limits<float>::infinity();
  write_splats_ply(dir / "i.ply", c, {.encoding = PlyEncoding::kAscii});
  EXPECT_EQ(read_splats(dir / "i.ply", &info).size(), 9u);
  ASSERT_EQ(info.warnings.size(), 1u);
  EXPECT_NE(info.warnings[0].find("splat 7"), std::string::npos);
  // Kept as stored on request, bit-exactly.
  c.positions(7, 2) = 0.f;
  c.opacity_logits[2] = std::numeric_limits<float>::quiet_NaN();
  write_splats_ply(dir / "o.ply", c);
  EXPECT_TRUE(std::isnan(read_splats(dir / "o.ply", nullptr, {.keep_invalid = true}).opacity_logits[2]));
}

TEST_F(SplatErrors, MissingPropertiesAndBadTypes) {
  test::write_all(dir / "x.ply", with_count(good_ascii, "property float x\n", "property float q\n"));
  EXPECT_NE(format_error(dir / "x.ply").find("(x)"), std::string::npos);
  test::write_all(dir / "r.ply", with_count(good_ascii, "property float rot_2\n", "property float rot_9\n"));
  EXPECT_NE(format_error(dir / "r.ply").find("rot_2"), std::string::npos);
  test::write_all(dir / "t.ply", with_count(good, "property float y\n", "property float16 y\n"));
  const std::string m = format_error(dir / "t.ply");
  EXPECT_NE(m.find("float16"), std::string::npos) << m;
  EXPECT_NE(m.find("'y'"), std::string::npos) << m;
  test::write_all(dir / "f.ply",
                  with_count(good_ascii, "property float f_rest_8\n", "property float f_rest_9\n"));
  EXPECT_NE(format_error(dir / "f.ply").find("f_rest"), std::string::npos);
  test::write_all(dir / "c.ply",
                  with_count(good_ascii, "property float f_rest_8\n", "property float other\n"));
  EXPECT_NE(format_error(dir / "c.ply").find("8 f_rest"), std::string::npos);
  test::write_all(dir / "v.ply",
                  with_count(good_ascii, "property float z\n", "property float z\nproperty float z\n"));
  EXPECT_NE(format_error(dir / "v.ply").find("twice"), std::string::npos);
  // A non-numeric value in an ASCII body names the property and row.
  std::string bad = good_ascii;
  const size_t body = bad.find("end_header\n") + 11;
  bad.replace(body, bad.find(' ', body) - body, "abc");
  test::write_all(dir / "a.ply", bad);
  const std::string ma = format_error(dir / "a.ply");
  EXPECT_NE(ma.find("'abc'"), std::string::npos) << ma;
  EXPECT_NE(ma.find("'x'"), std::string::npos) << ma;
}

TEST_F(SplatErrors, MeshPlyIsNotASplatFile) {
  test::write_all(dir / "m.ply",
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nproperty uchar red\nelement face 1\n"
                  "property list uchar int vertex_indices\nend_header\n"
                  "0 0 0 1\n1 0 0 2\n0 1 0 3\n3 0 1 2\n");
  const std::string m = format_error(dir / "m.ply");
  EXPECT_NE(m.find("not a Gaussian-splat file"), std::string::npos) << m;
  EXPECT_NE(m.find("'face'"), std::string::npos) << m;
}

TEST_F(SplatErrors, DotSplatSizeMustBeAMultipleOf32) {
  test::write_all(dir / "s.splat", std::string(32 * 3 + 5, '\x01'));
  const std::string m = format_error(dir / "s.splat");
  EXPECT_NE(m.find("101"), std::string::npos) << m;
  EXPECT_NE(m.find("multiple of 32"), std::string::npos) << m;
}

TEST_F(SplatErrors, WritingAnInconsistentCloudIsAnInputError) {
  SplatCloud c = test::make_cloud(5, 2, false);
  c.sh_rest.resize(5, 7);
  EXPECT_THROW(write_splats_ply(dir / "w.ply", c), InputError);
  SplatCloud d = test::make_cloud(5, 0, false);
  d.extras.push_back({"e", "float", std::vector<uint8_t>(3)});
  EXPECT_THROW(write_splats_ply(dir / "w.ply", d), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "w.ply"));
}

}  // namespace
}  // namespace anamorph
