// glTF splats (KHR_gaussian_splatting, src/io/splat_gltf.cpp): our round trip bit for bit, splat-transform's
// .glb of the same clouds read like their PLY, mixed mesh + splat files, the Khronos validator, and bad
// input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "../gltf/gltf_check.h"
#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

using nlohmann::json;
using test::TempDir;

// The Khronos validator on `file`, with exactly the issues it raises for not knowing the extension left
// out: MESH_PRIMITIVE_INVALID_ATTRIBUTE on an attribute named KHR_gaussian_splatting:* (it raises the
// same on splat-transform's own .glb). Every other error still fails.
void expect_valid_but_extension_names(const std::filesystem::path& file) {
  gltf_check::Validation v = gltf_check::validate(file);
  if (!v.ran) {
    if (gltf_check::require_all()) FAIL() << "glTF validator unavailable: " << v.output;
    GTEST_SKIP() << "glTF validator unavailable: " << v.output;
  }
  std::istringstream lines(v.output);
  std::string line;
  int errors = 0, filtered = 0;
  while (std::getline(lines, line)) {
    if (line.find(": error: ") == std::string::npos) continue;
    if (line.find("error: MESH_PRIMITIVE_INVALID_ATTRIBUTE: ") != std::string::npos &&
        line.find("/attributes/KHR_gaussian_splatting:") != std::string::npos) {
      ++filtered;
      continue;
    }
    ++errors;
    ADD_FAILURE() << line;
  }
  EXPECT_EQ(errors, 0) << v.output;
  EXPECT_GE(filtered, 4) << "the validator no longer flags the extension's names? " << v.output;
  std::printf("%s", v.output.c_str());
}

SplatCloud read_exact(const std::filesystem::path& p, SplatReadInfo* info = nullptr) {
  return read_splats(p, info, {.keep_invalid = true});
}

TEST(SplatGltf, RoundTripIsBitExact) {
  TempDir dir;
  for (int degree = 0; degree <= 3; ++degree) {
    SplatCloud c = test::make_cloud(257, degree, degree % 2 == 1, 10 + static_cast<unsigned>(degree));
    // Values where exp/log and sigmoid/logit lose bits in float, so that the exact copies matter.
    c.opacity_logits[0] = 25.f;
    c.opacity_logits[1] = -30.f;
    c.log_scales(2, 0) = 1e-7f;
    for (const char* ext : {".glb", ".gltf"}) {
      const auto path = dir / ("c" + std::to_string(degree) + ext);
      write_splats_gltf(path, c);
      SplatReadInfo info;
      const SplatCloud back = read_exact(path, &info);
      EXPECT_EQ(info.format, SplatFormat::kGltf);
      EXPECT_TRUE(info.warnings.empty());
      SCOPED_TRACE(path.string());
      test::expect_same_cloud(c, back);
      // And through the model dispatch (load_model / save_model), as convert and bake go.
      const Model m = load_model(path, {.keep_invalid = true});
      test::expect_same_cloud(c, m.splats);
      EXPECT_TRUE(m.meshes.empty());
      const auto again = dir / (std::string("again") + ext);
      save_model(again, m);
      EXPECT_EQ(test::read_all(again), test::read_all(path));
    }
  }
}

TEST(SplatGltf, GlbUnderAnotherNameIsFoundByItsContent) {
  TempDir dir;
  const SplatCloud c = test::make_cloud(20, 1, false, 2);
  write_splats_gltf(dir / "s.glb", c);
  std::filesystem::rename(dir / "s.glb", dir / "s.bin");
  test::expect_same_cloud(c, load_model(dir / "s.bin", {.keep_invalid = true}).splats);
}

TEST(SplatGltf, PlyThroughGlbIsByteIdentical) {
  const auto src = test::shared_splats() / "donut_fused.ply";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  TempDir dir;
  save_model(dir / "d.glb", load_model(src, {.keep_invalid = true}));
  save_model(dir / "d.ply", load_model(dir / "d.glb", {.keep_invalid = true}));
  EXPECT_EQ(test::read_all(dir / "d.ply"), test::read_all(src));
}

// ---- splat-transform's .glb ---------------------------------------------------------------------

// node and the pinned splat-transform in web/node_modules: converts `in` to `out`; false with `why`
// when either is missing.
bool splat_transform(const std::filesystem::path& in, const std::filesystem::path& out, std::string* why) {
  const std::string node = ANAMORPH_NODE;
  const char* env_web = std::getenv("ANAMORPH_WEB_DIR");
  const std::string web = env_web && *env_web ? env_web : std::string(ANAMORPH_SOURCE_DIR) + "/web";
  const std::string cli = web + "/node_modules/@playcanvas/splat-transform/bin/cli.mjs";
  if (node.empty()) {
    *why = "node is not installed (scripts/packages-test.txt: nodejs)";
    return false;
  }
  if (!std::filesystem::exists(cli)) {
    *why = cli + " is absent (run `npm ci` in web/)";
    return false;
  }
  const std::string cmd = "'" + node + "' '" + cli + "' -w '" + in.string() + "' '" + out.string() + "' 2>&1";
  gltf_check::Validation r = gltf_check::run_command(cmd);
  if (!r.ok) ADD_FAILURE() << cmd << "\n" << r.output;
  return true;
}

// What we read from splat-transform's .glb against what we read from the PLY it converted.
void expect_same_splats(const SplatCloud& ply, const SplatCloud& glb) {
  ASSERT_EQ(ply.size(), glb.size());
  ASSERT_EQ(ply.sh_degree, glb.sh_degree);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(ply.size()); ++i) {
    const auto s = static_cast<size_t>(i);
    // splat-transform turns with a quaternion whose w is cos(90°) ≈ 6e-17, not 0: tiny differences.
    ASSERT_LE((ply.positions.row(i) - glb.positions.row(i)).cwiseAbs().maxCoeff(), 1e-6f) << "splat " << i;
    ASSERT_LE((ply.scale(s) - glb.scale(s)).cwiseAbs().maxCoeff(), 1e-6f * ply.scale(s).maxCoeff() + 1e-12f)
        << "splat " << i;
    const Eigen::Quaternionf a = ply.unit_rotation(s), b = glb.unit_rotation(s);
    ASSERT_GE(std::abs(a.dot(b)), 1.f - 1e-6f) << "splat " << i << " (rotations compared up to sign)";
    ASSERT_LE((ply.sh_dc.row(i) - glb.sh_dc.row(i)).cwiseAbs().maxCoeff(), 1e-6f) << "splat " << i;
    ASSERT_NEAR(ply.opacity(s), glb.opacity(s), 1e-6f) << "splat " << i;
    if (ply.sh_rest.cols() > 0) {
      ASSERT_LE((ply.sh_rest.row(i) - glb.sh_rest.row(i)).cwiseAbs().maxCoeff(), 1e-5f) << "splat " << i;
    }
  }
}

#define REQUIRE_SPLAT_TRANSFORM(in, out)                                    \
  do {                                                                      \
    std::string why_;                                                       \
    if (!splat_transform((in), (out), &why_)) {                             \
      if (gltf_check::require_all()) FAIL() << "splat-transform: " << why_; \
      GTEST_SKIP() << "splat-transform unavailable: " << why_;              \
    }                                                                       \
  } while (0)

TEST(SplatGltf, ReadsSplatTransformGlbOfAGeneratedCloud) {
  TempDir dir;
  for (int degree : {0, 1, 3}) {
    SCOPED_TRACE("SH degree " + std::to_string(degree));
    const SplatCloud c = test::make_cloud(500, degree, false, 40 + static_cast<unsigned>(degree));
    const auto ply = dir / "g.ply", glb = dir / "g.glb";
    write_splats_ply(ply, c);
    REQUIRE_SPLAT_TRANSFORM(ply, glb);
    SplatReadInfo info;
    const SplatCloud from_glb = read_exact(glb, &info);
    EXPECT_EQ(info.format, SplatFormat::kGltf);
    expect_same_splats(read_exact(ply), from_glb);
  }
}

TEST(SplatGltf, ReadsSplatTransformGlbOfTheCapture) {
  const auto src = test::shared_splats() / "donut_fused.ply";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "shared data absent: " << src;
  TempDir dir;
  REQUIRE_SPLAT_TRANSFORM(src, dir / "donut.glb");
  expect_same_splats(read_exact(src), load_model(dir / "donut.glb", {.keep_invalid = true}).splats);
}

TEST(SplatGltf, KhronosValidatorFindsNoOtherErrors) {
  TempDir dir;
  write_splats_gltf(dir / "s.glb", test::make_cloud(100, 3, true, 7));
  expect_valid_but_extension_names(dir / "s.glb");
  write_splats_gltf(dir / "s.gltf", test::make_cloud(100, 1, false, 8));
  expect_valid_but_extension_names(dir / "s.gltf");
}

// Extra per-splat PLY properties of every PLY type (both spellings) go through glTF as
// _ANAMORPH_EXTRA_<name> accessors and come back in order and type; PLY → .glb → PLY is byte-identical;
// the validator still has nothing to say but the extension's names.
TEST(SplatGltf, ExtraPropertiesSurviveInOrderAndType) {
  TempDir dir;
  SplatCloud c = test::make_cloud(301, 2, false, 21);
  const std::vector<std::pair<std::string, size_t>> types = {
      {"uchar", 1}, {"char", 1},  {"ushort", 2},  {"int16", 2},  {"int", 4},
      {"uint", 4},  {"float", 4}, {"float32", 4}, {"double", 8}, {"uint8", 1}};
  std::mt19937 rng(5);
  for (size_t t = 0; t < types.size(); ++t) {
    ExtraProperty e{"z_label_" + std::to_string(types.size() - t), types[t].first, {}};
    e.bytes.resize(types[t].second * c.size());
    for (auto& b : e.bytes) b = static_cast<uint8_t>(rng());
    if (types[t].first == "float")  // finite values: stored as glTF floats
      for (size_t i = 0; i < c.size(); ++i) {
        const float f = std::uniform_real_distribution<float>(-1e6f, 1e6f)(rng);
        std::memcpy(e.bytes.data() + 4 * i, &f, 4);
      }
    // A NaN payload and a signed minimum: kept as bits, not as values.
    if (types[t].first == "float32") std::memcpy(e.bytes.data(), "\x01\x00\xc0\x7f", 4);
    if (types[t].first == "int") std::memcpy(e.bytes.data(), "\x00\x00\x00\x80", 4);
    c.extras.push_back(std::move(e));
  }
  write_splats_ply(dir / "src.ply", c);
  const Model m = load_model(dir / "src.ply", {.keep_invalid = true});
  ASSERT_EQ(m.splats.extras.size(), types.size());
  for (const char* ext : {".glb", ".gltf"}) {
    SCOPED_TRACE(ext);
    const auto gl = dir / (std::string("x") + ext);
    save_model(gl, m);
    SplatReadInfo info;
    const SplatCloud back = read_exact(gl, &info);
    EXPECT_TRUE(info.warnings.empty());
    test::expect_same_cloud(c, back);  // extras: names, types and bytes, in order
    save_model(dir / "back.ply", load_model(gl, {.keep_invalid = true}));
    EXPECT_EQ(test::read_all(dir / "back.ply"), test::read_all(dir / "src.ply"));
    // The accessors: component types by PLY type (32-bit integers, doubles and floats with a NaN as
    // 16-bit words: glTF mesh attributes have no 32-bit integer or double, the validator no NaN), 1- and
    // 2-byte values on 4-byte strides.
    const std::string bytes = test::read_all(gl);
    uint32_t json_length = 0;
    if (std::string(ext) == ".glb") std::memcpy(&json_length, bytes.data() + 12, 4);
    const json doc =
        std::string(ext) == ".glb" ? json::parse(bytes.substr(20, json_length)) : json::parse(bytes);
    const json& attrs = doc["meshes"][0]["primitives"][0]["attributes"];
    const std::map<std::string, std::pair<int, std::string>> want = {
        {"uchar", {5121, "SCALAR"}}, {"char", {5120, "SCALAR"}},  {"ushort", {5123, "SCALAR"}},
        {"int16", {5122, "SCALAR"}}, {"int", {5123, "VEC2"}},     {"uint", {5123, "VEC2"}},
        {"float", {5126, "SCALAR"}}, {"float32", {5123, "VEC2"}}, {"double", {5123, "VEC4"}},
        {"uint8", {5121, "SCALAR"}}};
    int64_t last = -1;
    for (const ExtraProperty& e : c.extras) {
      ASSERT_TRUE(attrs.contains("_ANAMORPH_EXTRA_" + e.name)) << e.name;
      const int64_t index = attrs["_ANAMORPH_EXTRA_" + e.name].get<int64_t>();
      EXPECT_GT(index, last) << "accessors out of the properties' order";
      last = index;
      const json& a = doc["accessors"][static_cast<size_t>(index)];
      EXPECT_EQ(a["componentType"].get<int>(), want.at(e.type).first) << e.type;
      EXPECT_EQ(a["type"].get<std::string>(), want.at(e.type).second) << e.type;
      EXPECT_EQ(a["extras"]["anamorph_ply_type"].get<std::string>(), e.type);
      const json& v = doc["bufferViews"][a["bufferView"].get<size_t>()];
      const size_t stride = v.contains("byteStride") ? v["byteStride"].get<size_t>() : 4;
      EXPECT_EQ(stride % 4, 0u) << e.type;
    }
  }
  expect_valid_but_extension_names(dir / "x.glb");
}

// ---- meshes and splats in one file ----------------------------------------------------------------

TriMesh box() {
  TriMesh m;
  m.name = "box";
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.vertices.row(i) << (i & 1 ? 0.5f : -0.5f) + 2.f, (i & 2 ? 0.5f : -0.5f) - 1.f, (i & 4 ? 0.5f : -0.5f);
  m.faces.resize(12, 3);
  m.faces << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3,
      5, 3, 7, 5;
  return m;
}

TEST(SplatGltf, MeshesAndSplatsShareOneFile) {
  TempDir dir;
  Model model;
  model.splats = test::make_cloud(64, 2, false, 3);
  model.meshes.push_back(box());
  for (const char* ext : {".glb", ".gltf"}) {
    SCOPED_TRACE(ext);
    const auto path = dir / (std::string("both") + ext);
    save_model(path, model);
    ModelReadInfo info;
    const Model back = load_model(path, {.keep_invalid = true}, &info);
    EXPECT_TRUE(info.splats);
    EXPECT_EQ(info.splat_format, SplatFormat::kGltf);
    test::expect_same_cloud(model.splats, back.splats);
    ASSERT_EQ(back.meshes.size(), 1u);
    EXPECT_EQ(back.meshes[0].faces.rows(), 12);
    ASSERT_EQ(back.meshes[0].vertices.rows(), 8);
    // Same places: every vertex of the box comes back (the mesh reader may reorder them).
    for (int i = 0; i < 8; ++i) {
      float best = 1e9f;
      for (int j = 0; j < 8; ++j)
        best = std::min(best, (back.meshes[0].vertices.row(j) - model.meshes[0].vertices.row(i)).norm());
      EXPECT_LT(best, 1e-6f) << "vertex " << i;
    }
    // The splats' file frame is the meshes' too: in the file, the box sits at x < 0 (turned with them).
    const gltf_check::Glb g = std::string(ext) == ".glb"
                                  ? gltf_check::read_glb(path)
                                  : gltf_check::Glb{json::parse(test::read_all(path)), {}};
    bool splat_prim = false, mesh_prim = false;
    for (const json& m : g.doc["meshes"])
      for (const json& p : m["primitives"]) {
        const bool s = p.contains("extensions") && p["extensions"].contains("KHR_gaussian_splatting");
        (s ? splat_prim : mesh_prim) = true;
        if (!s) {
          EXPECT_LT(g.doc["accessors"][p["attributes"]["POSITION"].get<int>()]["max"][0].get<double>(), 0.0);
        }
      }
    EXPECT_TRUE(splat_prim && mesh_prim);
    expect_valid_but_extension_names(path);
  }
}

TEST(SplatGltf, OtherFormatsStillHoldOneKind) {
  TempDir dir;
  Model model;
  model.splats = test::make_cloud(8, 0, false, 3);
  model.meshes.push_back(box());
  try {
    save_model(dir / "both.ply", model);
    FAIL() << "a PLY with both";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(".glb/.gltf"), std::string::npos) << e.what();
  }
  // A mesh-only glTF is still the mesh reader's.
  Model mesh;
  mesh.meshes.push_back(box());
  save_model(dir / "m.glb", mesh);
  ModelReadInfo info;
  const Model back = load_model(dir / "m.glb", {}, &info);
  EXPECT_FALSE(info.splats);
  EXPECT_FALSE(back.has_splats());
  EXPECT_EQ(back.meshes.size(), 1u);
  EXPECT_THROW(read_splats(dir / "m.glb"), FormatError);
}

// ---- bad input ------------------------------------------------------------------------------------

std::string glb_bytes(const json& doc, const std::string& bin) {
  std::string text = doc.dump();
  while (text.size() % 4) text.push_back(' ');
  std::string b = bin;
  while (b.size() % 4) b.push_back('\0');
  std::string out;
  test::put_le<uint32_t>(out, 0x46546C67);
  test::put_le<uint32_t>(out, 2);
  test::put_le<uint32_t>(out, static_cast<uint32_t>(28 + text.size() + b.size()));
  test::put_le<uint32_t>(out, static_cast<uint32_t>(text.size()));
  test::put_le<uint32_t>(out, 0x4E4F534A);
  out += text;
  test::put_le<uint32_t>(out, static_cast<uint32_t>(b.size()));
  test::put_le<uint32_t>(out, 0x004E4942);
  out += b;
  return out;
}

TEST(SplatGltf, BadInputNamesTheFileAndTheItem) {
  TempDir dir;
  const auto good = dir / "good.glb";
  write_splats_gltf(good, test::make_cloud(10, 1, false, 5));
  const gltf_check::Glb g = gltf_check::read_glb(good);
  const json& attrs = g.doc["meshes"][0]["primitives"][0]["attributes"];
  const int scale = attrs["KHR_gaussian_splatting:SCALE"].get<int>();
  const int pos = attrs["POSITION"].get<int>();
  struct Case {
    const char* name;
    std::function<void(json&, std::string&)> edit;
    const char* expect;  // in the message
  };
  const std::vector<Case> cases = {
      {"no rotation",
       [](json& d, std::string&) {
         d["meshes"][0]["primitives"][0]["attributes"].erase("KHR_gaussian_splatting:ROTATION");
       },
       "KHR_gaussian_splatting:ROTATION"},
      {"scale as ints", [&](json& d, std::string&) { d["accessors"][scale]["componentType"] = 5125; },
       "KHR_gaussian_splatting:SCALE"},
      {"scale not normalized", [&](json& d, std::string&) { d["accessors"][scale]["componentType"] = 5121; },
       "not normalized"},
      {"count differs", [&](json& d, std::string&) { d["accessors"][scale]["count"] = 9; },
       "POSITION has 10"},
      {"wrong type", [&](json& d, std::string&) { d["accessors"][scale]["type"] = "VEC4"; },
       "not of type VEC3"},
      {"past the view",
       [&](json& d, std::string&) {
         d["bufferViews"][d["accessors"][scale]["bufferView"].get<int>()]["byteLength"] = 100;
       },
       "needs 120 bytes"},
      {"view past the buffer",
       [&](json& d, std::string&) {
         d["bufferViews"][d["accessors"][scale]["bufferView"].get<int>()]["byteOffset"] = 1 << 30;
       },
       "runs past the end of its buffer"},
      {"NaN position",
       [&](json& d, std::string& bin) {
         const size_t off =
             d["bufferViews"][d["accessors"][pos]["bufferView"].get<int>()]["byteOffset"].get<size_t>();
         const float nan = std::nanf("");
         std::memcpy(&bin[off + 4 * 7], &nan, 4);
       },
       "POSITION (accessors[0]): component 1 of splat 2 is not finite"},
      {"not points", [](json& d, std::string&) { d["meshes"][0]["primitives"][0]["mode"] = 4; },
       "not POINTS"},
      {"sparse", [&](json& d, std::string&) { d["accessors"][scale]["sparse"] = json::object(); }, "sparse"},
      {"half an SH degree",
       [](json& d, std::string&) {
         d["meshes"][0]["primitives"][0]["attributes"].erase("KHR_gaussian_splatting:SH_DEGREE_1_COEF_2");
       },
       "2 of the 3 SH degree 1"},
      {"moved node",
       [](json& d, std::string&) {
         d["nodes"][0]["translation"] = {1, 0, 0};
       },
       "nodes[0] moves"},
      {"missing accessor",
       [](json& d, std::string&) {
         d["meshes"][0]["primitives"][0]["attributes"]["KHR_gaussian_splatting:OPACITY"] = 99;
       },
       "accessors[99], which does not exist"},
      {"no extension", [](json& d, std::string&) { d["meshes"][0]["primitives"][0].erase("extensions"); },
       "no primitive has the KHR_gaussian_splatting"},
  };
  for (const Case& c : cases) {
    json doc = g.doc;
    std::string bin = g.bin;
    c.edit(doc, bin);
    const auto path = dir / "bad.glb";
    test::write_all(path, glb_bytes(doc, bin));
    try {
      (void)read_splats(path);
      ADD_FAILURE() << c.name << ": no error";
    } catch (const FormatError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.string()), std::string::npos) << c.name << ": " << what;
      EXPECT_NE(what.find(c.expect), std::string::npos) << c.name << ": " << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << c.name << ": " << what;
    }
  }
  // Truncated containers.
  const std::string bytes = test::read_all(good);
  for (size_t cut : {size_t{3}, size_t{16}, size_t{40}, bytes.size() - 8}) {
    test::write_all(dir / "cut.glb", bytes.substr(0, cut));
    EXPECT_THROW(read_splats(dir / "cut.glb"), FormatError) << "cut at " << cut;
  }
  test::write_all(dir / "j.gltf", "{\"meshes\": [");
  EXPECT_THROW(read_splats(dir / "j.gltf"), FormatError);
}

TEST(SplatGltf, WritesNothingForABadCloud) {
  TempDir dir;
  SplatCloud c = test::make_cloud(4, 0, false, 1);
  c.positions(1, 1) = std::nanf("");
  EXPECT_THROW(write_splats_gltf(dir / "n.glb", c), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "n.glb"));
  EXPECT_EQ(
      std::distance(std::filesystem::directory_iterator(dir / ""), std::filesystem::directory_iterator()), 0);
}

}  // namespace
}  // namespace anamorph
