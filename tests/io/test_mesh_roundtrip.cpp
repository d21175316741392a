// Writing meshes: every format written and read back keeps triangles, positions, UVs, colours and
// textures (where the format holds them); writes are atomic and reject bad meshes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

const fs::path kMeshes = fs::path(ANAMORPH_SHARED_DATA) / "meshes";

// A unit cube with per-face UVs (24 vertices, 12 triangles, outward counter-clockwise), a colour
// per vertex and a small RGBA texture with a pattern.
TriMesh textured_cube(float shift = 0.f) {
  TriMesh m;
  m.name = "cube";
  m.vertices.resize(24, 3);
  m.uvs.resize(24, 2);
  m.colors.resize(24, 4);
  m.faces.resize(12, 3);
  const int axes[6][3] = {{0, 1, 2}, {0, 1, 2}, {1, 2, 0}, {1, 2, 0}, {2, 0, 1}, {2, 0, 1}};
  for (int f = 0; f < 6; ++f) {
    const float side = f % 2 ? -0.5f : 0.5f;
    const float quad[4][2] = {{-0.5f, -0.5f}, {0.5f, -0.5f}, {0.5f, 0.5f}, {-0.5f, 0.5f}};
    for (int k = 0; k < 4; ++k) {
      const int v = 4 * f + k;
      Eigen::Vector3f p;
      p[axes[f][0]] = quad[k][0] * (f % 2 ? -1.f : 1.f);
      p[axes[f][1]] = quad[k][1];
      p[axes[f][2]] = side;
      m.vertices.row(v) = (p + Eigen::Vector3f::Constant(shift)).transpose() * 1.7f;
      m.uvs.row(v) << (f + quad[k][0] + 0.5f) / 6.f, quad[k][1] + 0.5f;
      m.colors.row(v) << (v % 4) / 3.f, f / 5.f, 0.25f + 0.5f * (v % 2), 1.f;
    }
    m.faces.row(2 * f) << 4 * f, 4 * f + 1, 4 * f + 2;
    m.faces.row(2 * f + 1) << 4 * f, 4 * f + 2, 4 * f + 3;
  }
  m.base_color_texture = Image(16, 8, 4);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 16; ++x) {
      uint8_t* p = m.base_color_texture.pixel(x, y);
      p[0] = static_cast<uint8_t>(x * 16),
      p[1] = static_cast<uint8_t>(static_cast<int>(y * 32 + shift * 40) & 255),  // wraps, as before
          p[2] = static_cast<uint8_t>((x ^ y) * 15), p[3] = 255;
    }
  m.base_color_factor << 0.9f, 0.8f, 0.7f, 1.f;
  return m;
}

class MeshWrite : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("anamorph_mesh_write_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::set<std::string> files() const {
    std::set<std::string> s;
    for (const auto& e : fs::directory_iterator(dir_)) s.insert(e.path().filename().string());
    return s;
  }
  fs::path dir_;
};

bool close(float a, float b, float rel = 1e-6f) {
  return std::abs(a - b) <= rel * std::max(1.f, std::abs(a));
}

// Compares corner by corner (triangle f, corner j): exporters keep the triangle order; vertex
// numbering may change (vertices are joined or split again on reading).
// PLY stores colours as 8-bit (assimp truncates c·255): color_tol 1.5/255 there.
void expect_same_corners(const TriMesh& a, const TriMesh& b, bool uvs, bool colors, const std::string& what,
                         float color_tol = 1e-5f) {
  ASSERT_EQ(a.faces.rows(), b.faces.rows()) << what;
  if (uvs) {
    ASSERT_EQ(b.uvs.rows(), b.vertices.rows()) << what << ": UVs lost";
  }
  if (colors) {
    ASSERT_EQ(b.colors.rows(), b.vertices.rows()) << what << ": colours lost";
  }
  int bad_pos = 0, bad_uv = 0, bad_col = 0;
  for (Eigen::Index f = 0; f < a.faces.rows(); ++f)
    for (int j = 0; j < 3; ++j) {
      const int va = a.faces(f, j), vb = b.faces(f, j);
      for (int c = 0; c < 3; ++c) bad_pos += !close(a.vertices(va, c), b.vertices(vb, c));
      if (uvs)
        for (int c = 0; c < 2; ++c) bad_uv += !close(a.uvs(va, c), b.uvs(vb, c), 1e-5f);
      if (colors)
        for (int c = 0; c < 4; ++c) bad_col += std::abs(a.colors(va, c) - b.colors(vb, c)) > color_tol;
    }
  EXPECT_EQ(bad_pos, 0) << what << ": position coordinates that differ";
  EXPECT_EQ(bad_uv, 0) << what << ": UV coordinates that differ";
  EXPECT_EQ(bad_col, 0) << what << ": colour channels that differ";
}

}  // namespace

TEST_F(MeshWrite, EveryFormatRoundTrips) {
  const TriMesh cube = textured_cube();
  struct Case {
    const char* ext;
    bool uvs, colors, texture;
  };
  for (const Case& c :
       {Case{".obj", true, true, true}, Case{".ply", true, true, false}, Case{".off", false, false, false},
        Case{".gltf", true, true, true}, Case{".glb", true, true, true}}) {
    const fs::path p = dir_ / (std::string("cube") + c.ext);
    write_meshes(p, {cube});
    const auto back = read_meshes(p);
    ASSERT_EQ(back.size(), 1u) << c.ext;
    expect_same_corners(cube, back[0], c.uvs, c.colors, c.ext,
                        std::string(c.ext) == ".ply" ? 1.5f / 255 : 1e-5f);
    if (c.texture) {
      EXPECT_EQ(back[0].base_color_texture.width, 16) << c.ext;
      EXPECT_EQ(back[0].base_color_texture.height, 8) << c.ext;
      EXPECT_EQ(back[0].base_color_texture.data, cube.base_color_texture.data) << c.ext << ": texture pixels";
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(back[0].base_color_factor[k], cube.base_color_factor[k], 1e-5f) << c.ext;
    }
  }
  const std::set<std::string> expected = {"cube.obj", "cube.mtl",  "cube_texture.png", "cube.ply",
                                          "cube.off", "cube.gltf", "cube.bin",         "cube.glb"};
  std::set<std::string> got = files();
  got.erase("cube_texture.png");  // written by .obj and again by .gltf (same name, same content)
  std::set<std::string> want = expected;
  want.erase("cube_texture.png");
  EXPECT_EQ(got, want) << "only the files of each format, no temporaries";
}

TEST_F(MeshWrite, SeveralTexturedMeshesKeepTheirOwnTextures) {
  const std::vector<TriMesh> two = {textured_cube(0.f), textured_cube(3.f)};
  for (const char* ext : {".obj", ".glb", ".gltf"}) {
    const fs::path p = dir_ / (std::string("two") + ext);
    write_meshes(p, two);
    const auto back = read_meshes(p);
    ASSERT_EQ(back.size(), 2u) << ext;
    // Match by position (the reader's order follows the file's meshes).
    for (const TriMesh& b : back) {
      const int k = b.vertices.colwise().mean()(0) > 2.f ? 1 : 0;
      expect_same_corners(two[k], b, true, false, ext);
      EXPECT_EQ(b.base_color_texture.data, two[k].base_color_texture.data) << ext << " mesh " << k;
    }
  }
  EXPECT_TRUE(files().count("two_texture0.png") && files().count("two_texture1.png"));
}

TEST_F(MeshWrite, SpotRoundTripsThroughEveryFormat) {
  if (!fs::is_directory(kMeshes)) GTEST_SKIP() << "shared test data absent: " << kMeshes;
  const auto spot = read_meshes(kMeshes / "spot_triangulated.obj");
  ASSERT_EQ(spot.size(), 1u);
  for (const char* ext : {".obj", ".ply", ".off", ".gltf", ".glb"}) {
    const fs::path p = dir_ / (std::string("spot") + ext);
    write_meshes(p, spot);
    const auto back = read_meshes(p);
    ASSERT_EQ(back.size(), 1u) << ext;
    EXPECT_EQ(back[0].faces.rows(), 5856) << ext;
    expect_same_corners(spot[0], back[0], std::string(ext) != ".off", false, ext);
  }
}

TEST_F(MeshWrite, OverwritesAnExistingFile) {
  TriMesh cube = textured_cube();
  write_meshes(dir_ / "a.ply", {cube});
  cube.vertices *= 2.f;
  write_meshes(dir_ / "a.ply", {cube});
  EXPECT_NEAR(read_meshes(dir_ / "a.ply")[0].vertices.cwiseAbs().maxCoeff(), 1.7f, 1e-6f);
}

TEST_F(MeshWrite, BadMeshesAndPathsAreRejectedAndLeaveNothing) {
  const TriMesh cube = textured_cube();
  EXPECT_THROW(write_meshes(dir_ / "x.obj", {}), InputError);
  try {
    write_meshes(dir_ / "x.stl", {cube});
    FAIL() << "unknown extension accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(".glb"), std::string::npos) << "lists supported: " << e.what();
  }
  TriMesh bad = cube;
  bad.faces(3, 1) = 99;
  EXPECT_THROW(write_meshes(dir_ / "x.ply", {bad}), InputError);
  bad = cube;
  bad.vertices(2, 0) = std::nanf("");
  EXPECT_THROW(write_meshes(dir_ / "x.glb", {bad}), InputError);
  bad = cube;
  bad.uvs.conservativeResize(5, 2);
  EXPECT_THROW(write_meshes(dir_ / "x.obj", {bad}), InputError);
  bad = cube;
  bad.faces.resize(0, 3);
  EXPECT_THROW(write_meshes(dir_ / "x.off", {bad}), InputError);
  EXPECT_THROW(write_meshes(dir_ / "no_folder" / "x.obj", {cube}), IoError);
  EXPECT_THROW(write_meshes(dir_ / "no_folder" / "x.ply", {cube}), IoError);
  EXPECT_TRUE(files().empty()) << *files().begin();
}
