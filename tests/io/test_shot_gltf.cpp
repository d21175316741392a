// shot.glb (anamorph/io/shot_gltf.h), written and read back by the test's own GLB reader
// (tests/gltf/gltf_check.h): the Khronos validator finds no error; frame i's rest + target i is the
// deformed mesh to float rounding; a sparse target names exactly the vertices that moved (every other
// one is where it was); a frame where nothing moves has no data; the weights channel is one-hot at
// each frame time; the camera node's keys reproduce each input camera (position and view direction
// to 1e-5) and a changing field of view is animated through KHR_animation_pointer. Bad input is an
// InputError naming the frame, and nothing is written.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "../gltf/gltf_check.h"
#include "anamorph/core/camera.h"
#include "anamorph/core/error.h"
#include "anamorph/io/shot_gltf.h"
#include "anamorph/model/demo_model.h"

namespace fs = std::filesystem;
using gltf_check::Glb;
using gltf_check::read_floats;
using gltf_check::read_glb;
using gltf_check::sparse_indices;

namespace anamorph {
namespace {

class ShotGlb : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anamorph_shot_glb_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// A textured quad with UVs and no normals (the second primitive).
TriMesh textured_quad() {
  TriMesh q;
  q.name = "card";
  q.vertices.resize(4, 3);
  q.vertices << -0.5f, -0.5f, -1.2f, 0.5f, -0.5f, -1.2f, 0.5f, 0.5f, -1.2f, -0.5f, 0.5f, -1.2f;
  q.faces.resize(2, 3);
  q.faces << 0, 1, 2, 0, 2, 3;
  q.uvs.resize(4, 2);
  q.uvs << 0.f, 0.f, 1.f, 0.f, 1.f, 1.f, 0.f, 1.f;
  q.base_color_texture = Image(2, 2, 4, 255);
  q.base_color_texture.pixel(0, 0)[0] = 10;
  q.base_color_factor = Eigen::Vector4f(0.9f, 0.8f, 0.7f, 1.f);
  return q;
}

struct Shot {
  std::vector<TriMesh> rest;
  std::vector<ShotGlbFrame> frames;
  double fps = 12.0;
};

// Frame 0: nothing moves; 1: the ear tips (y > 0.8) move and turn (sparse); 2: every bunny vertex moves
// (dense); 3: only the card moves, with a wider field of view; 4: the bunny's normals change but no
// position does (sparse by the normal rule), normals given for none of the meshes' other frames.
Shot make_shot() {
  Shot s;
  s.rest = {make_demo_mesh({.mesh_resolution = 12}), textured_quad()};
  const TriMesh& bun = s.rest[0];
  const OrbitParams params{
      .target = Eigen::Vector3d::Zero(), .radius = 4.0, .fov_y = 0.8, .width = 320, .height = 240};
  for (int i = 0; i < 5; ++i) {
    ShotGlbFrame f;
    OrbitParams p = params;
    if (i == 3) p.fov_y = 1.1;
    // Azimuths that cross ±180°, so the quaternion sign is kept continuous.
    f.camera = make_orbit_camera({wrap_angle(2.6 + 0.4 * i), 0.1 * i - 0.2}, p);
    f.positions = {bun.vertices, s.rest[1].vertices};
    f.normals = {bun.normals, ShotVertices()};
    if (i == 1)
      for (Eigen::Index v = 0; v < bun.vertices.rows(); ++v)
        if (bun.vertices(v, 1) > 0.8f) {
          f.positions[0].row(v) += Eigen::RowVector3f(0.1f, 0.03f, 0.f);
          f.normals[0].row(v) = (bun.normals.row(v) + Eigen::RowVector3f(0.2f, 0.f, 0.f)).normalized();
        }
    if (i == 2) f.positions[0] = (bun.vertices * 1.1f).eval();
    if (i == 3) f.positions[1].col(2).array() += 0.25f;
    if (i == 4)
      for (Eigen::Index v = 0; v < 10; ++v)
        f.normals[0].row(v) = (bun.normals.row(v) + Eigen::RowVector3f(0.f, 0.3f, 0.f)).normalized();
    s.frames.push_back(f);
  }
  return s;
}

// |rest + delta − deformed| within float rounding of the sum.
void expect_sum(const float* rest, const std::vector<float>& delta, const float* want, size_t n,
                const std::string& what) {
  for (size_t c = 0; c < n; ++c) {
    const float got = rest[c] + delta[c];
    const float tol =
        std::numeric_limits<float>::epsilon() * std::max({std::abs(want[c]), std::abs(rest[c]), 1e-30f});
    ASSERT_LE(std::abs(got - want[c]), tol) << what << " component " << c;
  }
}

TEST_F(ShotGlb, ValidatesAndReadsBackTargetsCameraAndWeights) {
  const Shot s = make_shot();
  const fs::path file = dir_ / "shot.glb";
  write_shot_glb(file, s.rest, s.frames, {.fps = s.fps});
  const Glb g = read_glb(file);
  const auto& doc = g.doc;
  const size_t n = s.frames.size();

  // The scene: node 0 the model (one mesh, a primitive per TriMesh), node 1 the camera.
  ASSERT_EQ(doc["nodes"].size(), 2u);
  EXPECT_EQ(doc["nodes"][0]["name"], "model");
  EXPECT_EQ(doc["nodes"][1]["name"], "camera");
  EXPECT_EQ(doc["nodes"][1]["camera"], 0);
  const auto& mesh = doc["meshes"][0];
  ASSERT_EQ(mesh["primitives"].size(), 2u);
  ASSERT_EQ(mesh["weights"].size(), n);
  EXPECT_EQ(mesh["weights"][0], 1.0);
  EXPECT_EQ(mesh["weights"][1], 0.0);
  EXPECT_EQ(mesh["extras"]["targetNames"][3], "frame 3");

  for (size_t p = 0; p < s.rest.size(); ++p) {
    const TriMesh& rest = s.rest[p];
    const auto nv = static_cast<size_t>(rest.vertices.rows());
    const auto& prim = mesh["primitives"][p];
    const std::vector<float> pos = read_floats(g, prim["attributes"]["POSITION"]);
    ASSERT_EQ(pos.size(), 3 * nv);
    EXPECT_TRUE(std::equal(pos.begin(), pos.end(), rest.vertices.data())) << "rest positions, mesh " << p;
    EXPECT_EQ(prim["attributes"].contains("NORMAL"), rest.normals.rows() > 0);
    EXPECT_EQ(prim["attributes"].contains("TEXCOORD_0"), rest.uvs.rows() > 0);
    EXPECT_EQ(prim["attributes"].contains("COLOR_0"), rest.colors.rows() > 0);
    const std::vector<float> idx = read_floats(g, prim["indices"]);
    ASSERT_EQ(idx.size(), static_cast<size_t>(rest.faces.size()));
    for (size_t k = 0; k < idx.size(); ++k) ASSERT_EQ(idx[k], static_cast<float>(rest.faces.data()[k]));
    ASSERT_EQ(prim["targets"].size(), n);
    for (size_t i = 0; i < n; ++i) {
      const std::string what = "frame " + std::to_string(i) + ", mesh " + std::to_string(p);
      const auto& target = prim["targets"][i];
      const int pa = target["POSITION"];
      const std::vector<float> d = read_floats(g, pa);
      ASSERT_EQ(d.size(), 3 * nv) << what;
      expect_sum(rest.vertices.data(), d, s.frames[i].positions[p].data(), 3 * nv, what);
      // Which vertices moved (position, or normal beyond the tolerance).
      std::vector<uint32_t> moved;
      for (size_t v = 0; v < nv; ++v) {
        bool m = (s.frames[i].positions[p].row(static_cast<Eigen::Index>(v)) !=
                  rest.vertices.row(static_cast<Eigen::Index>(v)));
        if (rest.normals.rows() > 0)
          m = m || (s.frames[i].normals[p].row(static_cast<Eigen::Index>(v)) -
                    rest.normals.row(static_cast<Eigen::Index>(v)))
                           .cwiseAbs()
                           .maxCoeff() > 1e-6f;
        if (m) moved.push_back(static_cast<uint32_t>(v));
      }
      const auto& acc = doc["accessors"][pa];
      if (moved.empty()) {
        EXPECT_FALSE(acc.contains("bufferView")) << what;
        EXPECT_FALSE(acc.contains("sparse")) << what;
      } else if (acc.contains("sparse")) {
        EXPECT_FALSE(acc.contains("bufferView")) << what;
        EXPECT_EQ(sparse_indices(g, pa), moved) << what;
        EXPECT_LT(moved.size() * 2, nv) << what << ": sparse although most vertices moved";
      } else {
        EXPECT_GT(moved.size() * 4, nv) << what << ": dense although few vertices moved";
      }
      // Every vertex outside the sparse set has a zero displacement (and is where it was).
      for (size_t v = 0; v < nv; ++v) {
        if (!std::binary_search(moved.begin(), moved.end(), static_cast<uint32_t>(v))) {
          ASSERT_TRUE(d[3 * v] == 0.f && d[3 * v + 1] == 0.f && d[3 * v + 2] == 0.f)
              << what << " vertex " << v;
        }
      }
      // POSITION targets carry their exact bounds (glTF requires them).
      for (int c = 0; c < 3; ++c) {
        float lo = d[c], hi = d[c];
        for (size_t v = 0; v < nv; ++v) lo = std::min(lo, d[3 * v + c]), hi = std::max(hi, d[3 * v + c]);
        EXPECT_EQ(acc["min"][c].get<double>(), lo) << what;
        EXPECT_EQ(acc["max"][c].get<double>(), hi) << what;
      }
      if (rest.normals.rows() > 0) {
        const std::vector<float> dn = read_floats(g, target["NORMAL"]);
        for (uint32_t v : moved)
          expect_sum(rest.normals.data() + 3 * v, {dn[3 * v], dn[3 * v + 1], dn[3 * v + 2]},
                     s.frames[i].normals[p].data() + 3 * v, 3,
                     what + " normal of vertex " + std::to_string(v));
      } else {
        EXPECT_FALSE(target.contains("NORMAL"));
      }
    }
  }
  // The frames chosen to be sparse, dense and empty are.
  const auto& bun_targets = mesh["primitives"][0]["targets"];
  EXPECT_FALSE(doc["accessors"][bun_targets[0]["POSITION"].get<int>()].contains("bufferView"));
  EXPECT_TRUE(doc["accessors"][bun_targets[1]["POSITION"].get<int>()].contains("sparse"));
  EXPECT_TRUE(doc["accessors"][bun_targets[2]["POSITION"].get<int>()].contains("bufferView"));
  EXPECT_TRUE(doc["accessors"][bun_targets[4]["POSITION"].get<int>()].contains("sparse"));
  // (of the ten turned normals, those that turn at all: one of them points along the turn)
  EXPECT_GT(doc["accessors"][bun_targets[4]["POSITION"].get<int>()]["sparse"]["count"], 5);
  EXPECT_LE(doc["accessors"][bun_targets[4]["POSITION"].get<int>()]["sparse"]["count"], 10);

  // The animation: every sampler keyed at t_i = i / fps, LINEAR.
  const auto& anim = doc["animations"][0];
  ASSERT_EQ(anim["channels"].size(), 4u);  // translation, rotation, weights, yfov (frame 3 zooms)
  std::map<std::string, std::vector<float>> out;
  for (const auto& ch : anim["channels"]) {
    const auto& smp = anim["samplers"][ch["sampler"].get<int>()];
    EXPECT_EQ(smp["interpolation"], "LINEAR");
    const std::vector<float> t = read_floats(g, smp["input"]);
    ASSERT_EQ(t.size(), n);
    for (size_t i = 0; i < n; ++i) EXPECT_EQ(t[i], static_cast<float>(static_cast<double>(i) / s.fps));
    const std::string path = ch["target"]["path"];
    out[path] = read_floats(g, smp["output"]);
    if (path == "pointer") {
      EXPECT_EQ(ch["target"]["extensions"]["KHR_animation_pointer"]["pointer"],
                "/cameras/0/perspective/yfov");
    } else {
      EXPECT_EQ(ch["target"]["node"], path == "weights" ? 0 : 1);
    }
  }
  ASSERT_EQ(out["weights"].size(), n * n);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j) ASSERT_EQ(out["weights"][i * n + j], i == j ? 1.f : 0.f) << i << "," << j;
  ASSERT_EQ(out["translation"].size(), 3 * n);
  ASSERT_EQ(out["rotation"].size(), 4 * n);
  for (size_t i = 0; i < n; ++i) {
    const Camera& cam = s.frames[i].camera;
    const Eigen::Vector3d eye(out["translation"][3 * i], out["translation"][3 * i + 1],
                              out["translation"][3 * i + 2]);
    EXPECT_LT((eye - cam.eye()).norm(), 1e-5) << "frame " << i;
    const Eigen::Quaterniond q(out["rotation"][4 * i + 3], out["rotation"][4 * i], out["rotation"][4 * i + 1],
                               out["rotation"][4 * i + 2]);
    EXPECT_NEAR(q.norm(), 1.0, 1e-6);
    const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
    // glTF cameras look down local −Z with +Y up; OpenCV's look down +Z with −Y up.
    EXPECT_LT((r * Eigen::Vector3d(0, 0, -1) - cam.R.transpose() * Eigen::Vector3d(0, 0, 1)).norm(), 1e-5)
        << i;
    EXPECT_LT((r * Eigen::Vector3d(0, 1, 0) - cam.R.transpose() * Eigen::Vector3d(0, -1, 0)).norm(), 1e-5)
        << i;
    if (i > 0) {  // consecutive keys in one hemisphere: slerp goes the short way
      const double dot =
          q.coeffs().dot(Eigen::Vector4d(out["rotation"][4 * i - 4], out["rotation"][4 * i - 3],
                                         out["rotation"][4 * i - 2], out["rotation"][4 * i - 1]));
      EXPECT_GT(dot, 0) << i;
    }
    EXPECT_NEAR(out["pointer"][i], 2 * std::atan(0.5 * cam.height / cam.fy), 1e-6) << i;
  }
  // The static pose is frame 0's.
  const auto& cam_node = doc["nodes"][1];
  EXPECT_EQ(cam_node["translation"][0].get<double>(), out["translation"][0]);
  EXPECT_EQ(cam_node["rotation"][3].get<double>(), out["rotation"][3]);
  const auto& persp = doc["cameras"][0]["perspective"];
  EXPECT_NEAR(persp["yfov"].get<double>(), 0.8, 1e-6);
  EXPECT_NEAR(persp["aspectRatio"].get<double>(), 320.0 / 240.0, 1e-12);
  EXPECT_GT(persp["znear"].get<double>(), 0);
  EXPECT_GT(persp["zfar"].get<double>(), 4.0 + 1.0);
  EXPECT_EQ(doc["extensionsUsed"], nlohmann::json({"KHR_animation_pointer"}));

  // The card: its UVs flipped to glTF's top-left origin, its texture embedded.
  const std::vector<float> uv = read_floats(g, mesh["primitives"][1]["attributes"]["TEXCOORD_0"]);
  EXPECT_EQ(uv[5], 0.f);  // vertex 2: (1, 1) → (1, 0)
  EXPECT_EQ(doc["images"].size(), 1u);
  EXPECT_EQ(doc["materials"][1]["pbrMetallicRoughness"]["baseColorTexture"]["index"], 0);

  EXPECT_GLTF_VALID(file);
}

TEST_F(ShotGlb, StreamingWriterMatchesOneCallAndTakesDeformedMeshes) {
  const Shot s = make_shot();
  write_shot_glb(dir_ / "a.glb", s.rest, s.frames, {.fps = s.fps});
  ShotGlbWriter w(dir_ / "b.glb", s.rest, {.fps = s.fps});
  for (const ShotGlbFrame& f : s.frames) {
    std::vector<TriMesh> deformed = s.rest;
    for (size_t k = 0; k < deformed.size(); ++k) {
      deformed[k].vertices = f.positions[k];
      if (f.normals[k].rows() > 0) deformed[k].normals = f.normals[k];
    }
    w.add_frame(f.camera, deformed);
  }
  EXPECT_EQ(w.frame_count(), s.frames.size());
  EXPECT_FALSE(fs::exists(dir_ / "b.glb"));  // nothing before finish
  w.finish();
  EXPECT_EQ(read_glb(dir_ / "a.glb").doc, read_glb(dir_ / "b.glb").doc);
  EXPECT_EQ(read_glb(dir_ / "a.glb").bin, read_glb(dir_ / "b.glb").bin);
  EXPECT_THROW(w.finish(), InputError);
}

// A range of a longer shot keeps the shot's own frame numbers in its times and target names.
TEST_F(ShotGlb, FirstFrameOffsetsTimesAndNames) {
  const Shot s = make_shot();
  write_shot_glb(dir_ / "range.glb", s.rest, s.frames, {.fps = 10, .first_frame = 40});
  const Glb g = read_glb(dir_ / "range.glb");
  const std::vector<float> t = read_floats(g, g.doc["animations"][0]["samplers"][0]["input"]);
  ASSERT_EQ(t.size(), s.frames.size());
  EXPECT_EQ(t[0], 4.0f);
  EXPECT_EQ(t[2], 4.2f);
  EXPECT_EQ(g.doc["meshes"][0]["extras"]["targetNames"][1], "frame 41");
  EXPECT_GLTF_VALID(dir_ / "range.glb");
}

TEST_F(ShotGlb, OneFrameShotIsValid) {
  Shot s = make_shot();
  s.frames.resize(1);
  write_shot_glb(dir_ / "one.glb", s.rest, s.frames);
  const Glb g = read_glb(dir_ / "one.glb");
  EXPECT_EQ(g.doc["meshes"][0]["weights"], nlohmann::json({1.0}));
  EXPECT_FALSE(g.doc.contains("extensionsUsed"));  // the field of view does not change
  EXPECT_GLTF_VALID(dir_ / "one.glb");
}

// glTF requires unit normals: zero ones (rest or frame) become face normals, long ones are
// renormalised, and the file stays valid.
TEST_F(ShotGlb, NormalsAreWrittenUnitLength) {
  Shot s = make_shot();
  s.frames.resize(2);
  s.rest[0].normals.row(0).setZero();
  s.rest[0].normals.row(1) *= 3.f;
  s.frames[1].normals[0].row(2).setZero();
  write_shot_glb(dir_ / "n.glb", s.rest, s.frames);
  const Glb g = read_glb(dir_ / "n.glb");
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  const std::vector<float> n = read_floats(g, prim["attributes"]["NORMAL"]);
  const std::vector<float> d = read_floats(g, prim["targets"][1]["NORMAL"]);
  for (size_t v = 0; v < 3; ++v) {
    EXPECT_NEAR(Eigen::Vector3f(n[3 * v], n[3 * v + 1], n[3 * v + 2]).norm(), 1.f, 1e-6f) << v;
    EXPECT_NEAR(
        Eigen::Vector3f(n[3 * v] + d[3 * v], n[3 * v + 1] + d[3 * v + 1], n[3 * v + 2] + d[3 * v + 2]).norm(),
        1.f, 1e-6f)
        << v;
  }
  EXPECT_GLTF_VALID(dir_ / "n.glb");
}

TEST_F(ShotGlb, BadInputIsAnInputErrorNamingTheFrameAndWritesNothing) {
  const Shot good = make_shot();
  const fs::path out = dir_ / "bad.glb";
  const auto expect_error = [&](const Shot& s, const std::string& needle, const ShotGlbOptions& o = {}) {
    try {
      write_shot_glb(out, s.rest, s.frames, o);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.glb"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(out));
  };
  Shot s = good;
  s.frames.clear();
  expect_error(s, "no frames");
  expect_error(good, "fps", {.fps = 0});
  s = good;
  s.rest.clear();
  expect_error(s, "no meshes");
  s = good;
  s.frames[2].positions[1].resize(3, 3);
  expect_error(s, "frame 2: mesh 1 has 3 vertices");
  s = good;
  s.frames[3].positions[0](5, 1) = std::nanf("");
  expect_error(s, "frame 3: mesh 0 has non-finite positions");
  s = good;
  s.frames[1].positions.pop_back();
  expect_error(s, "frame 1: 1 meshes");
  s = good;
  s.frames[4].camera.R(0, 0) = 2.0;
  expect_error(s, "frame 4: camera R is not a rotation");
  s = good;
  s.frames[0].camera.R.col(0) *= -1.0;  // a mirror
  expect_error(s, "frame 0: camera R is not a rotation");
  s = good;
  s.frames[2].camera.fy = 0;
  expect_error(s, "frame 2: camera focal lengths");
  s = good;
  s.frames[1].normals[0].resize(2, 3);
  expect_error(s, "frame 1: mesh 0 has 2 normals");
}

}  // namespace
}  // namespace anamorph
