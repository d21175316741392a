// The orbit camera options of the command line (--target, --radius, --fov on render, rig, edit, bake,
// turntable; --up on rig and warp): parsed by one parser with clear errors, taken as given, kept by a
// layer, allowed inside the model; and the same file shows the same upright in rig/warp as in render.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/model/up_axis.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig_io.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

using cli_test::run;
using cli_test::RunResult;

class CliCamera : public cli_test::CliTest {};

std::string xyz(const Eigen::Vector3d& p) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", p.x(), p.y(), p.z());
  return buf;
}

// A handle script: the image centre pulled 6 px right, a corner pinned.
void write_handles(const std::string& file, int size) {
  std::ofstream(file) << "{\"handles\": [{\"at\": [" << size / 2 << ", " << size / 2
                      << "], \"translate\": [6, 0]}, {\"at\": [" << size / 8 << ", " << size / 8 << "]}]}";
}

}  // namespace

// Every command that takes a view refuses a bad --target, --radius or --fov with one line naming the
// option, exit 1, and writes nothing (the errors come before any rendering: no GL needed).
TEST_F(CliCamera, BadCameraOptionsAreOneClearError) {
  const std::string proj = path("p.anamorph.json");
  ASSERT_EQ(run("new demo-mesh -o " + proj).code, 0);
  write_handles(path("h.json"), 64);
  const std::string out = path("out.png");
  const std::vector<std::string> commands = {
      "render demo-mesh --view 0,0 --size 64x64 -o " + out,
      "rig demo-mesh --view 0,0 --size 64x64 -o " + out,
      "edit " + proj + " --add-layer --view 0,0 --size 64x64 --handles " + path("h.json"),
      "bake " + proj + " --view 0,0 -o " + path("out.obj"),
      "turntable " + proj + " --frames 2 --size 32x32 -o " + path("out.gif"),
  };
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"--target 1,2", "--target"},     {"--target a,b,c", "--target"}, {"--target nan,0,0", "--target"},
      {"--target 1,2,3,4", "--target"}, {"--radius 0", "--radius"},     {"--radius=-1", "--radius"},
      {"--radius nan", "--radius"},     {"--radius inf", "--radius"},   {"--fov 0", "--fov"},
      {"--fov 180", "--fov"},
  };
  const std::string before = project_to_json(load_project(proj));
  for (const auto& c : commands)
    for (const auto& [opt, name] : bad) {
      const RunResult r = run(c + " " + opt);
      EXPECT_EQ(r.code, 1) << c << " " << opt << "\n" << r.out;
      EXPECT_NE(r.out.find("anamorph: error: "), std::string::npos) << c << " " << opt << "\n" << r.out;
      EXPECT_NE(r.out.find(name), std::string::npos) << c << " " << opt << "\n" << r.out;
    }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(path("out.obj")));
  EXPECT_FALSE(fs::exists(path("out.gif")));
  EXPECT_EQ(project_to_json(load_project(proj)), before);  // no layer was added
}

// --target and --radius are taken as given: the framed camera passed explicitly renders the same
// image as the default, another target another one; a rig and a layer keep the camera they were
// made with.
TEST_F(CliCamera, TargetAndRadiusAreTakenAndKept) {
  const Model bun = make_demo_model(false);
  const OrbitParams framed = frame_model(bun, {.fov_deg = 40, .width = 96, .height = 96});
  RunResult r = run("render demo-mesh --view 20,10 --size 96x96 --fov 40 -o " + path("a.png"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  char radius[64];
  std::snprintf(radius, sizeof radius, "%.17g", framed.radius);
  ASSERT_EQ(run("render demo-mesh --view 20,10 --size 96x96 --fov 40 --target " + xyz(framed.target) +
                " --radius " + radius + " -o " + path("b.png"))
                .code,
            0);
  const Eigen::Vector3d ear = demo_feature_point("left_ear_tip").position.cast<double>();
  ASSERT_EQ(
      run("render demo-mesh --view 20,10 --size 96x96 --fov 40 --target " + xyz(ear) + " -o " + path("c.png"))
          .code,
      0);
  EXPECT_EQ(read_image(path("a.png")).data, read_image(path("b.png")).data);
  EXPECT_NE(read_image(path("a.png")).data, read_image(path("c.png")).data);

  r = run("rig demo-mesh --view 20,10 --size 96x96 --target " + xyz(ear) + " --radius 1.5 -o " +
          path("r.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Rig rig = load_rig(path("r.json"));
  EXPECT_LT((rig.camera.target - ear).norm(), 1e-12);
  EXPECT_EQ(rig.camera.radius, 1.5);

  const std::string proj = path("p.anamorph.json");
  ASSERT_EQ(run("new demo-mesh -o " + proj).code, 0);
  write_handles(path("h.json"), 96);
  r = run("edit " + proj + " --add-layer --view 20,10 --size 96x96 --target " + xyz(ear) +
          " --radius 1.5 --handles " + path("h.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Project p = load_project(proj);
  ASSERT_EQ(p.layers.size(), 1u);
  EXPECT_LT((p.layers[0].rig.camera.target - ear).norm(), 1e-12);
  EXPECT_EQ(p.layers[0].rig.camera.radius, 1.5);
  // The project reloads and saves byte-identically with its layer's target.
  EXPECT_EQ(project_to_json(project_from_json(project_to_json(p))), project_to_json(p));
  // Bake and turntable take the camera options too.
  ASSERT_EQ(
      run("bake " + proj + " --view 20,10 --target " + xyz(ear) + " --radius 1.5 -o " + path("b.obj")).code,
      0);
  ASSERT_EQ(run("turntable " + proj + " --frames 2 --size 32x32 --target " + xyz(ear) + " --radius 2 -o " +
                path("t/"))
                .code,
            0);
  EXPECT_TRUE(fs::exists(path("t/frame_00001.png")));
}

// Two copies of a cloud, the second moved by `offset` (every array stacked).
SplatCloud two_copies(const SplatCloud& a, const Eigen::Vector3f& offset) {
  SplatCloud s;
  const auto n = static_cast<Eigen::Index>(a.size());
  s.resize(2 * a.size(), a.sh_degree, a.normals.rows() > 0);
  s.positions << a.positions, a.positions.rowwise() + offset.transpose();
  s.log_scales << a.log_scales, a.log_scales;
  s.rotations << a.rotations, a.rotations;
  s.opacity_logits << a.opacity_logits, a.opacity_logits;
  s.sh_dc << a.sh_dc, a.sh_dc;
  if (a.sh_rest.cols() > 0) s.sh_rest << a.sh_rest, a.sh_rest;
  if (a.normals.rows() > 0) s.normals << a.normals, a.normals;
  EXPECT_EQ(s.positions.rows(), 2 * n);
  return s;
}

// The camera inside the scene's bounds (once refused: "puts the camera inside the model"): a scene of
// two bunnies 4 apart, the camera between them looking at the first, the second behind it. rig, edit,
// render and bake work; the baked scene is finite, the bunny behind the camera has not moved by a bit,
// the one in front has.
TEST_F(CliCamera, CameraInsideTheScene) {
  Model scene;
  scene.splats = two_copies(make_demo_splats({.splat_count = 10000}), Eigen::Vector3f(0, 0, 4));
  save_model(path("two.ply"), scene);
  const std::string model = path("two.ply"),
                    cam = " --view 0,0 --size 96x96 --fov 70 --target 0,0,0 --radius 2";
  const Eigen::Vector3f eye(0, 0, 2);
  ASSERT_LT((eye - scene.bounds().center()).norm(), scene.bounds().radius());  // inside its bounding sphere
  RunResult r = run("rig " + model + cam + " -o " + path("r.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(load_rig(path("r.json")).camera.radius, 2.0);
  const std::string proj = path("p.anamorph.json");
  ASSERT_EQ(run("new " + model + " -o " + proj).code, 0);
  write_handles(path("h.json"), 96);
  r = run("edit " + proj + " --add-layer" + cam + " --handles " + path("h.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("render " + model + " -p " + proj + " --field cpu" + cam + " -o " + path("in.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("bake " + proj + " --view 0,0 --fov 70 --target 0,0,0 --radius 2 -o " + path("b.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Model baked = load_model(path("b.ply"));
  ASSERT_EQ(baked.splats.size(), scene.splats.size());
  EXPECT_TRUE(baked.splats.positions.allFinite());
  EXPECT_TRUE(baked.splats.rotations.allFinite());
  EXPECT_TRUE(baked.splats.log_scales.allFinite());
  const Eigen::Index n = static_cast<Eigen::Index>(scene.splats.size() / 2);
  EXPECT_EQ(baked.splats.positions.bottomRows(n), scene.splats.positions.bottomRows(n));  // behind: identity
  EXPECT_GT(
      (baked.splats.positions.topRows(n) - scene.splats.positions.topRows(n)).rowwise().norm().maxCoeff(),
      1e-3);  // in front: the edit acts
}

// `rig --up` and `warp --up` turn the file as `render --up` and `new --up` do: a Y-down copy of the
// bunny rigged with --up -y gives the rig of the bunny itself, and the warp preview the same image.
TEST_F(CliCamera, RigAndWarpTakeUp) {
  Model flipped = make_demo_model(false);
  from_y_up(flipped, UpAxis::kMinusY);
  save_model(path("down.obj"), flipped);
  ASSERT_EQ(run("convert demo-mesh " + path("up.obj")).code, 0);
  RunResult r = run("rig " + path("up.obj") + " --view 0,0 --size 96x96 -o " + path("a.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_EQ(run("rig " + path("down.obj") + " --up -y --view 0,0 --size 96x96 -o " + path("b.json")).code, 0);
  ASSERT_EQ(run("rig " + path("down.obj") + " --view 0,0 --size 96x96 -o " + path("c.json")).code, 0);
  const Rig a = load_rig(path("a.json")), b = load_rig(path("b.json")), c = load_rig(path("c.json"));
  EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
  EXPECT_FALSE(a.mesh.vertices.rows() == c.mesh.vertices.rows() && a.mesh.vertices == c.mesh.vertices);
  const Eigen::Vector2d at = a.mesh.vertices.row(0).transpose();
  std::ofstream(path("h.json")) << "{\"handles\": [{\"at\": [" << at.x() << ", " << at.y()
                                << "], \"translate\": [4, 2]}]}";
  ASSERT_EQ(run("warp " + path("a.json") + " --handles " + path("h.json") + " -o " + path("a2.json") +
                " --preview " + path("a.png"))
                .code,
            0);
  ASSERT_EQ(run("warp " + path("b.json") + " --up -y --handles " + path("h.json") + " -o " + path("b2.json") +
                " --preview " + path("b.png"))
                .code,
            0);
  ASSERT_EQ(run("warp " + path("b.json") + " --handles " + path("h.json") + " -o " + path("c2.json") +
                " --preview " + path("c.png"))
                .code,
            0);
  EXPECT_EQ(read_image(path("a.png")).data, read_image(path("b.png")).data);
  EXPECT_NE(read_image(path("a.png")).data, read_image(path("c.png")).data);  // without --up: upside down
  r = run("warp " + path("b.json") + " --up sideways --handles " + path("h.json") + " -o " + path("d.json"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_FALSE(fs::exists(path("d.json")));
}
