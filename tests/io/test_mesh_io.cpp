// Reading meshes: the real files in shared/data/meshes, glTF node transforms, and bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "test_expect.h"

namespace fs = std::filesystem;
using namespace anamorph;
using anamorph::test::contains;
using anamorph::test::message_of;

namespace {

const fs::path kMeshes = fs::path(ANAMORPH_SHARED_DATA) / "meshes";

#define SKIP_WITHOUT_MESHES() \
  if (!fs::is_directory(kMeshes)) GTEST_SKIP() << "shared test data absent: " << kMeshes

class MeshRead : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("anamorph_mesh_read_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return dir_ / name;
  }
  fs::path dir_;
};

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out += t[(v >> (6 * k)) & 63];
  }
  if (i + 1 == in.size()) {
    const unsigned v = uint8_t(in[i]) << 16;
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const unsigned v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

// The first "v x y z" line of an OBJ / first vertex line of an OFF, parsed independently of assimp.
Eigen::Vector3f first_off_vertex(const fs::path& p) {
  std::ifstream in(p);
  std::string magic;
  long nv, nf, ne;
  in >> magic >> nv >> nf >> ne;
  Eigen::Vector3f v;
  in >> v.x() >> v.y() >> v.z();
  return v;
}

bool has_vertex(const TriMesh& m, const Eigen::Vector3f& p, float tol) {
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
    if ((m.vertices.row(i).transpose() - p).norm() <= tol) return true;
  return false;
}

}  // namespace

TEST_F(MeshRead, SpotObjHasItsTrianglesAndUvs) {
  SKIP_WITHOUT_MESHES();
  const auto meshes = read_meshes(kMeshes / "spot_triangulated.obj");
  ASSERT_EQ(meshes.size(), 1u);
  const TriMesh& m = meshes[0];
  EXPECT_EQ(m.faces.rows(), 5856);
  // 2,930 positions; corners with different UVs on the texture seams are split by assimp.
  EXPECT_GE(m.vertices.rows(), 2930);
  EXPECT_LE(m.vertices.rows(), 3225 + 2930);
  ASSERT_EQ(m.uvs.rows(), m.vertices.rows());
  EXPECT_GE(m.uvs.minCoeff(), -0.06f);  // Spot's UVs reach slightly past the unit square
  EXPECT_LE(m.uvs.maxCoeff(), 1.01f);
  EXPECT_EQ(m.colors.rows(), 0);
  EXPECT_TRUE(m.base_color_texture.empty()) << "the OBJ names no MTL";
  EXPECT_TRUE(has_vertex(m, {0.348799f, -0.334989f, -0.0832331f}, 1e-6f)) << "first 'v' line of the file";
}

TEST_F(MeshRead, ObjWithMtlLoadsTheTexture) {
  SKIP_WITHOUT_MESHES();
  // Spot ships without an MTL: add one naming the texture (absolute path) in a copy.
  std::ifstream src(kMeshes / "spot_triangulated.obj");
  std::string obj((std::istreambuf_iterator<char>(src)), std::istreambuf_iterator<char>());
  write("spot.obj", "mtllib spot.mtl\nusemtl cow\n" + obj);
  write("spot.mtl", "newmtl cow\nKd 1 0.5 0.25\nmap_Kd " + (kMeshes / "spot_texture.png").string() + "\n");
  const auto meshes = read_meshes(dir_ / "spot.obj");
  ASSERT_EQ(meshes.size(), 1u);
  const TriMesh& m = meshes[0];
  EXPECT_EQ(m.faces.rows(), 5856);
  ASSERT_FALSE(m.base_color_texture.empty());
  EXPECT_EQ(m.base_color_texture.width, 1024);
  EXPECT_EQ(m.base_color_texture.height, 1024);
  EXPECT_EQ(m.base_color_texture.channels, 4);
  EXPECT_TRUE(contains(m.base_color_path, "spot_texture.png")) << m.base_color_path;
  EXPECT_NEAR(m.base_color_factor[0], 1.f, 1e-6f);
  EXPECT_NEAR(m.base_color_factor[1], 0.5f, 1e-6f);
  EXPECT_NEAR(m.base_color_factor[2], 0.25f, 1e-6f);
}

TEST_F(MeshRead, CowAndElephantOff) {
  SKIP_WITHOUT_MESHES();
  // cow.off lists 2,904 positions of which two are identical: joined, 2,903 remain.
  for (const auto& [name, nv, nf] :
       {std::tuple{"cow.off", 2903, 5804}, std::tuple{"elephant.off", 2775, 5558}}) {
    const auto meshes = read_meshes(kMeshes / name);
    ASSERT_EQ(meshes.size(), 1u) << name;
    EXPECT_EQ(meshes[0].faces.rows(), nf) << name;
    EXPECT_EQ(meshes[0].vertices.rows(), nv) << name;
    EXPECT_TRUE(has_vertex(meshes[0], first_off_vertex(kMeshes / name), 1e-6f)) << name;
  }
}

TEST_F(MeshRead, GltfNodeTransformsAreApplied) {
  // One triangle, referenced by a child node (translation 1,2,3; scale 2) of a rotated parent
  // (90° about Z): vertex (1,0,0) → scale (2,0,0) → +t (3,2,3) → rotate (−2,3,3).
  std::string buf;
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  buf.append(reinterpret_cast<const char*>(pos), sizeof(pos));
  const std::string gltf = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
  "nodes":[{"rotation":[0,0,0.70710678,0.70710678],"children":[1]},
           {"translation":[1,2,3],"scale":[2,2,2],"mesh":0}],
  "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
  "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
  "bufferViews":[{"buffer":0,"byteLength":36}],
  "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,)" +
                           base64(buf) + R"("}]})";
  const auto meshes = read_meshes(write("tri.gltf", gltf));
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].faces.rows(), 1);
  EXPECT_TRUE(has_vertex(meshes[0], {-2.f, 1.f, 3.f}, 1e-5f)) << meshes[0].vertices;  // (0,0,0)
  EXPECT_TRUE(has_vertex(meshes[0], {-2.f, 3.f, 3.f}, 1e-5f)) << meshes[0].vertices;  // (1,0,0)
  EXPECT_TRUE(has_vertex(meshes[0], {-4.f, 1.f, 3.f}, 1e-5f)) << meshes[0].vertices;  // (0,1,0)
}

// glTF's COLOR_0 and baseColorFactor are linear RGB (the glTF 2.0 spec); TriMesh colours are sRGB
// display values, as the renderer draws them: linear 0.2140 is sRGB 0.5, and alpha stays as stored.
TEST_F(MeshRead, GltfColoursAreLinearInTheFile) {
  std::string buf;
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const float lin = 0.21404114f, col[12] = {lin, 0.f, 1.f, 0.25f, lin, 0.f, 1.f, 0.25f, lin, 0.f, 1.f, 0.25f};
  buf.append(reinterpret_cast<const char*>(pos), sizeof(pos));
  buf.append(reinterpret_cast<const char*>(col), sizeof(col));
  const std::string gltf = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
  "nodes":[{"mesh":0}],
  "meshes":[{"primitives":[{"attributes":{"POSITION":0,"COLOR_0":1},"material":0}]}],
  "materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.21404114,1,0,0.5]}}],
  "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
               {"bufferView":1,"componentType":5126,"count":3,"type":"VEC4"}],
  "bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":48}],
  "buffers":[{"byteLength":84,"uri":"data:application/octet-stream;base64,)" +
                           base64(buf) + R"("}]})";
  const auto meshes = read_meshes(write("coloured.gltf", gltf));
  ASSERT_EQ(meshes.size(), 1u);
  const TriMesh& m = meshes[0];
  ASSERT_EQ(m.colors.rows(), 3);
  for (Eigen::Index v = 0; v < 3; ++v) {
    EXPECT_NEAR(m.colors(v, 0), 0.5f, 1e-5f);
    EXPECT_EQ(m.colors(v, 1), 0.f);
    EXPECT_NEAR(m.colors(v, 2), 1.f, 1e-6f);
    EXPECT_EQ(m.colors(v, 3), 0.25f);
  }
  EXPECT_NEAR(m.base_color_factor[0], 0.5f, 1e-5f);
  EXPECT_NEAR(m.base_color_factor[1], 1.f, 1e-6f);
  EXPECT_EQ(m.base_color_factor[3], 0.5f);
}

TEST_F(MeshRead, QuadsAreTriangulated) {
  const auto meshes = read_meshes(write("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"));
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].faces.rows(), 2);
  EXPECT_EQ(meshes[0].vertices.rows(), 4);
}

// A material library that is not a regular file (a directory, a device) is not opened: the mesh loads
// without its materials. assimp opened a directory, failed to read it, dropped the whole model and
// leaked the stream (the mesh fuzzer's finding, fuzz/regressions/mesh/); /dev/zero would be read.
TEST_F(MeshRead, MaterialLibraryThatIsNotAFileIsIgnored) {
  fs::create_directories(dir_ / "materials.mtl");
  for (const std::string lib : {"materials.mtl", "/dev/zero", "."}) {
    const auto meshes =
        read_meshes(write("tri.obj", "mtllib " + lib + "\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
    ASSERT_EQ(meshes.size(), 1u) << lib;
    EXPECT_EQ(meshes[0].faces.rows(), 1) << lib;
  }
}

// Content that is not what the name says never reaches another of assimp's readers: an OFF header
// announcing 4.7e24 faces in a ".gltf" ran assimp's OFF reader out of memory (the mesh fuzzer's finding).
TEST_F(MeshRead, ContentMustMatchTheName) {
  const std::string bomb = "OFF\n4 4666666666666666666666660# ";
  for (const char* name : {"bomb.gltf", "bomb.obj", "bomb.off"})
    EXPECT_THROW(read_meshes(write(name, bomb)), FormatError) << name;
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(write("x.glb", "OFF\n3 1 0\n")); }), "GLB"));
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(write("x.gltf", "v 0 0 0\n")); }), "glTF"));
}

TEST_F(MeshRead, MissingAndEmptyFiles) {
  EXPECT_TRUE(contains(message_of<IoError>([&] { read_meshes(dir_ / "nope.obj"); }), "nope.obj"));
  write("empty.obj", "");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "empty.obj"); }), "empty"));
  write("empty.off", "");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "empty.off"); }), "empty"));
}

TEST_F(MeshRead, GarbageAndTruncatedFiles) {
  write("garbage.obj", "\x01\x02 this is not an obj \xff\xfe\nrandom words\n");
  EXPECT_FALSE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "garbage.obj"); }), "NO EXCEPTION"));
  write("cut.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 ");
  const std::string cut = message_of<FormatError>([&] { read_meshes(dir_ / "cut.obj"); });
  // assimp may accept the finished face and drop the cut one, or reject the file; never a crash.
  EXPECT_TRUE(cut == "NO EXCEPTION" || !contains(cut, "WRONG TYPE")) << cut;
  write("cut.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "cut.off"); }), "truncated"));
  write("lying.off", "OFF\n2000000000 2000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "lying.off"); }), "announces"));
  write("notoff.off", "PLY\n3 1 0\n");
  EXPECT_FALSE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "notoff.off"); }), "NO EXCEPTION"));
  write("lying.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 900000000\nproperty float x\nproperty float "
        "y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n" +
            std::string(64, '\0'));
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "lying.ply"); }), "announces"));
}

TEST_F(MeshRead, PointCloudHasNoTriangles) {
  write("points.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n0 0 0\n1 0 0\n0 1 0\n");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "points.ply"); }), "no triangles"));
  write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "points.obj"); }), "no triangles"));
}

TEST_F(MeshRead, NanVertexIsAFormatError) {
  write("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string msg = message_of<FormatError>([&] { read_meshes(dir_ / "nan.obj"); });
  EXPECT_FALSE(contains(msg, "NO EXCEPTION")) << msg;
  EXPECT_FALSE(contains(msg, "WRONG TYPE")) << msg;
  write("nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n");
  const std::string msg2 = message_of<FormatError>([&] { read_meshes(dir_ / "nan.off"); });
  EXPECT_FALSE(contains(msg2, "NO EXCEPTION")) << msg2;
  EXPECT_FALSE(contains(msg2, "WRONG TYPE")) << msg2;
}

TEST_F(MeshRead, MissingTextureIsNamed) {
  write("tex.obj",
        "mtllib tex.mtl\nusemtl m\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n");
  write("tex.mtl", "newmtl m\nKd 1 1 1\nmap_Kd textures/absent_albedo.png\n");
  const std::string msg = message_of<FormatError>([&] { read_meshes(dir_ / "tex.obj"); });
  EXPECT_TRUE(contains(msg, "absent_albedo.png")) << msg;
  EXPECT_TRUE(contains(msg, "missing")) << msg;
}

TEST_F(MeshRead, CorruptTextureIsAFormatError) {
  write("tex.obj",
        "mtllib tex.mtl\nusemtl m\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n");
  write("tex.mtl", "newmtl m\nmap_Kd bad.png\n");
  write("bad.png", "not a png");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(dir_ / "tex.obj"); }), "bad.png"));
}

// Real glTF files and assimp's own bad-input corpus (Debian package assimp-testmodels; skipped when
// it is not installed).
TEST_F(MeshRead, AssimpTestModels) {
  const fs::path models = "/usr/share/assimp/models";
  if (!fs::is_directory(models / "glTF2")) GTEST_SKIP() << "assimp-testmodels not installed: " << models;
  for (const char* file :
       {"glTF2/BoxTextured-glTF/BoxTextured.gltf", "glTF2/BoxTextured-glTF-Binary/BoxTextured.glb",
        "glTF2/BoxTextured-glTF-Embedded/BoxTextured.gltf"}) {
    const auto meshes = read_meshes(models / file);
    ASSERT_EQ(meshes.size(), 1u) << file;
    EXPECT_EQ(meshes[0].faces.rows(), 12) << file;
    EXPECT_EQ(meshes[0].uvs.rows(), meshes[0].vertices.rows()) << file;
    EXPECT_FALSE(meshes[0].base_color_texture.empty()) << file << ": texture (file, GLB buffer or data URI)";
    EXPECT_EQ(meshes[0].base_color_texture.channels, 4) << file;
  }
  EXPECT_GT(read_meshes(models / "glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb").size(), 100u);
  EXPECT_TRUE(contains(
      message_of<FormatError>([&] { read_meshes(models / "glTF2/RecursiveNodes/RecursiveNodes.gltf"); }),
      "recursive"));
  EXPECT_TRUE(contains(message_of<FormatError>([&] {
                         read_meshes(models / "glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb");
                       }),
                       "not finite"));
  EXPECT_TRUE(contains(message_of<FormatError>([&] { read_meshes(models / "invalid/OutOfMemory.off"); }),
                       "announces"));
  EXPECT_TRUE(
      contains(message_of<FormatError>([&] { read_meshes(models / "glTF2/MissingBin/BoxTextured.gltf"); }),
               "BoxTextured0.bin"));
  EXPECT_TRUE(
      contains(message_of<FormatError>([&] { read_meshes(models / "PLY/points.ply"); }), "no triangles"));
}
