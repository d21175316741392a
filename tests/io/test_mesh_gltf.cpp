// What a .glb written by write_meshes holds, read by an independent GLB parser (the test's, not
// assimp's): the glTF 2.0 container, one triangle primitive per mesh with POSITION (with its
// min/max), NORMAL, TEXCOORD_0 and COLOR_0 equal to the mesh's values (colours and the base-colour
// factor in glTF's linear RGB: TriMesh colours are sRGB display values), the indices, an identity node
// transform, the base-colour factor and the embedded PNG texture; then read back by read_meshes with
// every attribute equal (colours within float rounding of the two conversions). This is what a
// three.js GLTFLoader sees.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/mesh_io.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace anamorph {
namespace {

const fs::path kMeshes = fs::path(ANAMORPH_SHARED_DATA) / "meshes";

// The sRGB transfer function (IEC 61966-2-1), written here independently of the library's.
float linear_of_srgb(float c) {
  return c <= 0.04045f ? c / 12.92f : static_cast<float>(std::pow((c + 0.055) / 1.055, 2.4));
}

// A UV sphere off the origin (7 rings of 13 vertices, the poles' extra vertices unreferenced):
// smooth normals, UVs from longitude/latitude, colours with alphas below 1, a texture.
TriMesh ball() {
  TriMesh m;
  m.name = "ball";
  const int n = 6;  // rings
  std::vector<Eigen::Vector3f> p;
  std::vector<Eigen::Vector2f> uv;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= 2 * n; ++j) {
      const float th = 3.14159265f * static_cast<float>(i) / n, ph = 3.14159265f * static_cast<float>(j) / n;
      p.emplace_back(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
      uv.emplace_back(static_cast<float>(j) / (2 * n), 1.f - static_cast<float>(i) / n);
    }
  const auto nv = static_cast<Eigen::Index>(p.size());
  m.vertices.resize(nv, 3);
  m.normals.resize(nv, 3);
  m.uvs.resize(nv, 2);
  m.colors.resize(nv, 4);
  for (Eigen::Index v = 0; v < nv; ++v) {
    m.normals.row(v) = p[static_cast<size_t>(v)].transpose();
    m.vertices.row(v) = (0.75f * p[static_cast<size_t>(v)] + Eigen::Vector3f(0.5f, 1.25f, -2.f)).transpose();
    m.uvs.row(v) = uv[static_cast<size_t>(v)].transpose();
    m.colors.row(v) << static_cast<float>(v % 7) / 6.f, static_cast<float>(v % 5) / 4.f, 0.3f,
        0.25f + 0.75f * static_cast<float>(v % 3) / 2.f;
  }
  std::vector<Eigen::Vector3i> f;
  const int w = 2 * n + 1;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < 2 * n; ++j) {
      const int a = i * w + j, b = a + 1, c = a + w, d = c + 1;
      if (i > 0) f.emplace_back(a, b, c);  // counter-clockwise seen from outside
      if (i < n - 1) f.emplace_back(b, d, c);
    }
  m.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t k = 0; k < f.size(); ++k) m.faces.row(static_cast<Eigen::Index>(k)) = f[k].transpose();
  m.base_color_texture = Image(8, 4, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) {
      uint8_t* px = m.base_color_texture.pixel(x, y);
      px[0] = static_cast<uint8_t>(30 * x), px[1] = static_cast<uint8_t>(60 * y), px[2] = 200, px[3] = 255;
    }
  m.base_color_factor << 0.9f, 0.6f, 0.3f, 1.f;
  return m;
}

struct Glb {  // NOLINT(bugprone-exception-escape): nlohmann::json's implicit moves, in a test helper
  json doc;
  std::string bin;
};

uint32_t u32(const std::string& s, size_t off) {
  uint32_t v;
  std::memcpy(&v, s.data() + off, 4);
  return v;
}

// The container of the GLB spec: 12-byte header, a JSON chunk, a BIN chunk.
Glb parse_glb(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string file = ss.str();
  Glb g;
  EXPECT_GE(file.size(), 20u);
  EXPECT_EQ(file.substr(0, 4), "glTF");
  EXPECT_EQ(u32(file, 4), 2u);
  EXPECT_EQ(u32(file, 8), file.size());
  const uint32_t json_len = u32(file, 12);
  EXPECT_EQ(u32(file, 16), 0x4E4F534Au);  // "JSON"
  EXPECT_EQ(json_len % 4, 0u);            // chunks are 4-byte aligned
  g.doc = json::parse(file.substr(20, json_len));
  const size_t bin_at = 20 + json_len;
  EXPECT_EQ(u32(file, bin_at + 4), 0x004E4942u);  // "BIN\0"
  g.bin = file.substr(bin_at + 8, u32(file, bin_at));
  return g;
}

// Element i of an accessor (floats, or an unsigned integer type widened) as doubles.
std::vector<double> element(const Glb& g, int accessor, size_t i) {
  const json& a = g.doc["accessors"][accessor];
  const json& view = g.doc["bufferViews"][a["bufferView"].get<int>()];
  EXPECT_EQ(view.value("buffer", 0), 0);
  const std::string type = a["type"];
  const size_t comps = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
  const int ct = a["componentType"];
  const size_t size = ct == 5126 || ct == 5125 ? 4 : ct == 5123 ? 2 : 1;
  const size_t stride = view.value("byteStride", comps * size);
  const size_t at = view.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0}) + i * stride;
  std::vector<double> out(comps);
  for (size_t c = 0; c < comps; ++c) {
    const char* q = g.bin.data() + at + c * size;
    if (ct == 5126) {
      float f;
      std::memcpy(&f, q, 4);
      out[c] = f;
    } else if (ct == 5125) {
      uint32_t u;
      std::memcpy(&u, q, 4);
      out[c] = u;
    } else if (ct == 5123) {
      uint16_t u;
      std::memcpy(&u, q, 2);
      out[c] = u;
    } else {
      out[c] = static_cast<uint8_t>(*q);
    }
  }
  return out;
}

class MeshGltf : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anamorph_mesh_gltf_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(MeshGltf, GlbHoldsPositionsNormalsUvsColoursAndTheTexture) {
  const TriMesh m = ball();
  write_meshes(dir_ / "ball.glb", {m});
  const Glb g = parse_glb(dir_ / "ball.glb");
  EXPECT_EQ(g.doc["asset"]["version"], "2.0");
  ASSERT_EQ(g.doc["meshes"].size(), 1u);
  const json& prim = g.doc["meshes"][0]["primitives"][0];
  EXPECT_EQ(prim.value("mode", 4), 4) << "triangles";
  const json& at = prim["attributes"];
  for (const char* name : {"POSITION", "NORMAL", "TEXCOORD_0", "COLOR_0"})
    ASSERT_TRUE(at.contains(name)) << name << " missing: " << at.dump();
  const int pos = at["POSITION"], nor = at["NORMAL"], tex = at["TEXCOORD_0"], col = at["COLOR_0"];
  const size_t count = g.doc["accessors"][pos]["count"];
  for (int a : {pos, nor, tex, col}) {
    EXPECT_EQ(g.doc["accessors"][a]["count"], count) << "one element per vertex";
    EXPECT_EQ(g.doc["accessors"][a]["componentType"], 5126) << "float";
  }
  EXPECT_EQ(g.doc["accessors"][pos]["type"], "VEC3");
  EXPECT_EQ(g.doc["accessors"][nor]["type"], "VEC3");
  EXPECT_EQ(g.doc["accessors"][tex]["type"], "VEC2");
  EXPECT_EQ(g.doc["accessors"][col]["type"], "VEC4") << "RGBA: alpha kept";
  // The spec requires POSITION's bounds (three.js uses them for the bounding box).
  const json& a = g.doc["accessors"][pos];
  ASSERT_TRUE(a.contains("min") && a.contains("max"));
  for (int c = 0; c < 3; ++c) {
    EXPECT_FLOAT_EQ(a["min"][c].get<float>(), m.vertices.col(c).minCoeff());
    EXPECT_FLOAT_EQ(a["max"][c].get<float>(), m.vertices.col(c).maxCoeff());
  }
  // Corner by corner (triangle f, corner j): the exporter keeps the triangles in order but may
  // renumber the vertices (assimp joins identical ones and drops unreferenced ones).
  const int idx = prim["indices"];
  ASSERT_EQ(g.doc["accessors"][idx]["count"], 3 * m.faces.rows());
  int bad = 0;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    for (int j = 0; j < 3; ++j) {
      const auto v = static_cast<size_t>(element(g, idx, static_cast<size_t>(3 * f + j))[0]);
      ASSERT_LT(v, count);
      const int r = m.faces(f, j);
      const auto p = element(g, pos, v), n = element(g, nor, v), t = element(g, tex, v),
                 c = element(g, col, v);
      // Normals are written unit length (glTF requires it; the exporter normalises).
      const Eigen::Vector3f unit = m.normals.row(r).normalized();
      for (int k = 0; k < 3; ++k) {
        bad += static_cast<float>(p[k]) != m.vertices(r, k);
        bad += std::abs(static_cast<float>(n[k]) - unit[k]) > 1e-6f;
      }
      // glTF's UV origin is the texture's top-left; TriMesh's v points up (OBJ): v_gltf = 1 − v.
      bad += static_cast<float>(t[0]) != m.uvs(r, 0);
      bad += std::abs(static_cast<float>(t[1]) - (1.f - m.uvs(r, 1))) > 1e-6f;
      for (int k = 0; k < 3; ++k)
        bad += std::abs(static_cast<float>(c[k]) - linear_of_srgb(m.colors(r, k))) > 1e-6f;
      bad += static_cast<float>(c[3]) != m.colors(r, 3);  // alpha is linear in both
    }
  EXPECT_EQ(bad, 0) << "attribute values that differ from the mesh's";
  // Every node on the way to the mesh has an identity transform: coordinates are the file's.
  for (const json& node : g.doc["nodes"]) {
    if (node.contains("matrix")) {
      for (int k = 0; k < 16; ++k) EXPECT_EQ(node["matrix"][k].get<double>(), k % 5 == 0 ? 1.0 : 0.0);
    }
    EXPECT_FALSE(node.contains("rotation") || node.contains("translation") || node.contains("scale"));
  }
  // Material: the base-colour factor and the texture, a PNG inside the BIN chunk.
  const json& mat = g.doc["materials"][prim["material"].get<int>()]["pbrMetallicRoughness"];
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(mat["baseColorFactor"][k].get<float>(), linear_of_srgb(m.base_color_factor[k]), 1e-6f);
  EXPECT_FLOAT_EQ(mat["baseColorFactor"][3].get<float>(), m.base_color_factor[3]);
  EXPECT_EQ(mat.value("metallicFactor", 1.0), 0.0) << "glTF's default, 1, would render as metal";
  const int texture = mat["baseColorTexture"]["index"];
  const json& image = g.doc["images"][g.doc["textures"][texture]["source"].get<int>()];
  EXPECT_EQ(image["mimeType"], "image/png");
  const json& view = g.doc["bufferViews"][image["bufferView"].get<int>()];
  const std::string png = g.bin.substr(view.value("byteOffset", size_t{0}), view["byteLength"].get<size_t>());
  const Image img = decode_image(reinterpret_cast<const uint8_t*>(png.data()), png.size(), "embedded");
  EXPECT_EQ(img.width, 8);
  EXPECT_EQ(img.data, m.base_color_texture.data);

  // And read back: every attribute per vertex as written.
  const auto back = read_meshes(dir_ / "ball.glb");
  ASSERT_EQ(back.size(), 1u);
  const TriMesh& b = back[0];
  ASSERT_EQ(b.faces.rows(), m.faces.rows());
  ASSERT_EQ(b.normals.rows(), b.vertices.rows());
  ASSERT_EQ(b.uvs.rows(), b.vertices.rows());
  ASSERT_EQ(b.colors.rows(), b.vertices.rows());
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    for (int j = 0; j < 3; ++j) {
      const int va = m.faces(f, j), vb = b.faces(f, j);
      EXPECT_EQ(b.vertices.row(vb), m.vertices.row(va)) << f;
      EXPECT_TRUE(b.normals.row(vb).isApprox(m.normals.row(va), 1e-6f)) << f;
      EXPECT_TRUE(b.uvs.row(vb).isApprox(m.uvs.row(va), 1e-6f)) << f;
      EXPECT_TRUE((b.colors.row(vb) - m.colors.row(va)).cwiseAbs().maxCoeff() <= 1e-6f) << f;
    }
  EXPECT_TRUE((b.base_color_factor - m.base_color_factor).cwiseAbs().maxCoeff() <= 1e-6f);
  EXPECT_EQ(b.base_color_texture.data, m.base_color_texture.data);
}

// A real mesh (Spot: UVs and a texture, normals computed here) keeps every attribute through .glb.
TEST_F(MeshGltf, SpotThroughGlb) {
  if (!fs::is_directory(kMeshes)) GTEST_SKIP() << "shared test data absent: " << kMeshes;
  TriMesh spot = read_meshes(kMeshes / "spot_triangulated.obj").at(0);
  spot.normals = compute_vertex_normals(spot);
  spot.colors.setConstant(spot.vertices.rows(), 4, 0.5f);
  write_meshes(dir_ / "spot.glb", {spot});
  const TriMesh b = read_meshes(dir_ / "spot.glb").at(0);
  ASSERT_EQ(b.faces.rows(), spot.faces.rows());
  ASSERT_EQ(b.normals.rows(), b.vertices.rows());
  ASSERT_EQ(b.colors.rows(), b.vertices.rows());
  int bad = 0;
  for (Eigen::Index f = 0; f < spot.faces.rows(); ++f)
    for (int j = 0; j < 3; ++j) {
      const int va = spot.faces(f, j), vb = b.faces(f, j);
      bad += b.vertices.row(vb) != spot.vertices.row(va);
      bad += !b.normals.row(vb).isApprox(spot.normals.row(va), 1e-5f);
      bad += !b.uvs.row(vb).isApprox(spot.uvs.row(va), 1e-5f);
      bad += (b.colors.row(vb) - spot.colors.row(va)).cwiseAbs().maxCoeff() > 1e-6f;
    }
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(b.base_color_texture.width, spot.base_color_texture.width);
  EXPECT_EQ(b.base_color_texture.data, spot.base_color_texture.data);
}

}  // namespace
}  // namespace anamorph
