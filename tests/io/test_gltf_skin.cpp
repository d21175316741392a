// Skinned, animated glTF (src/io/gltf_skin.cpp): files built here byte by byte (JSON + a data-URI
// buffer) with every sampler kind, both weight encodings, two skins and each bad-skin case; the demo
// character and Debian's assimp-testmodels simple_skin.gltf; round trips read → write → read bit for
// bit, and every written file through the Khronos validator.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../gltf/gltf_check.h"
#include "anamorph/anim/skinning.h"
#include "anamorph/core/error.h"
#include "anamorph/io/builtin_models.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "test_expect.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace anamorph {
namespace {

using test::contains;
using test::message_of;

fs::path work_dir() {
  const fs::path d = fs::temp_directory_path() / ("anamorph_gltf_skin_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (static_cast<uint8_t>(in[i]) << 16) | (static_cast<uint8_t>(in[i + 1]) << 8) |
                       static_cast<uint8_t>(in[i + 2]);
    for (int k = 3; k >= 0; --k) out += t[(v >> (6 * k)) & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = static_cast<uint8_t>(in[i]) << 16;
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (static_cast<uint8_t>(in[i]) << 16) | (static_cast<uint8_t>(in[i + 1]) << 8);
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

// A glTF under construction: one buffer (bytes appended, 4-aligned), bufferViews and accessors.
struct Builder {
  json doc = {{"asset", {{"version", "2.0"}}}};
  std::string bin;

  template <typename T>
  int add(const std::vector<T>& v, int ctype, const char* type, bool normalized = false) {
    while (bin.size() % 4) bin += '\0';
    const size_t off = bin.size();
    bin.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", off}, {"byteLength", v.size() * sizeof(T)}});
    const size_t comps = std::string(type) == "SCALAR" ? 1 : std::string(type) == "MAT4" ? 16 : type[3] - '0';
    json a = {{"bufferView", doc["bufferViews"].size() - 1},
              {"componentType", ctype},
              {"type", type},
              {"count", v.size() / comps}};
    if (normalized) a["normalized"] = true;
    doc["accessors"].push_back(a);
    return static_cast<int>(doc["accessors"].size() - 1);
  }
  std::string text() {
    json d = doc;
    d["buffers"] = json::array(
        {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
    return d.dump();
  }
  fs::path write(const std::string& name) {
    const fs::path p = work_dir() / name;
    std::ofstream(p, std::ios::binary) << text();
    return p;
  }
};

// What the bad-file cases change.
struct Spec {
  std::vector<float> weights = {1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0};  // three vertices
  std::vector<uint16_t> joints = {0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0};
  bool ubyte_weights = false;
  float ib_scale = 1.f;  // 0: a singular inverse bind matrix
  std::vector<float> times = {0.f, 0.5f, 1.f};
};

// Two joints: "hip" (at the origin) and "knee" one unit up; a triangle weighted to them; an
// animation with a LINEAR rotation, a STEP translation and a CUBICSPLINE scale on the knee.
Builder two_joint_file(const Spec& s = {}) {
  Builder b;
  const int pos = b.add(std::vector<float>{0.5f, 0, 0, 0, 1, 0, 0, 2, 0.25f}, 5126, "VEC3");
  const int idx = b.add(std::vector<uint16_t>{0, 1, 2}, 5123, "SCALAR");
  const int jnt = b.add(s.joints, 5123, "VEC4");
  int wgt;
  if (s.ubyte_weights) {
    std::vector<uint8_t> w8;
    for (float w : s.weights) w8.push_back(static_cast<uint8_t>(std::lround(w * 255)));
    wgt = b.add(w8, 5121, "VEC4", true);
  } else {
    wgt = b.add(s.weights, 5126, "VEC4");
  }
  std::vector<float> ib = {s.ib_scale, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0,  0, 1,
                           1,          0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1};
  const int ibm = b.add(ib, 5126, "MAT4");
  const float h = std::sqrt(0.5f);
  const int t = b.add(s.times, 5126, "SCALAR");
  const int rot = b.add(std::vector<float>{0, 0, 0, 1, 0, 0, h, h, 0, 0, 1, 0}, 5126, "VEC4");
  const int tr = b.add(std::vector<float>{0, 1, 0, 0, 1.5f, 0, 0, 1, 0}, 5126, "VEC3");
  const int t2 = b.add(std::vector<float>{0.f, 2.f}, 5126, "SCALAR");
  const int sc =
      b.add(std::vector<float>{0, 0, 0, 1, 1, 1, 0.5f, 0, 0, /**/ 0, 0, 0, 2, 1, 1, 0, 0, 0}, 5126, "VEC3");
  b.doc["nodes"] = json::array({{{"name", "skinned"}, {"mesh", 0}, {"skin", 0}},
                                {{"name", "hip"}, {"children", {2}}},
                                {{"name", "knee"}, {"translation", {0, 1, 0}}}});
  b.doc["scenes"] = json::array({{{"nodes", {0, 1}}}});
  b.doc["scene"] = 0;
  b.doc["meshes"] = json::array(
      {{{"name", "leg"},
        {"primitives",
         {{{"attributes", {{"POSITION", pos}, {"JOINTS_0", jnt}, {"WEIGHTS_0", wgt}}}, {"indices", idx}}}}}});
  b.doc["skins"] = json::array({{{"joints", {1, 2}}, {"inverseBindMatrices", ibm}}});
  b.doc["animations"] = json::array({{{"name", "bend"},
                                      {"samplers",
                                       {{{"input", t}, {"output", rot}},
                                        {{"input", t}, {"output", tr}, {"interpolation", "STEP"}},
                                        {{"input", t2}, {"output", sc}, {"interpolation", "CUBICSPLINE"}}}},
                                      {"channels",
                                       {{{"sampler", 0}, {"target", {{"node", 2}, {"path", "rotation"}}}},
                                        {{"sampler", 1}, {"target", {{"node", 2}, {"path", "translation"}}}},
                                        {{"sampler", 2}, {"target", {{"node", 2}, {"path", "scale"}}}}}}}});
  return b;
}

// Everything a character holds, compared bit for bit.
void expect_same_character(const Model& a, const Model& b) {
  const Skeleton &sa = a.character.skeleton, &sb = b.character.skeleton;
  ASSERT_EQ(sa.joints.size(), sb.joints.size());
  for (size_t j = 0; j < sa.joints.size(); ++j) {
    EXPECT_EQ(sa.joints[j].name, sb.joints[j].name);
    EXPECT_EQ(sa.joints[j].parent, sb.joints[j].parent);
    EXPECT_EQ(sa.joints[j].translation, sb.joints[j].translation) << sa.joints[j].name;
    EXPECT_EQ(sa.joints[j].rotation.coeffs(), sb.joints[j].rotation.coeffs()) << sa.joints[j].name;
    EXPECT_EQ(sa.joints[j].scale, sb.joints[j].scale) << sa.joints[j].name;
    EXPECT_EQ(sa.inverse_bind[j], sb.inverse_bind[j]) << sa.joints[j].name;
  }
  ASSERT_EQ(a.character.clips.size(), b.character.clips.size());
  for (size_t c = 0; c < a.character.clips.size(); ++c) {
    const Clip &ca = a.character.clips[c], &cb = b.character.clips[c];
    EXPECT_EQ(ca.name, cb.name);
    ASSERT_EQ(ca.channels.size(), cb.channels.size());
    for (size_t k = 0; k < ca.channels.size(); ++k) {
      EXPECT_EQ(ca.channels[k].joint, cb.channels[k].joint);
      EXPECT_EQ(ca.channels[k].path, cb.channels[k].path);
      EXPECT_EQ(ca.channels[k].interpolation, cb.channels[k].interpolation);
      EXPECT_EQ(ca.channels[k].times, cb.channels[k].times);
      EXPECT_EQ(ca.channels[k].values, cb.channels[k].values);
    }
  }
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (size_t m = 0; m < a.meshes.size(); ++m) {
    EXPECT_EQ(a.meshes[m].vertices, b.meshes[m].vertices);
    EXPECT_EQ(a.meshes[m].faces, b.meshes[m].faces);
    EXPECT_EQ(a.meshes[m].skin.joints, b.meshes[m].skin.joints);
    EXPECT_EQ(a.meshes[m].skin.weights, b.meshes[m].skin.weights);
  }
}

TEST(GltfSkin, ReadsSkeletonWeightsAndEverySampler) {
  const fs::path file = two_joint_file().write("two_joints.gltf");
  ModelReadInfo info;
  const Model m = load_model(file, &info);
  EXPECT_EQ(info.mesh_format, "gltf");
  EXPECT_EQ(info.skin_weights_normalised, 0u);
  const Skeleton& sk = m.character.skeleton;
  ASSERT_EQ(sk.joints.size(), 2u);
  EXPECT_EQ(sk.joints[0].name, "hip");
  EXPECT_EQ(sk.joints[1].name, "knee");
  EXPECT_EQ(sk.joints[1].parent, 0);
  EXPECT_EQ(sk.joints[1].translation, Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(sk.inverse_bind[1](1, 3), -1.0);
  ASSERT_EQ(m.meshes.size(), 1u);
  const TriMesh& t = m.meshes[0];
  EXPECT_EQ(t.vertices(2, 2), 0.25f);  // bind space, as stored
  EXPECT_EQ(t.skin.joints(1, 1), 1);
  EXPECT_EQ(t.skin.weights(1, 0), 0.5f);
  ASSERT_EQ(m.character.clips.size(), 1u);
  const Clip& c = m.character.clips[0];
  EXPECT_EQ(c.name, "bend");
  EXPECT_EQ(c.duration(), 2.0);
  ASSERT_EQ(c.channels.size(), 3u);
  EXPECT_EQ(c.channels[1].interpolation, ClipInterpolation::kStep);
  EXPECT_EQ(c.channels[2].interpolation, ClipInterpolation::kCubicSpline);
  EXPECT_EQ(c.channels[2].values.size(), 18u);
  // Posed at t = 0.5 s: the knee turned 90° about z, lifted by the STEP key to y = 1.5, scaled by the
  // cubic (value at s = 1/4 of its 2 s interval, out-tangent 0.5 → x scale 1 + 0.15625 + 2·0.140625·0.5).
  const TriMesh p = pose_mesh(t, m.character, &c, 0.5);
  const double sx = 1.0 + (-2 * 0.015625 + 3 * 0.0625) + 2.0 * (0.015625 - 2 * 0.0625 + 0.25) * 0.5;
  // Vertex 2 (0, 2, 0.25), all knee: local (0, 1, 0.25) → scaled (0, 1, 0.25) (y, z scale 1) → rotated
  // 90° about z: (−1, 0, 0.25) → + (0, 1.5, 0).
  EXPECT_NEAR(p.vertices(2, 0), -1.0, 1e-6);
  EXPECT_NEAR(p.vertices(2, 1), 1.5, 1e-6);
  EXPECT_NEAR(p.vertices(2, 2), 0.25, 1e-6);
  // Vertex 0 (0.5, 0, 0), all hip (not animated): unchanged.
  EXPECT_NEAR(p.vertices(0, 0), 0.5, 1e-7);
  // And the knee's x scale is the cubic's.
  const auto world = pose_joints(sk, &c, 0.5);
  EXPECT_NEAR(world[1].col(0).head<3>().norm(), sx, 1e-6);
  // load_model and read_meshes agree.
  const std::vector<TriMesh> meshes = read_meshes(file);
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].skin.weights, t.skin.weights);
}

TEST(GltfSkin, RoundTripIsBitExactAndValid) {
  const fs::path dir = work_dir();
  const Model a = load_model(two_joint_file().write("rt_source.gltf"));
  for (const char* ext : {".glb", ".gltf"}) {
    const fs::path out = dir / (std::string("rt") + ext);
    save_model(out, a);
    EXPECT_GLTF_VALID(out);
    const Model b = load_model(out);
    expect_same_character(a, b);
    const fs::path again = dir / (std::string("rt2") + ext);
    save_model(again, b);
    expect_same_character(b, load_model(again));
  }
}

TEST(GltfSkin, DemoCharacterWritesValidAndRoundTrips) {
  const fs::path dir = work_dir();
  const Model c = make_demo_character({.mesh_resolution = 16});
  ASSERT_EQ(c.character.skeleton.joints.size(), 7u);
  const fs::path out = dir / "character.glb";
  save_model(out, c);
  EXPECT_GLTF_VALID(out);
  const Model r = load_model(out);
  // What was written is what the character holds, floats rounded once (joint TRS are written as doubles).
  const Skeleton& sk = r.character.skeleton;
  ASSERT_EQ(sk.joints.size(), 7u);
  for (size_t j = 0; j < 7; ++j) {
    EXPECT_EQ(sk.joints[j].name, c.character.skeleton.joints[j].name);
    EXPECT_EQ(sk.joints[j].parent, c.character.skeleton.joints[j].parent);
    EXPECT_EQ(sk.joints[j].translation, c.character.skeleton.joints[j].translation);
    EXPECT_EQ(sk.inverse_bind[j], c.character.skeleton.inverse_bind[j].cast<float>().cast<double>());
  }
  EXPECT_EQ(r.meshes[0].vertices, c.meshes[0].vertices);
  EXPECT_EQ(r.meshes[0].skin.weights, c.meshes[0].skin.weights);
  EXPECT_EQ(r.meshes[0].skin.joints, c.meshes[0].skin.joints);
  ASSERT_EQ(r.character.find_clip("turn_and_wave"), 0);
  EXPECT_NEAR(r.character.clips[0].duration(), 4.0, 1e-6);
  // Read → write → read: bit for bit.
  const fs::path again = dir / "character2.glb";
  save_model(again, r);
  expect_same_character(r, load_model(again));
  // The written file poses as the character does (within float rounding of the stored keys).
  const Clip* clip = &c.character.clips[0];
  for (double t : {0.0, 0.7, 1.5, 2.2, 3.9}) {
    const TriMesh pa = pose_mesh(c.meshes[0], c.character, clip, t);
    const TriMesh pb = pose_mesh(r.meshes[0], r.character, &r.character.clips[0], t);
    EXPECT_LT((pa.vertices - pb.vertices).cwiseAbs().maxCoeff(), 1e-5f) << "t = " << t;
  }
}

TEST(GltfSkin, IntegerWeightsAndRepairsAreCounted) {
  // UNSIGNED_BYTE normalised weights summing to 255 (153 + 102): not a repair; read as floats
  // summing to 1.
  Spec s;
  s.ubyte_weights = true;
  s.weights = {1, 0, 0, 0, 0.6f, 0.4f, 0, 0, 1, 0, 0, 0};
  ModelReadInfo info;
  Model m = load_model(two_joint_file(s).write("ubyte.gltf"), &info);
  EXPECT_EQ(info.skin_weights_normalised, 0u);
  EXPECT_NEAR(m.meshes[0].skin.weights.row(1).sum(), 1.f, 1e-7f);
  EXPECT_NEAR(m.meshes[0].skin.weights(1, 0), 0.6f, 1e-7f);
  // 128 + 128 = 256: more than half a step off 255, a repair.
  s.weights = {1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0};
  m = load_model(two_joint_file(s).write("ubyte_off.gltf"), &info);
  EXPECT_EQ(info.skin_weights_normalised, 1u);
  EXPECT_EQ(m.meshes[0].skin.weights(1, 0), 0.5f);
  // Float weights summing to 0.6 and 3, and one negative: normalised, counted.
  s = Spec{};
  s.weights = {0.6f, 0, 0, 0, 1.5f, 1.5f, 0, 0, -0.5f, 1, 0, 0};
  m = load_model(two_joint_file(s).write("sums.gltf"), &info);
  EXPECT_EQ(info.skin_weights_normalised, 3u);
  for (Eigen::Index v = 0; v < 3; ++v) EXPECT_NEAR(m.meshes[0].skin.weights.row(v).sum(), 1.f, 1e-6f);
  EXPECT_EQ(m.meshes[0].skin.weights(2, 0), 0.f);
  EXPECT_EQ(m.meshes[0].skin.weights(0, 0), 1.f);
  bool warned = false;
  for (const auto& w : info.warnings) warned = warned || contains(w, "normalised");
  EXPECT_TRUE(warned);
}

TEST(GltfSkin, BadSkinsAreOneLineErrorsNamingTheItem) {
  const auto error_of = [](const Builder& b, const std::string& name) {
    Builder copy = b;
    const fs::path p = copy.write(name);
    const std::string msg = test::message_of<FormatError>([&] { load_model(p); });
    EXPECT_TRUE(contains(msg, p.string())) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    return msg;
  };
  Spec s;
  s.joints[5] = 7;  // vertex 1's second joint: the skin has 2
  std::string msg = error_of(two_joint_file(s), "bad_joint.gltf");
  EXPECT_TRUE(contains(msg, "vertex 1") && contains(msg, "JOINTS_0 index 7") && contains(msg, "out of range"))
      << msg;
  s = Spec{};
  s.ib_scale = 0.f;
  msg = error_of(two_joint_file(s), "singular.gltf");
  EXPECT_TRUE(contains(msg, "inverse bind matrix of joint 'hip'") && contains(msg, "singular")) << msg;
  s = Spec{};
  s.times = {0.f, 0.5f, 0.5f};
  msg = error_of(two_joint_file(s), "times.gltf");
  EXPECT_TRUE(contains(msg, "animation 'bend' channel 0") && contains(msg, "not increasing")) << msg;
  // An accessor reaching past its buffer.
  Builder b = two_joint_file();
  b.doc["accessors"][0]["count"] = 1000;
  msg = error_of(b, "past_end.gltf");
  EXPECT_TRUE(contains(msg, "POSITION") && contains(msg, "do not fit")) << msg;
  // A cycle in the node hierarchy.
  b = two_joint_file();
  b.doc["nodes"][2]["children"] = {1};
  msg = error_of(b, "cycle.gltf");
  EXPECT_TRUE(contains(msg, "more than one parent") || contains(msg, "cycle")) << msg;
}

TEST(GltfSkin, TwoSkinsShareOneSkeleton) {
  // A second mesh skinned by a skin listing the joints in the other order: its indices are remapped.
  Builder b = two_joint_file();
  const int pos = b.add(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}, 5126, "VEC3");
  const int jnt = b.add(std::vector<uint16_t>{0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0}, 5123, "VEC4");
  const int wgt = b.add(std::vector<float>{1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, 5126, "VEC4");
  const int ibm = b.add(std::vector<float>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1,
                                           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0,  0, 1},
                        5126, "MAT4");
  b.doc["meshes"].push_back(
      {{"name", "other"},
       {"primitives", {{{"attributes", {{"POSITION", pos}, {"JOINTS_0", jnt}, {"WEIGHTS_0", wgt}}}}}}});
  b.doc["skins"].push_back({{"joints", {2, 1}}, {"inverseBindMatrices", ibm}});
  b.doc["nodes"].push_back({{"name", "other"}, {"mesh", 1}, {"skin", 1}});
  b.doc["scenes"][0]["nodes"].push_back(3);
  const Model m = load_model(b.write("two_skins.gltf"));
  ASSERT_EQ(m.character.skeleton.joints.size(), 2u);
  ASSERT_EQ(m.meshes.size(), 2u);
  EXPECT_EQ(m.meshes[1].skin.joints(0, 0), 1);  // skin 1's joint 0 is the knee
  EXPECT_EQ(m.meshes[1].skin.joints(1, 0), 0);
  // Different inverse binds for one joint: one skeleton cannot hold both.
  b.doc["accessors"][ibm]["byteOffset"] = 0;
  Builder bad = b;
  bad.doc["skins"][1]["inverseBindMatrices"] = b.doc["skins"][0]["inverseBindMatrices"];
  bad.doc["skins"][1]["joints"] = {1, 2};
  EXPECT_NO_THROW(load_model(bad.write("two_skins_same.gltf")));
  bad.doc["skins"][1]["joints"] = {2, 1};  // the same matrices, the joints swapped
  const fs::path p = bad.write("two_skins_conflict.gltf");
  EXPECT_TRUE(contains(message_of<FormatError>([&] { load_model(p); }), "different inverse bind matrices"));
}

TEST(GltfSkin, AssimpTestModelSimpleSkin) {
  const fs::path file = "/usr/share/assimp/models/glTF2/simple_skin/simple_skin.gltf";
  if (!fs::exists(file)) {
    if (gltf_check::require_all())
      FAIL() << "missing " << file << " (scripts/packages-test.txt: assimp-testmodels)";
    GTEST_SKIP() << "missing " << file << " (scripts/packages-test.txt: assimp-testmodels)";
  }
  const Model m = load_model(file);
  // The skin's two joints and their ancestor (the mesh's node), parents first.
  const Skeleton& sk = m.character.skeleton;
  ASSERT_EQ(sk.joints.size(), 3u);
  EXPECT_EQ(sk.joints[1].parent, 0);
  EXPECT_EQ(sk.joints[2].parent, 1);
  ASSERT_EQ(m.character.clips.size(), 1u);
  const Clip& c = m.character.clips[0];
  EXPECT_NEAR(c.duration(), 5.5, 1e-6);
  ASSERT_EQ(m.meshes.size(), 1u);
  const TriMesh& t = m.meshes[0];
  EXPECT_EQ(t.vertices.rows(), 10);
  // This file's inverse binds are translate(−0.5, −1, 0) for both joints (at (0, 1, 0)), so its rest
  // pose is its bind mesh moved by −0.5 along x, as any glTF viewer shows it. At each key, a vertex
  // weighted 1 to the upper joint goes by T(0, 1, 0)·R(q)·IB, one weighted 1 to the lower by T(0, 1, 0)·IB.
  const Eigen::Vector3d ib(-0.5, -1, 0);
  const ClipChannel& ch = c.channels[0];
  size_t checked = 0;
  for (size_t k = 0; k < ch.times.size(); ++k) {
    const Eigen::Quaterniond q(ch.values[k * 4 + 3], ch.values[k * 4], ch.values[k * 4 + 1],
                               ch.values[k * 4 + 2]);
    const TriMesh p = pose_mesh(t, m.character, &c, ch.times[k]);
    for (Eigen::Index v = 0; v < t.vertices.rows(); ++v) {
      if (t.skin.weights(v, 1) != 1.f && t.skin.weights(v, 0) != 1.f) continue;
      const bool upper = t.skin.joints(v, t.skin.weights(v, 0) == 1.f ? 0 : 1) == 2;
      const Eigen::Vector3d x = t.vertices.row(v).transpose().cast<double>();
      const Eigen::Vector3d want = upper
                                       ? Eigen::Vector3d(q.normalized() * (x + ib) + Eigen::Vector3d(0, 1, 0))
                                       : Eigen::Vector3d(x + ib + Eigen::Vector3d(0, 1, 0));
      EXPECT_LT((p.vertices.row(v).transpose().cast<double>() - want).norm(), 1e-5)
          << "key " << k << " vertex " << v;
      ++checked;
    }
  }
  EXPECT_GE(checked, 4 * ch.times.size());  // the four bottom and four top vertices, at every key
  // Written as .glb it validates and reads back bit for bit.
  const fs::path out = work_dir() / "simple_skin.glb";
  save_model(out, m);
  EXPECT_GLTF_VALID(out);
  expect_same_character(m, load_model(out));
}

TEST(GltfSkin, FilesWithoutSkinsStillGoThroughAssimp) {
  // A plain mesh written as .glb has no skin: read as before (no character).
  TriMesh t;
  t.name = "tri";
  t.vertices.resize(3, 3);
  t.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  t.faces.resize(1, 3);
  t.faces << 0, 1, 2;
  const fs::path out = work_dir() / "plain.glb";
  Model m;
  m.meshes.push_back(t);
  save_model(out, m);
  const Model r = load_model(out);
  EXPECT_TRUE(r.character.empty());
  EXPECT_TRUE(r.meshes[0].skin.empty());
}

TEST(GltfSkin, BuiltinCharacter) {
  EXPECT_TRUE(is_builtin_model("demo-character"));
  const Model m = load_model_or_builtin("demo-character", {.mesh_resolution = 16});
  ASSERT_FALSE(m.character.empty());
  const TriMesh& t = m.meshes[0];
  // Weights: rows sum to exactly 1 in float, at most two influences; ear tips follow their ear.
  for (Eigen::Index v = 0; v < t.vertices.rows(); ++v) {
    EXPECT_EQ(t.skin.weights(v, 0) + t.skin.weights(v, 1), 1.f);
    EXPECT_EQ(t.skin.weights.row(v).tail<6>().sum(), 0.f);
  }
  const int ear = m.character.skeleton.find("ear_l");
  Eigen::Index top = 0;
  t.vertices.col(1).maxCoeff(&top);
  EXPECT_GT(t.skin.weights(top, 0), 0.9f);
  EXPECT_TRUE(t.skin.joints(top, 0) == ear || t.skin.joints(top, 0) == m.character.skeleton.find("ear_r"));
  // Half way through the clip the bunny faces backwards: its nose (front, +z) is behind.
  const Clip* clip = &m.character.clips[0];
  const TriMesh half = pose_mesh(t, m.character, clip, 2.0);
  Eigen::Index front = 0;
  t.vertices.col(2).maxCoeff(&front);
  EXPECT_LT(half.vertices(front, 2), -0.3f);
  // The right hand (−x) is raised above the shoulders at t = 1.3 s.
  Eigen::Index hand = 0;
  Eigen::VectorXf score = -t.vertices.col(0);
  for (Eigen::Index v = 0; v < t.vertices.rows(); ++v)
    if (t.skin.joints(v, 0) != m.character.skeleton.find("arm_r")) score[v] = -1e9f;
  score.maxCoeff(&hand);
  const TriMesh raised = pose_mesh(t, m.character, clip, 1.3);
  EXPECT_GT(raised.vertices(hand, 1), 0.1f);
  EXPECT_LT(t.vertices(hand, 1), 0.f);
}

}  // namespace
}  // namespace anamorph

#include "anamorph/model/up_axis.h"

namespace anamorph {
namespace {

TEST(GltfSkin, UpAxisTurnsTheRigWithTheMesh) {
  // A character read as Z-up is turned to Y-up with its skeleton and clips: posed at any time, it is
  // the turned pose of the original.
  const Model a = load_model(two_joint_file().write("up.gltf"));
  Model b = a;
  to_y_up(b, UpAxis::kPlusZ);
  const Eigen::Matrix3f r = up_axis_rotation(UpAxis::kPlusZ);
  for (double t : {0.0, 0.25, 0.5, 1.7}) {
    const TriMesh pa = pose_mesh(a.meshes[0], a.character, &a.character.clips[0], t);
    const TriMesh pb = pose_mesh(b.meshes[0], b.character, &b.character.clips[0], t);
    for (Eigen::Index v = 0; v < pa.vertices.rows(); ++v)
      EXPECT_LT((r * pa.vertices.row(v).transpose() - pb.vertices.row(v).transpose()).norm(), 1e-5f) << t;
  }
}

}  // namespace
}  // namespace anamorph
