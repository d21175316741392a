// Every kind of glTF file the command line writes passes the Khronos glTF Validator with no error
// (tests/gltf/validate.mjs, npm `gltf-validator` pinned in web/): `convert` of the demo mesh (normals,
// colours) and of a textured, UV-mapped box to .glb and .gltf, `bake` of a mesh project to .glb,
// `export-web`'s model.glb and `turntable --bake-glb`'s shot.glb. The shot.glb is also read back: its
// camera keys are the turntable's orbit cameras and each frame's morph target is the mesh as `bake`
// deforms it for that camera (the library's deform_model, to float rounding), and three.js plays it
// so: at each frame time its camera and morphed vertices are those (tests/gltf/three_playback.mjs).
// Without node, the
// validator package or the test models the tests skip (fail under ANAMORPH_REQUIRE_ALL=1).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "../gltf/gltf_check.h"
#include "anamorph/core/camera.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "cli_run.h"
#include "demo_edit.h"

namespace fs = std::filesystem;
using cli_test::run;
using cli_test::RunResult;

namespace anamorph {
namespace {

const fs::path kBoxTextured = "/usr/share/assimp/models/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb";

// The turntable that TurntableBakeGlb* bake: 12 frames at 6 fps, 320×240, 5° up.
constexpr int kShotFrames = 12;
const char* const kShotArgs = " --frames 12 --polar 5 --size 320x240 --fps 6 --bake-glb ";

// What a player must show at each frame time of that turntable's shot.glb (tests/gltf/
// three_playback.mjs and blender_playback.py read it): the orbit camera, and the mesh as deform_model
// deforms it for that camera (its most displaced vertex, the first and the last of each mesh).
nlohmann::json playback_expectation(const std::string& proj, const std::vector<float>& times, int frames) {
  Model bun;
  bun.meshes = make_demo_model(false).meshes;
  const DeformationField field = build_field(load_project(proj));
  const OrbitParams params = frame_model(bun, {.width = 320, .height = 240});
  const auto vec3 = [](const Eigen::Vector3d& x) { return nlohmann::json{x.x(), x.y(), x.z()}; };
  nlohmann::json out = {{"frames", nlohmann::json::array()}, {"tol", 1e-5}};
  for (int i = 0; i < frames; ++i) {
    const OrbitView v{wrap_angle(deg_to_rad(360.0 * i / frames)), deg_to_rad(5.0)};
    const Camera cam = make_orbit_camera(v, params);
    const Model deformed = deform_model(field, FieldView(v, cam.eye()), bun);
    nlohmann::json f = {{"t", times.at(static_cast<size_t>(i))},
                        {"eye", vec3(cam.eye())},
                        {"forward", vec3(cam.R.transpose() * Eigen::Vector3d(0, 0, 1))},
                        {"up", vec3(cam.R.transpose() * Eigen::Vector3d(0, -1, 0))},
                        {"vertices", nlohmann::json::array()}};
    for (size_t m = 0; m < bun.meshes.size(); ++m) {
      const auto& dv = deformed.meshes[m].vertices;
      Eigen::Index far = 0;
      (dv - bun.meshes[m].vertices).rowwise().norm().maxCoeff(&far);
      for (Eigen::Index k : {far, Eigen::Index{0}, dv.rows() - 1})
        f["vertices"].push_back({m, k, dv(k, 0), dv(k, 1), dv(k, 2)});
    }
    out["frames"].push_back(f);
  }
  return out;
}

class CliGltf : public cli_test::CliTest {
 protected:
  // A demo-mesh project with one layer: the left ear pulled 20 px to the right from the front (the
  // pipeline test's edit). False (the test skips) without headless GL.
  bool make_project(const std::string& proj) {
    EXPECT_EQ(run("new demo-mesh -o " + proj).code, 0);
    cli_test::write_ear_pull_handles(path("h.json"));
    const RunResult r = run(
        "edit " + proj + " --add-layer --view 0,0 --size 200x200 --width 20,20 --handles " + path("h.json"));
    if (no_gl(r)) {
      no_gl_ = r.out;
      return false;
    }
    EXPECT_EQ(r.code, 0) << r.out;
    return r.code == 0;
  }
  std::string no_gl_;
};

#define MAKE_PROJECT_OR_SKIP(proj)                                            \
  do {                                                                        \
    if (!make_project(proj)) {                                                \
      if (!no_gl_.empty()) GTEST_SKIP() << "no headless GL here: " << no_gl_; \
      FAIL() << "cannot make the project";                                    \
    }                                                                         \
  } while (0)

TEST_F(CliGltf, ConvertDemoMeshToGlbIsValid) {
  const RunResult r = run("convert demo-mesh " + path("bun.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GLTF_VALID(path("bun.glb"));
}

TEST_F(CliGltf, ConvertDemoMeshToGltfIsValid) {
  const RunResult r = run("convert demo-mesh " + path("bun.gltf"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(path("bun.bin")));
  EXPECT_GLTF_VALID(path("bun.gltf"));
}

TEST_F(CliGltf, ConvertTexturedBoxIsValid) {
  if (!fs::exists(kBoxTextured)) {
    const std::string why =
        kBoxTextured.string() + " is absent (scripts/packages-test.txt: assimp-testmodels)";
    if (gltf_check::require_all()) FAIL() << why;
    GTEST_SKIP() << why;
  }
  for (const char* out : {"box.glb", "box.gltf"}) {
    const RunResult r = run("convert " + kBoxTextured.string() + " " + path(out));
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_GLTF_VALID(path(out));
  }
  EXPECT_TRUE(fs::exists(path("box_texture.png")));  // the .gltf's texture beside it
}

// glTF requires unit normals: a file's zero normal is written as the vertex's face normal.
TEST_F(CliGltf, ZeroNormalIsWrittenAsTheFaceNormal) {
  {
    std::ofstream s(path("z.ply"));
    s << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "property float nx\nproperty float ny\nproperty float nz\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n0 0 0 0 0 0\n1 0 0 0 0 1\n0 1 0 0 0 2\n3 0 1 "
         "2\n";
  }
  const RunResult r = run("convert " + path("z.ply") + " " + path("z.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  const gltf_check::Glb g = gltf_check::read_glb(path("z.glb"));
  const std::vector<float> n =
      gltf_check::read_floats(g, g.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"].get<int>());
  ASSERT_EQ(n.size(), 9u);
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(Eigen::Vector3f(n[3 * k], n[3 * k + 1], n[3 * k + 2]), Eigen::Vector3f(0, 0, 1));
  EXPECT_GLTF_VALID(path("z.glb"));
}

TEST_F(CliGltf, BakeExportWebAndTurntableGlbAreValid) {
  const std::string proj = path("p.anamorph.json");
  MAKE_PROJECT_OR_SKIP(proj);
  RunResult r = run("bake " + proj + " --view 0,0 -o " + path("front.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GLTF_VALID(path("front.glb"));

  r = run("export-web " + proj + " -o " + path("web") + " --web-dir " + ANAMORPH_SOURCE_DIR + "/web");
  if (r.code != 0 && r.out.find("node_modules") != std::string::npos && !gltf_check::require_all())
    GTEST_SKIP() << "export-web needs web/node_modules: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GLTF_VALID(path("web/model.glb"));

  r = run("turntable " + proj + " --frames 8 --bake-glb " + path("shot.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GLTF_VALID(path("shot.glb"));
}

TEST_F(CliGltf, TurntableBakeGlbHoldsTheOrbitAndTheDeformedMesh) {
  const std::string proj = path("p.anamorph.json");
  MAKE_PROJECT_OR_SKIP(proj);
  const int frames = kShotFrames;
  const RunResult r = run("turntable " + proj + kShotArgs + path("shot.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(path("shot.mp4")));
  const gltf_check::Glb g = gltf_check::read_glb(path("shot.glb"));
  const auto& doc = g.doc;

  // What the turntable renders: the orbit cameras, the field evaluated from each camera's eye.
  const Project p = load_project(proj);
  Model bun;
  bun.meshes = make_demo_model(false).meshes;
  const DeformationField field = build_field(p);
  const OrbitParams params = frame_model(bun, {.width = 320, .height = 240});
  const auto& anim = doc["animations"][0];
  std::map<std::string, std::vector<float>> out;
  for (const auto& ch : anim["channels"])
    out[ch["target"]["path"]] =
        gltf_check::read_floats(g, anim["samplers"][ch["sampler"].get<int>()]["output"]);
  const std::vector<float> times = gltf_check::read_floats(g, anim["samplers"][0]["input"]);
  ASSERT_EQ(times.size(), static_cast<size_t>(frames));
  EXPECT_FLOAT_EQ(times[3], 0.5f);  // 6 fps
  ASSERT_EQ(bun.meshes.size(), doc["meshes"][0]["primitives"].size());
  size_t moved_frames = 0;
  for (int i = 0; i < frames; ++i) {
    const OrbitView v{wrap_angle(deg_to_rad(360.0 * i / frames)), deg_to_rad(5.0)};
    const Camera cam = make_orbit_camera(v, params);
    const Eigen::Vector3d eye(out["translation"][3 * i], out["translation"][3 * i + 1],
                              out["translation"][3 * i + 2]);
    EXPECT_LT((eye - cam.eye()).norm(), 1e-5) << "frame " << i;
    const Eigen::Quaterniond q(out["rotation"][4 * i + 3], out["rotation"][4 * i], out["rotation"][4 * i + 1],
                               out["rotation"][4 * i + 2]);
    EXPECT_LT(
        (q.normalized() * Eigen::Vector3d(0, 0, -1) - cam.R.transpose() * Eigen::Vector3d(0, 0, 1)).norm(),
        1e-5)
        << "frame " << i;
    const Model deformed = deform_model(field, FieldView(v, cam.eye()), bun);
    bool moved = false;
    for (size_t m = 0; m < bun.meshes.size(); ++m) {
      const auto& prim = doc["meshes"][0]["primitives"][m];
      const std::vector<float> d = gltf_check::read_floats(g, prim["targets"][i]["POSITION"]);
      const TriMesh& rest = bun.meshes[m];
      ASSERT_EQ(d.size(), static_cast<size_t>(rest.vertices.size()));
      for (size_t c = 0; c < d.size(); ++c) {
        const float want = deformed.meshes[m].vertices.data()[c];
        ASSERT_NEAR(rest.vertices.data()[c] + d[c], want, 2e-7f * std::max(1.f, std::abs(want)))
            << "frame " << i << " mesh " << m << " component " << c;
        moved = moved || d[c] != 0.f;
      }
    }
    moved_frames += moved;
    EXPECT_EQ(out["weights"][static_cast<size_t>(i) * frames + i], 1.f);
  }
  // The layer acts about the front and fades behind: some frames move, not all, and those sparsely.
  EXPECT_GT(moved_frames, 0u);
  EXPECT_LT(moved_frames, static_cast<size_t>(frames));
  EXPECT_NEAR(doc["cameras"][0]["perspective"]["aspectRatio"].get<double>(), 320.0 / 240.0, 1e-12);
  EXPECT_NEAR(doc["cameras"][0]["perspective"]["yfov"].get<double>(), deg_to_rad(50.0), 1e-6);

  // three.js (GLTFLoader + AnimationMixer, tests/gltf/three_playback.mjs) plays the same at each t_i.
  std::ofstream(path("expect.json")) << playback_expectation(proj, times, frames);
  EXPECT_NODE_SCRIPT_OK(
      gltf_check::run_node_script("three_playback.mjs",
                                  "--glb '" + path("shot.glb") + "' --expect '" + path("expect.json") + "'"),
      "three.js playback");
}

// Blender's own glTF importer (headless) plays the shot as made: at each frame its camera and the
// evaluated shape keys are the orbit camera and the deformed mesh (tests/gltf/blender_playback.py).
TEST_F(CliGltf, TurntableBakeGlbPlaysInBlender) {
  const std::string blender = ANAMORPH_BLENDER;
  if (blender.empty()) {
    if (gltf_check::require_all()) FAIL() << "blender is not installed (scripts/packages-test.txt: blender)";
    GTEST_SKIP() << "blender is not installed (scripts/packages-test.txt: blender)";
  }
  const std::string proj = path("p.anamorph.json");
  MAKE_PROJECT_OR_SKIP(proj);
  RunResult r = run("turntable " + proj + kShotArgs + path("shot.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  const gltf_check::Glb g = gltf_check::read_glb(path("shot.glb"));
  const std::vector<float> times =
      gltf_check::read_floats(g, g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  std::ofstream(path("expect.json")) << playback_expectation(proj, times, kShotFrames);
  const std::string cmd = "'" + blender + "' -b --factory-startup --python-exit-code 1 -P '" +
                          ANAMORPH_SOURCE_DIR + "/tests/gltf/blender_playback.py' -- --glb '" +
                          path("shot.glb") + "' --expect '" + path("expect.json") + "' --fps 6 2>&1";
  const gltf_check::Validation b = gltf_check::run_command(cmd);
  EXPECT_TRUE(b.ok) << b.output;
  EXPECT_NE(b.output.find("blender_playback: 12 frames, 0 mismatches"), std::string::npos) << b.output;
}

TEST_F(CliGltf, TurntableNeedsAnOutputAndBakeGlbNeedsMeshes) {
  RunResult r = run("new demo:2000 -o " + path("s.anamorph.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("turntable " + path("s.anamorph.json"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("-o OUT and/or --bake-glb"), std::string::npos) << r.out;
  r = run("turntable " + path("s.anamorph.json") + " --bake-glb " + path("s.glb"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("needs a mesh model"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(path("s.glb")));
}

}  // namespace
}  // namespace anamorph
