// PLY meshes read by our own reader: the three encodings agree, index and count types, polygons,
// colours/normals/UVs as assimp's path filled them, and every kind of bad file is a FormatError whose
// message names what is wrong (header errors: the line number and text).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "test_expect.h"
#include "test_splat_util.h"

namespace fs = std::filesystem;
using namespace anamorph;
using anamorph::test::contains;
using anamorph::test::message_of;

namespace {

enum class Enc { kAscii, kLe, kBe };

const char* enc_name(Enc e) {
  return e == Enc::kAscii ? "ascii" : e == Enc::kLe ? "binary_little_endian" : "binary_big_endian";
}

// Writes scalar values in the file's encoding.
struct Body {
  Enc enc;
  std::string s;
  template <typename T>
  void put(T v) {
    if (enc == Enc::kAscii) {
      if constexpr (sizeof(T) == 1)
        s += std::to_string(static_cast<int>(v)) + " ";
      else
        s += std::to_string(v) + " ";
    } else if (enc == Enc::kLe) {
      test::put_le(s, v);
    } else {
      test::put_be(s, v);
    }
  }
  void end_row() {
    if (enc == Enc::kAscii) s += "\n";
  }
};

// Five vertices (two of them identical, one unused by any face) with normals of length 2, RGBA
// colours, s/t UVs and an extra int between them; a quad, a triangle and a two-corner face; an edge
// element after the faces.
std::string sample(Enc enc) {
  std::string h = std::string("ply\nformat ") + enc_name(enc) +
                  " 1.0\ncomment sample\nelement vertex 5\n"
                  "property float x\nproperty float y\nproperty float z\nproperty int flags\n"
                  "property float nx\nproperty float ny\nproperty float nz\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
                  "property float s\nproperty float t\n"
                  "element face 3\nproperty list uchar int vertex_indices\n"
                  "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  Body b{enc, {}};
  const float p[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 0}, {5, 5, 5}};
  for (int i = 0; i < 5; ++i) {
    for (float c : p[i]) b.put(c);
    b.put(int32_t{100 + i});
    b.put(0.f), b.put(0.f), b.put(2.f);
    b.put(static_cast<uint8_t>(51 * i)), b.put(uint8_t{255}), b.put(uint8_t{0}),
        b.put(static_cast<uint8_t>(255 - i));
    b.put(0.25f * i), b.put(1.f - 0.25f * i);
    b.end_row();
  }
  b.put(uint8_t{4}), b.put(int32_t{0}), b.put(int32_t{1}), b.put(int32_t{2}), b.put(int32_t{3}), b.end_row();
  b.put(uint8_t{3}), b.put(int32_t{0}), b.put(int32_t{2}), b.put(int32_t{3}), b.end_row();
  b.put(uint8_t{2}), b.put(int32_t{0}), b.put(int32_t{1}), b.end_row();
  b.put(int32_t{0}), b.put(int32_t{1}), b.end_row();
  return h + b.s;
}

class MeshPly : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anamorph_mesh_ply_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& bytes) {
    test::write_all(dir_ / name, bytes);
    return dir_ / name;
  }
  std::string error(const std::string& bytes) {
    const fs::path p = write("bad.ply", bytes);
    return message_of<FormatError>([&] { read_meshes(p); });
  }
  fs::path dir_;
};

}  // namespace

TEST_F(MeshPly, EncodingsAgreeAndAttributesAreRead) {
  for (Enc enc : {Enc::kAscii, Enc::kLe, Enc::kBe}) {
    const fs::path p = write(std::string("m_") + enc_name(enc) + ".ply", sample(enc));
    ModelReadInfo info;
    const Model model = load_model(p, &info);
    ASSERT_EQ(model.meshes.size(), 1u) << enc_name(enc);
    const TriMesh& m = model.meshes[0];
    // File order kept, nothing joined or dropped (assimp would merge vertices 2 and 3 and drop 4).
    ASSERT_EQ(m.vertices.rows(), 5) << enc_name(enc);
    EXPECT_EQ(m.vertices.row(4), Eigen::RowVector3f(5, 5, 5)) << enc_name(enc);
    EXPECT_EQ(m.vertices.row(1), Eigen::RowVector3f(1, 0, 0)) << enc_name(enc);
    // Quad 0 1 2 3 fanned into (0 1 2) (0 2 3), then the triangle; the two-corner face skipped.
    ASSERT_EQ(m.faces.rows(), 3) << enc_name(enc);
    EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
    EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
    EXPECT_EQ(m.faces.row(2), Eigen::RowVector3i(0, 2, 3));
    ASSERT_EQ(m.normals.rows(), 5);
    EXPECT_EQ(m.normals.row(2), Eigen::RowVector3f(0, 0, 1)) << "normalised";
    ASSERT_EQ(m.colors.rows(), 5);
    EXPECT_NEAR(m.colors(2, 0), 102.f / 255.f, 1e-6f);
    EXPECT_EQ(m.colors(2, 1), 1.f);
    EXPECT_EQ(m.colors(2, 2), 0.f);
    EXPECT_NEAR(m.colors(3, 3), 252.f / 255.f, 1e-6f);
    ASSERT_EQ(m.uvs.rows(), 5);
    EXPECT_EQ(m.uvs.row(3), Eigen::RowVector2f(0.75f, 0.25f));
    EXPECT_EQ(info.mesh_format, "ply");
    bool skipped_edge = false, skipped_face = false;
    for (const auto& w : info.warnings) {
      skipped_edge |= contains(w, "'edge'");
      skipped_face |= contains(w, "1 faces with fewer than 3");
    }
    EXPECT_TRUE(skipped_edge && skipped_face) << enc_name(enc);
  }
}

TEST_F(MeshPly, AnyIntegerIndexAndCountTypeAndNoAlpha) {
  for (const char* count : {"uchar", "ushort", "uint", "char", "int"})
    for (const char* index : {"uchar", "short", "ushort", "int", "uint"})
      for (Enc enc : {Enc::kLe, Enc::kBe, Enc::kAscii}) {
        std::string h = std::string("ply\nformat ") + enc_name(enc) +
                        " 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
                        "property ushort red\nproperty ushort green\nproperty ushort blue\n"
                        "element face 1\nproperty list " +
                        count + " " + index + " vertex_index\nend_header\n";
        Body b{enc, {}};
        for (int i = 0; i < 3; ++i) {
          b.put(double(i)), b.put(double(i * i)), b.put(0.5);
          b.put(uint16_t{65535}), b.put(uint16_t{0}), b.put(static_cast<uint16_t>(i * 1000));
          b.end_row();
        }
        auto put_as = [&](const std::string& type, int v) {
          if (type == "uchar")
            b.put(static_cast<uint8_t>(v));
          else if (type == "char")
            b.put(static_cast<int8_t>(v));
          else if (type == "short")
            b.put(static_cast<int16_t>(v));
          else if (type == "ushort")
            b.put(static_cast<uint16_t>(v));
          else if (type == "int")
            b.put(static_cast<int32_t>(v));
          else
            b.put(static_cast<uint32_t>(v));
        };
        put_as(count, 3), put_as(index, 2), put_as(index, 0), put_as(index, 1);
        b.end_row();
        const auto meshes = read_meshes(write("t.ply", h + b.s));
        const std::string what = std::string(count) + "/" + index + "/" + enc_name(enc);
        ASSERT_EQ(meshes.size(), 1u) << what;
        EXPECT_EQ(meshes[0].faces.row(0), Eigen::RowVector3i(2, 0, 1)) << what;
        EXPECT_EQ(meshes[0].vertices.row(2), Eigen::RowVector3f(2, 4, 0.5f)) << what;
        EXPECT_NEAR(meshes[0].colors(2, 2), 2000.f / 65535.f, 1e-6f) << what;
        EXPECT_EQ(meshes[0].colors(2, 3), 1.f) << what << ": alpha 1 when absent";
      }
}

TEST_F(MeshPly, PlyContentIsReadByUsWhateverTheExtension) {
  // A PLY named .dat still goes to our reader (assimp would join the identical vertices 2 and 3).
  const auto meshes = read_meshes(write("m.dat", sample(Enc::kLe)));
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].vertices.rows(), 5);
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(write("x.stl", "solid x\n")); }), ".stl"));
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(write("y.ply", "PLY? no\n")); }), "magic"));
}

TEST_F(MeshPly, HeaderErrorsNameTheLine) {
  const std::string good = sample(Enc::kAscii);
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  std::string m = error(with("property float y\n", "property flxat y\n"));
  EXPECT_TRUE(contains(m, "header line 6") && contains(m, "'property flxat y'")) << m;
  m = error(with("property float y\n", "property float\n"));
  EXPECT_TRUE(contains(m, "header line 6") && contains(m, "malformed property")) << m;
  m = error(with("property float x\n", "property float q\n"));
  EXPECT_TRUE(contains(m, "no 'x'") && contains(m, "header line 4: 'element vertex 5'")) << m;
  m = error(with("vertex_indices", "vertex_indixes"));
  EXPECT_TRUE(contains(m, "vertex_indices") && contains(m, "header line 18")) << m;
  m = error(with("list uchar int vertex_indices", "list uchar float vertex_indices"));
  EXPECT_TRUE(contains(m, "integers") && contains(m, "header line 19")) << m;
  const std::string edge = "element edge 1\nproperty int vertex1\nproperty int vertex2\n";
  m = error(with(edge, edge + edge));
  EXPECT_TRUE(contains(m, "twice") && contains(m, "header line 23: 'element edge 1'")) << m;
  m = error(with("element edge 1\nproperty int vertex1\nproperty int vertex2\n", "element edge 1\n"));
  EXPECT_TRUE(contains(m, "no properties")) << m;
  m = error(with("property float z\n", "property float z\nproperty float z\n"));
  EXPECT_TRUE(contains(m, "twice") && contains(m, "header line 8")) << m;
  // Bytes that are not text are shown as '?', never copied raw into the message.
  m = error(with("property float y\n", std::string("property \x01\xff y\n")));
  EXPECT_TRUE(contains(m, "'property ?? y'")) << m;
}

TEST_F(MeshPly, BodyErrorsAreFormatErrors) {
  const std::string le = sample(Enc::kLe);
  const size_t body = le.find("end_header\n") + 11;
  // Truncated anywhere in the body (but the edge element, whose loss is also an error).
  for (size_t cut = body; cut < le.size(); cut += 7) {
    const std::string m = error(le.substr(0, cut));
    EXPECT_FALSE(contains(m, "NO EXCEPTION") || contains(m, "WRONG TYPE")) << cut << ": " << m;
  }
  // Index out of range and negative.
  std::string bad = le;
  const size_t face0 = body + 5 * (3 * 4 + 4 + 3 * 4 + 4 + 2 * 4);
  ASSERT_EQ(bad[face0], 4);
  int32_t big = 5, neg = -1;
  std::memcpy(&bad[face0 + 1 + 4], &big, 4);
  std::string m = error(bad);
  EXPECT_TRUE(contains(m, "vertex 5 of 5") && contains(m, "out of range")) << m;
  std::memcpy(&bad[face0 + 1 + 4], &neg, 4);
  m = error(bad);
  EXPECT_TRUE(contains(m, "vertex -1")) << m;
  // Non-numeric ASCII value names the property and row.
  std::string ascii = sample(Enc::kAscii);
  const size_t abody = ascii.find("end_header\n") + 11;
  const size_t row1 = ascii.find('\n', abody) + 1;
  ascii.replace(row1, ascii.find(' ', row1) - row1, "zz");
  m = error(ascii);
  EXPECT_TRUE(contains(m, "'zz'") && contains(m, "'x'") && contains(m, "row 1")) << m;
  // NaN position.
  std::string nan = le;
  const float q = std::nanf("");
  std::memcpy(&nan[body + 4], &q, 4);
  EXPECT_TRUE(contains(error(nan), "not finite"));
  // Trailing bytes are a warning, not an error.
  ModelReadInfo info;
  load_model(write("trail.ply", le + "xyz"), &info);
  bool trailing = false;
  for (const auto& w : info.warnings) trailing |= contains(w, "3 trailing bytes");
  EXPECT_TRUE(trailing);
}

TEST_F(MeshPly, LyingCountsAreRefusedBeforeAllocating) {
  for (Enc enc : {Enc::kLe, Enc::kAscii}) {
    std::string v = sample(enc), f = v;
    v.replace(v.find("element vertex 5"), 16, "element vertex 4000000000");
    std::string m = error(v);
    EXPECT_TRUE(contains(m, "4000000000") && contains(m, "follow")) << m;
    f.replace(f.find("element face 3"), 14, "element face 4000000000");
    m = error(f);
    EXPECT_TRUE(contains(m, "4000000000")) << m;
    std::string l = sample(enc);
    l.replace(l.find("element vertex 5"), 16, "element vertex 18446744073709551615");
    m = error(l);
    EXPECT_TRUE(contains(m, "18446744073709551615")) << m;
  }
  // A face list count beyond the file.
  std::string le = sample(Enc::kLe);
  le.replace(le.find("list uchar int"), 14, "list uint int ");
  const size_t body = le.find("end_header\n") + 11;
  const size_t face0 = body + 5 * 40;
  le.erase(face0, 1);
  const uint32_t huge = 0xfffffff0u;
  le.insert(face0, reinterpret_cast<const char*>(&huge), 4);
  const std::string m = error(le);
  EXPECT_TRUE(contains(m, "4294967280") || contains(m, "truncated")) << m;
}
