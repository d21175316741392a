// `anamorph shot` end to end on a demo-mesh project with one layer: a folder of frames named by the
// shot's own frame numbers (--frames A:B), a view-key frame equal bit for bit to `render -p` from the
// same orbit camera, a nerfstudio frame equal to it within rounding, GIF and MP4 output, --bake's
// numbered models equal to `bake` at the same camera, glTF and SuperSplat paths, splat bakes (.ply,
// .spz), and bad paths refused with nothing written.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "../gltf/gltf_check.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using namespace anamorph;
using nlohmann::json;

namespace {

using cli_test::run;
using cli_test::RunResult;

class CliShot : public cli_test::CliTest {
 protected:
  // A demo-mesh project with one layer authored at 20,10 (the image centre pulled right).
  std::string make_project() {
    const std::string proj = path("p.anamorph.json");
    EXPECT_EQ(run("new demo-mesh -o " + proj).code, 0);
    std::ofstream(path("h.json"))
        << R"({"handles": [{"at": [32, 32], "translate": [6, 0]}, {"at": [8, 8]}]})";
    const RunResult r = run(
        "edit " + proj + " --add-layer --view 20,10 --size 64x64 --width 30,30 --handles " + path("h.json"));
    EXPECT_EQ(r.code, 0) << r.out;
    return proj;
  }
  // Our keyframe file: a view key at t = 0 (view 20,10 about the framed target), moving on to 60,10.
  std::string write_path(const OrbitParams& framed) {
    json keys = json::array();
    const json target = {framed.target.x(), framed.target.y(), framed.target.z()};
    keys.push_back(
        {{"t", 0}, {"view", {20, 10}}, {"radius", framed.radius}, {"target", target}, {"fov", 50}});
    keys.push_back(
        {{"t", 1}, {"view", {60, 10}}, {"radius", framed.radius}, {"target", target}, {"fov", 50}});
    const std::string p = path("path.json");
    std::ofstream(p) << json({{"fps", 8}, {"keys", keys}}).dump();
    return p;
  }
  static std::string xyz(const Eigen::Vector3d& p) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", p.x(), p.y(), p.z());
    return buf;
  }
  static std::string num(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
  }
  static double mean_abs_diff(const Image& a, const Image& b) {
    EXPECT_EQ(a.data.size(), b.data.size());
    double s = 0;
    for (size_t i = 0; i < a.data.size() && i < b.data.size(); ++i)
      s += std::abs(int(a.data[i]) - int(b.data[i]));
    return a.data.empty() ? 0 : s / static_cast<double>(a.data.size());
  }
};

OrbitParams demo_framing() { return frame_model(make_demo_model(false), {.width = 64, .height = 64}); }

}  // namespace

TEST_F(CliShot, FramesMatchRenderAndTheirNumbers) {
  const std::string proj = make_project();
  const OrbitParams framed = demo_framing();
  const std::string p = write_path(framed);
  RunResult r =
      run("shot " + proj + " --path " + p + " --size 64x64 --frames 0:2 --field cpu -o " + path("all/"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("shot " + proj + " --path " + p + " --size 64x64 --frames 5:7 --field cpu -o " + path("chunk/"));
  ASSERT_EQ(r.code, 0) << r.out;
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(path("chunk"))) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"frame_0005.png", "frame_0006.png", "frame_0007.png"}));
  EXPECT_EQ(std::distance(fs::directory_iterator(path("all")), fs::directory_iterator{}), 3);

  // Frame 0 is the view key: bit for bit `render -p` at that orbit camera.
  r = run("render demo-mesh -p " + proj + " --view 20,10 --size 64x64 --field cpu --target " +
          xyz(framed.target) + " --radius " + num(framed.radius) + " -o " + path("r.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Image frame0 = read_image(path("all/frame_0000.png"));
  const Image rendered = read_image(path("r.png"));
  EXPECT_LT(mean_abs_diff(frame0, rendered), 0.05);
  // The deformation acts: the frame differs from the undeformed model's.
  r = run("render demo-mesh --view 20,10 --size 64x64 --target " + xyz(framed.target) + " --radius " +
          num(framed.radius) + " -o " + path("rest.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GT(mean_abs_diff(frame0, read_image(path("rest.png"))), 0.2);
  // The last frame (t = 1 s, frame 8) is the second key: 60,10.
  r = run("shot " + proj + " --path " + p + " --size 64x64 --frames 8 --field cpu -o " + path("last/"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("render demo-mesh -p " + proj + " --view 60,10 --size 64x64 --field cpu --target " +
          xyz(framed.target) + " --radius " + num(framed.radius) + " -o " + path("r60.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_LT(mean_abs_diff(read_image(path("last/frame_0008.png")), read_image(path("r60.png"))), 0.05);
  // Out of range: the shot has frames 0:8.
  r = run("shot " + proj + " --path " + p + " --size 64x64 --frames 5:9 -o " + path("bad/"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("outside the shot's frames 0:8"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(path("bad")));
}

TEST_F(CliShot, ViewKeyIsBitIdenticalToRenderP) {
  const std::string proj = make_project();
  const OrbitParams framed = demo_framing();
  // The radius and target as the text both commands read, so both cameras are built from equal numbers.
  const std::string rs = "2.5";
  json keys = json::array();
  keys.push_back({{"t", 0},
                  {"view", {20, 10}},
                  {"radius", 2.5},
                  {"target", {framed.target.x(), framed.target.y(), framed.target.z()}}});
  std::ofstream(path("still.json")) << json({{"keys", keys}}).dump();
  RunResult r =
      run("shot " + proj + " --path " + path("still.json") + " --size 64x64 --field cpu -o " + path("s/"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("render demo-mesh -p " + proj + " --view 20,10 --size 64x64 --field cpu --target " +
          xyz(framed.target) + " --radius " + rs + " -o " + path("r.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Image a = read_image(path("s/frame_0000.png")), b = read_image(path("r.png"));
  ASSERT_EQ(a.width, b.width);
  EXPECT_TRUE(a.data == b.data) << "mean |diff| " << mean_abs_diff(a, b);
}

TEST_F(CliShot, NerfstudioPathGifMp4AndBake) {
  const std::string proj = make_project();
  const OrbitParams framed = demo_framing();
  // A nerfstudio path: frame 0 the orbit camera at 20,10 (OpenGL axes), frame 1 at 40,10.
  json frames = json::array();
  for (double az : {20.0, 40.0}) {
    const Camera cam = make_orbit_camera({deg_to_rad(az), deg_to_rad(10)}, framed);
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = cam.R.transpose() * Eigen::Vector3d(1, -1, -1).asDiagonal();
    m.topRightCorner<3, 1>() = cam.eye();
    json flat = json::array();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) flat.push_back(m(i, j));
    frames.push_back({{"camera_to_world", flat}, {"fov", 50}, {"aspect", 1}});
  }
  std::ofstream(path("camera_path.json")) << json({{"render_width", 64},
                                                   {"render_height", 64},
                                                   {"fps", 12},
                                                   {"seconds", 2.0 / 12},
                                                   {"camera_path", frames}})
                                                 .dump();
  RunResult r =
      run("shot " + proj + " --path " + path("camera_path.json") + " --field cpu -o " + path("ns/"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("64x64"), std::string::npos) << r.out;  // the path's render size
  r = run("render demo-mesh -p " + proj + " --view 20,10 --size 64x64 --field cpu --target " +
          xyz(framed.target) + " --radius " + num(framed.radius) + " -o " + path("r.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_LT(mean_abs_diff(read_image(path("ns/frame_0000.png")), read_image(path("r.png"))), 0.05);

  for (const char* out : {"shot.gif", "shot.mp4"}) {
    r = run("shot " + proj + " --path " + path("camera_path.json") + " --side-by-side -o " + path(out));
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_TRUE(fs::exists(path(out))) << out;
    EXPECT_GT(fs::file_size(path(out)), 100u) << out;
  }
  std::ifstream gif(path("shot.gif"), std::ios::binary);
  char magic[6] = {};
  gif.read(magic, 6);
  EXPECT_EQ(std::string(magic, 6), "GIF89a");
}

TEST_F(CliShot, BakeWritesNumberedDeformedModels) {
  const std::string proj = make_project();
  const OrbitParams framed = demo_framing();
  const std::string p = write_path(framed);
  // Baking needs no GL.
  RunResult r = run("shot " + proj + " --path " + p + " --frames 0:1 --bake " + path("bake/"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(path("bake/frame_0000.obj")));
  EXPECT_TRUE(fs::exists(path("bake/frame_0001.obj")));
  // The mesh's shot also as one animated glTF (io/shot_gltf.h's tests check its content).
  EXPECT_TRUE(fs::exists(path("bake/shot.glb")));
  int models = 0;  // (an OBJ may come with its .mtl)
  for (const auto& e : fs::directory_iterator(path("bake"))) models += e.path().extension() == ".obj";
  EXPECT_EQ(models, 2);
  r = run("bake " + proj + " --view 20,10 --target " + xyz(framed.target) + " --radius " +
          num(framed.radius) + " -o " + path("b.obj"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Model shot0 = load_model(path("bake/frame_0000.obj")), baked = load_model(path("b.obj"));
  const Model rest = make_demo_model(false);
  ASSERT_EQ(shot0.meshes.size(), 1u);
  ASSERT_EQ(shot0.meshes[0].vertices.rows(), baked.meshes[0].vertices.rows());
  EXPECT_LT((shot0.meshes[0].vertices - baked.meshes[0].vertices).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT((shot0.meshes[0].vertices - rest.meshes[0].vertices).cwiseAbs().maxCoeff(), 1e-3);  // it moved
  r = run("shot " + proj + " --path " + p + " --frames 0:0 --bake " + path("bad/") + " --bake-format spz");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--bake-format spz: a mesh model bakes to"), std::string::npos) << r.out;
  // The shot.glb passes the Khronos validator (skips where node or the validator is missing).
  EXPECT_GLTF_VALID(path("bake/shot.glb"));
}

TEST_F(CliShot, BadPathsAreOneLineAndWriteNothing) {
  const std::string proj = make_project();
  std::ofstream(path("bad.json"))
      << R"({"fps": 24, "keys": [{"t": 0, "position": [0, 0, 3], "target": [0, 0, 0]},
      {"t": 0, "position": [1, 0, 3], "target": [0, 0, 0]}]})";
  RunResult r = run("shot " + proj + " --path " + path("bad.json") + " -o " + path("out/"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("anamorph: error: camera path '" + path("bad.json") + "': key 1: times must increase"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(path("out")));
  std::ofstream(path("what.json")) << R"({"frames": []})";
  r = run("shot " + proj + " --path " + path("what.json") + " -o " + path("out.gif"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("unknown format"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(path("out.gif")));
  r = run("shot " + proj + " --path " + path("missing.json") + " -o " + path("out.gif"));
  EXPECT_EQ(r.code, 1);
  r = run("shot " + proj + " --path " + path("bad.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("give -o"), std::string::npos) << r.out;
}

// A glTF still camera and a SuperSplat track whose first key is the orbit camera at 20,10 render as
// `render -p` does there (to rounding: their poses come through other axes).
TEST_F(CliShot, GltfAndSuperSplatPathsRenderAsRenderP) {
  const std::string proj = make_project();
  const OrbitParams framed = demo_framing();
  const Camera cam = make_orbit_camera({deg_to_rad(20), deg_to_rad(10)}, framed);
  const Eigen::Quaterniond q(Eigen::Matrix3d(cam.R.transpose() * Eigen::Vector3d(1, -1, -1).asDiagonal()));
  const Eigen::Vector3d e = cam.eye(), t = framed.target;
  const json gltf = {
      {"asset", {{"version", "2.0"}}},
      {"nodes",
       {{{"camera", 0}, {"translation", {e.x(), e.y(), e.z()}}, {"rotation", {q.x(), q.y(), q.z(), q.w()}}}}},
      {"cameras", {{{"type", "perspective"}, {"perspective", {{"yfov", framed.fov_y}, {"znear", 0.01}}}}}}};
  std::ofstream(path("cam.gltf")) << gltf.dump();
  const json track = {{"name", "cameraAnim"},
                      {"duration", 1},
                      {"frameRate", 4},
                      {"interpolation", "spline"},
                      {"smoothness", 1},
                      {"keyframes",
                       {{"times", {0, 4}},
                        {"values",
                         {{"position", {e.x(), e.y(), e.z(), e.x() + 1, e.y(), e.z()}},
                          {"target", {t.x(), t.y(), t.z(), t.x(), t.y(), t.z()}},
                          {"fov", {50, 50}}}}}}};
  std::ofstream(path("settings.json")) << json({{"animTracks", {track}}}).dump();
  RunResult r = run("render demo-mesh -p " + proj + " --view 20,10 --size 64x64 --field cpu --target " +
                    xyz(t) + " --radius " + num(framed.radius) + " -o " + path("r.png"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  const Image want = read_image(path("r.png"));
  for (const char* file : {"cam.gltf", "settings.json"}) {
    const std::string dir = path(std::string(file) + ".frames/");
    r = run("shot " + proj + " --path " + path(file) + " --size 64x64 --frames 0 --field cpu -o " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_LT(mean_abs_diff(read_image(dir + "frame_0000.png"), want), 0.05) << file;
  }
  // The project's up axis is the path's: another one is refused.
  r = run("shot " + proj + " --path " + path("cam.gltf") + " --up +z -o " + path("z/"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("contradicts the project's up axis"), std::string::npos) << r.out;
}

// Splats bake to .ply (default) or .spz, numbered by the shot's frames.
TEST_F(CliShot, SplatsBakeToPlyAndSpz) {
  const std::string proj = path("s.anamorph.json");
  ASSERT_EQ(run("new demo:2000 -o " + proj).code, 0);
  std::ofstream(path("p.json"))
      << R"({"fps": 2, "keys": [{"t": 0, "view": [0, 0]}, {"t": 1, "view": [40, 0]}]})";
  RunResult r = run("shot " + proj + " --path " + path("p.json") + " --frames 1:2 --bake " + path("ply/"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(path("ply/frame_0001.ply")));
  EXPECT_TRUE(fs::exists(path("ply/frame_0002.ply")));
  EXPECT_FALSE(fs::exists(path("ply/shot.glb")));  // splats: no shot.glb
  r = run("shot " + proj + " --path " + path("p.json") + " --frames 0 --bake " + path("spz/") +
          " --bake-format spz");
  ASSERT_EQ(r.code, 0) << r.out;
  const Model m = load_model(path("spz/frame_0000.spz"));
  EXPECT_EQ(m.splats.size(), 2000u);
}
