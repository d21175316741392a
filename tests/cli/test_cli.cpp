// The command line end to end: every subcommand on real (generated) files, and bad input giving one
// clear error line with a non-zero exit.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig_io.h"
#include "cli_run.h"
#include "demo_edit.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

using cli_test::run;
using cli_test::RunResult;

class Cli : public cli_test::CliTest {};

size_t covered(const Image& mask) {
  size_t n = 0;
  for (size_t i = 0; i < mask.data.size(); i += mask.channels) n += mask.data[i] > 128;
  return n;
}

}  // namespace

TEST_F(Cli, HelpAndVersion) {
  EXPECT_EQ(run("--version").code, 0);
  const RunResult r = run("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* sub :
       {"info", "convert", "render", "new", "edit", "bake", "turntable", "demo", "benchmark"})
    EXPECT_NE(r.out.find(sub), std::string::npos) << sub;
  EXPECT_NE(run("render --help").out.find("--view"), std::string::npos);
}

// The version printed is the one CMake's project(VERSION) sets, for the CLI and the studio alike.
TEST_F(Cli, VersionIsTheCMakeProjectVersion) {
  const RunResult r = run("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, std::string("anamorph ") + ANAMORPH_CMAKE_VERSION + "\n");
#ifdef ANAMORPH_STUDIO
  const std::string cmd = std::string(ANAMORPH_STUDIO) + " --version 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (fgets(buf, sizeof buf, p)) out += buf;
  const int status = pclose(p);
  EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 0) << out;
  EXPECT_EQ(out, std::string("anamorph-studio ") + ANAMORPH_CMAKE_VERSION + "\n");
#endif
}

TEST_F(Cli, InfoAndConvertSplats) {
  write_splats_ply(path("s.ply"), make_demo_splats({.splat_count = 500, .sh_degree = 2}));
  RunResult r = run("info " + path("s.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("splats: 500"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sh degree: 2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("format: 3DGS PLY"), std::string::npos) << r.out;
  r = run("convert " + path("s.ply") + " " + path("s.splat"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read_splats(path("s.splat")).size(), 500u);
  r = run("convert " + path("s.ply") + " " + path("s.spz"));
  ASSERT_EQ(r.code, 0) << r.out;
  const SplatCloud spz = read_splats(path("s.spz"));
  EXPECT_EQ(spz.size(), 500u);
  EXPECT_EQ(spz.sh_degree, 2);
  EXPECT_NE(run("info " + path("s.spz")).out.find("format: Niantic SPZ"), std::string::npos);
  // Round trip through the CLI keeps the standard PLY bit-exact.
  ASSERT_EQ(run("convert " + path("s.ply") + " " + path("t.ply")).code, 0);
  std::ifstream a(path("s.ply"), std::ios::binary), b(path("t.ply"), std::ios::binary);
  EXPECT_TRUE(std::equal(std::istreambuf_iterator<char>(a), {}, std::istreambuf_iterator<char>(b)));
}

TEST_F(Cli, ConvertMeshes) {
  ASSERT_EQ(run("convert demo-mesh " + path("bun.obj")).code, 0);
  const RunResult r = run("convert " + path("bun.obj") + " " + path("bun.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Model m = load_model(path("bun.glb"));
  EXPECT_EQ(m.meshes.at(0).faces.rows(), make_demo_mesh().faces.rows());
}

TEST_F(Cli, BadInputIsOneClearLineAndNonZeroExit) {
  struct Case {
    std::string args, expect;
  };
  std::ofstream(path("trunc.ply"))
      << "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n";
  std::ofstream(path("junk.xyz")) << "hello";
  const std::vector<Case> cases = {
      {"info " + path("missing.ply"), "missing.ply"},
      {"info " + path("trunc.ply"), "trunc.ply"},
      {"info " + path("junk.xyz"), "junk.xyz"},
      {"render demo-mesh --view 0,0 --size 0x0 -o " + path("x.png"), "--size"},
      {"render demo-mesh --view 0,100 -o " + path("x.png"), "polar"},
      {"render demo-mesh --view abc -o " + path("x.png"), "--view"},
      {"render demo-mesh --view 0,0 --radius 0 -o " + path("x.png"), "--radius"},
      {"convert demo " + path("x.obj"), "splat"},
      {"convert demo-mesh " + path("x.spz"), "mesh"},
      {"edit " + path("missing.anamorph.json") + " --list", "missing.anamorph.json"},
  };
  for (const auto& c : cases) {
    const RunResult r = run(c.args);
    EXPECT_EQ(r.code, 1) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find("anamorph: error: "), std::string::npos) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.args << "\n" << r.out;
  }
  EXPECT_FALSE(fs::exists(path("x.png")));
  EXPECT_FALSE(fs::exists(path("x.obj")));
}

TEST_F(Cli, RenderWritesImageAndMask) {
  const RunResult r =
      run("render demo-mesh --view 30,10 --size 96x80 -o " + path("a.png") + " --mask " + path("m.png"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  const Image img = read_image(path("a.png")), mask = read_image(path("m.png"), true);
  EXPECT_EQ(img.width, 96);
  EXPECT_EQ(img.height, 80);
  const size_t n = covered(mask);
  EXPECT_GT(n, 96u * 80u / 20);  // the bunny covers a good part of the frame
  EXPECT_LT(n, 96u * 80u / 2);
  // Several views make a contact sheet.
  ASSERT_EQ(run("render demo-mesh --view=-90,0 --view 0,0 --view 90,0 --size 40x40 -o " + path("s.png")).code,
            0);
  EXPECT_EQ(read_image(path("s.png")).width, 120);
}

TEST_F(Cli, ProjectPipelineNewEditRenderBakeTurntable) {
  const std::string proj = path("p.anamorph.json");
  ASSERT_EQ(run("new demo-mesh -o " + proj).code, 0);
  // Pull the left ear tip 20 px to the right, pin the belly, in a 200×200 view from the front.
  const Model bun = make_demo_model(false);
  const OrbitParams params = frame_model(bun, {.width = 200, .height = 200});
  const OrbitView front{0.0, 0.0};
  const Camera cam = make_orbit_camera(front, params);
  const Eigen::Vector2d ear = cam.project(demo_feature_point("left_ear_tip").position.cast<double>() * 0.97);
  cli_test::write_ear_pull_handles(path("h.json"));  // the other parts pinned: the edit stays local
  RunResult r =
      run("edit " + proj + " --add-layer --view 0,0 --size 200x200 --width 20,20 --name ear --handles " +
          path("h.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  const Project p = load_project(proj);
  ASSERT_EQ(p.layers.size(), 1u);
  EXPECT_EQ(p.layers[0].name, "ear");
  ASSERT_EQ(p.layers[0].rig.handles.size(), 6u);
  EXPECT_EQ(p.layers[0].rig.handles[0].translation, Eigen::Vector2d(20, 0));

  // From the front the ear moved: the deformed render differs from the original near the ear only.
  ASSERT_EQ(
      run("render demo-mesh --view 0,0 --size 200x200 --mask " + path("m0.png") + " -o " + path("r0.png"))
          .code,
      0);
  ASSERT_EQ(run("render demo-mesh -p " + proj + " --view 0,0 --size 200x200 --mask " + path("m1.png") +
                " -o " + path("r1.png"))
                .code,
            0);
  const Image m0 = read_image(path("m0.png"), true), m1 = read_image(path("m1.png"), true);
  size_t near_ear = 0, far_away = 0;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      const bool changed = std::abs(int(*m0.pixel(x, y)) - int(*m1.pixel(x, y))) > 128;
      if (!changed) continue;
      (Eigen::Vector2d(x + 0.5, y + 0.5) - ear).norm() < 60 ? ++near_ear : ++far_away;
    }
  EXPECT_GT(near_ear, 50u);
  EXPECT_LT(far_away, near_ear / 10 + 5) << "near the ear " << near_ear;
  // From the side (90° away, width 20°) the edit has faded: the renders agree.
  ASSERT_EQ(
      run("render demo-mesh --view 90,0 --size 200x200 --mask " + path("s0.png") + " -o " + path("x0.png"))
          .code,
      0);
  ASSERT_EQ(run("render demo-mesh -p " + proj + " --view 90,0 --size 200x200 --mask " + path("s1.png") +
                " -o " + path("x1.png"))
                .code,
            0);
  const Image s0 = read_image(path("s0.png"), true), s1 = read_image(path("s1.png"), true);
  EXPECT_EQ(s0.data, s1.data);

  // Bake at the front view: the ear vertices moved right in the image, the count is kept.
  ASSERT_EQ(run("bake " + proj + " --view 0,0 -o " + path("baked.obj")).code, 0);
  const Model baked = load_model(path("baked.obj"));
  ASSERT_EQ(baked.meshes.size(), 1u);
  EXPECT_EQ(baked.meshes[0].faces.rows(), bun.meshes[0].faces.rows());

  // Turntable as a folder of frames and as a GIF.
  r = run("turntable " + proj + " --frames 4 --size 64x64 --side-by-side -o " + path("tt/"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(path("tt/frame_00003.png")));
  EXPECT_EQ(read_image(path("tt/frame_00000.png")).width, 128);
  ASSERT_EQ(run("turntable " + proj + " --frames 3 --size 48x48 -o " + path("t.gif")).code, 0);
  EXPECT_GT(fs::file_size(path("t.gif")), 100u);

  // Layer management.
  r = run("edit " + proj + " --disable 1 --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("off"), std::string::npos) << r.out;
  EXPECT_FALSE(load_project(proj).layers[0].enabled);
  EXPECT_EQ(run("edit " + proj + " --remove-layer 3").code, 1);
  ASSERT_EQ(run("edit " + proj + " --remove-layer 1").code, 0);
  EXPECT_TRUE(load_project(proj).layers.empty());
}

// A Y-down file (as 3DGS scenes trained from COLMAP poses are): the project turns it Y-up for editing
// and a bake with no edit gives the file's splats back bit for bit.
TEST_F(Cli, UpAxisOfAProjectIsUndoneOnBake) {
  const fs::path data = fs::path(ANAMORPH_SHARED_DATA) / "splats" / "donut_fused.ply";
  if (!fs::exists(data)) GTEST_SKIP() << "no shared test data at " << data;
  const std::string proj = path("d.anamorph.json");
  const RunResult n = run("new " + data.string() + " --up -y -o " + proj);
  ASSERT_EQ(n.code, 0) << n.out;
  EXPECT_NE(n.out.find("up axis -y"), std::string::npos) << n.out;
  EXPECT_EQ(load_project(proj).up, UpAxis::kMinusY);
  const RunResult b = run("bake " + proj + " --view 0,0 -o " + path("back.ply"));
  ASSERT_EQ(b.code, 0) << b.out;
  const SplatCloud a = read_splats(data.string()), c = read_splats(path("back.ply"));
  EXPECT_EQ(a.positions, c.positions);
  EXPECT_EQ(a.rotations, c.rotations);
  EXPECT_EQ(a.log_scales, c.log_scales);
  EXPECT_EQ(a.sh_dc, c.sh_dc);
  // Rendering with the project (no layers) equals rendering the file with --up -y, and differs from
  // rendering it as it is stored (upside down).
  const RunResult r1 =
      run("render " + data.string() + " -p " + proj + " --view 0,10 --size 96x96 -o " + path("p.png"));
  if (no_gl(r1)) GTEST_SKIP() << "no headless GL here: " << r1.out;
  ASSERT_EQ(r1.code, 0) << r1.out;
  ASSERT_EQ(run("render " + data.string() + " --up -y --view 0,10 --size 96x96 -o " + path("u.png")).code, 0);
  ASSERT_EQ(run("render " + data.string() + " --view 0,10 --size 96x96 -o " + path("s.png")).code, 0);
  const Image p1 = read_image(path("p.png")), u1 = read_image(path("u.png")), s1 = read_image(path("s.png"));
  EXPECT_EQ(p1.data, u1.data);
  EXPECT_NE(p1.data, s1.data);
  const RunResult bad =
      run("render " + data.string() + " -p " + proj + " --up +z --view 0,0 -o " + path("x.png"));
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("contradicts"), std::string::npos) << bad.out;
  EXPECT_NE(run("new " + data.string() + " --up sideways -o " + path("e.anamorph.json")).code, 0);
}

TEST_F(Cli, DemoRunsTheWholePipeline) {
  const RunResult r = run("demo -o " + path("demo") + " --frames 3 --splats 20000");
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"bun.anamorph.json", "edit1.handles.json", "edit1.rig.png", "contact_sheet.png",
                        "turntable.gif", "bun_front_view.ply"})
    EXPECT_TRUE(fs::exists(path("demo/") + f)) << f;
  EXPECT_EQ(load_project(path("demo/bun.anamorph.json")).layers.size(), 3u);
  EXPECT_EQ(load_project(path("demo/bun.anamorph.json")).model_path,
            "demo:20000");  // reopens this very bunny
  EXPECT_EQ(read_splats(path("demo/bun_front_view.ply")).size(), 20000u);

  // `benchmark` on the demo's project: at the first layer's view that layer acts in full, the timings
  // are positive and ordered, the JSON report says the same, and each layer's memory is its record + rig.
  const std::string proj = path("demo/bun.anamorph.json");
  RunResult b = run("benchmark " + proj + " --frames 3 --threads 1 --json " + path("bench.json"));
  ASSERT_EQ(b.code, 0) << b.out;
  for (const char* line : {"3 layers, ", "active at view 0.0,10.0", "threads: 1",
                           "'big ears (front)': active, weight 1,", "per frame, centres and covariances",
                           "per frame with the SH frame rotation", "the whole model as baked"})
    EXPECT_NE(b.out.find(line), std::string::npos) << line << "\n" << b.out;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(path("bench.json")));
  EXPECT_EQ(j["splats"], 20000);
  EXPECT_GE(j["active_layers"].get<int>(), 1);
  EXPECT_EQ(j["threads"], 1);
  for (const char* k : {"frame", "frame_sh", "bake"}) {
    EXPECT_GT(j[k]["min_ms"].get<double>(), 0.0) << k;
    EXPECT_LE(j[k]["min_ms"].get<double>(), j[k]["median_ms"].get<double>()) << k;
  }
  ASSERT_EQ(j["layer_memory"].size(), 3u);
  for (const auto& l : j["layer_memory"]) EXPECT_GT(l["bytes"].get<double>(), 1e5) << l.dump();
  EXPECT_TRUE(j["layer_memory"][0]["active"].get<bool>());
  EXPECT_EQ(j["layer_memory"][0]["weight"].get<double>(), 1.0);
  // With every layer off nothing acts, and it says so; bad counts and files are one clear error.
  ASSERT_EQ(run("edit " + proj + " --disable 1 --disable 2 --disable 3").code, 0);
  b = run("benchmark " + proj + " --view 0,10 --frames 2");
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_NE(b.out.find("0 active"), std::string::npos) << b.out;
  EXPECT_NE(b.out.find("no layer acts at this view"), std::string::npos) << b.out;
  b = run("benchmark " + proj + " --frames 0");
  EXPECT_EQ(b.code, 1);
  EXPECT_NE(b.out.find("--frames must lie in [1, 100000]"), std::string::npos) << b.out;
  b = run("benchmark " + path("none.anamorph.json"));
  EXPECT_EQ(b.code, 1);
  EXPECT_NE(b.out.find("none.anamorph.json"), std::string::npos) << b.out;
}

TEST_F(Cli, RigAndWarp) {
  RunResult r =
      run("rig demo-mesh --view 0,0 --size 160x160 -o " + path("r.json") + " --preview " + path("r.png"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  const Rig rig = load_rig(path("r.json"));
  EXPECT_EQ(rig.camera.width, 160);
  EXPECT_GT(rig.mesh.triangles.rows(), 100);
  EXPECT_TRUE(rig.handles.empty());
  EXPECT_EQ(read_image(path("r.png")).width, 160);
  // Two handles at mesh vertices: one moved, one pinned.
  const Eigen::Vector2d a = rig.mesh.vertices.row(0).transpose(),
                        b = rig.mesh.vertices.row(rig.mesh.vertices.rows() / 2).transpose();
  {
    std::ofstream s(path("h.json"));
    s << "{\"handles\": [{\"at\": [" << a.x() << ", " << a.y()
      << "], \"translate\": [5, -3], \"rotate_deg\": 10},"
      << " {\"at\": [" << b.x() << ", " << b.y() << "]}]}";
  }
  r = run("warp " + path("r.json") + " --handles " + path("h.json") + " -o " + path("w.json") +
          " --preview " + path("w.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Rig warped = load_rig(path("w.json"));
  ASSERT_EQ(warped.handles.size(), 2u);
  EXPECT_EQ(warped.handles[0].translation, Eigen::Vector2d(5, -3));
  EXPECT_NEAR(warped.handles[0].rotation, 10.0 * 3.14159265358979 / 180.0, 1e-12);
  EXPECT_EQ(warped.weights.rows(), warped.mesh.vertices.rows());
  EXPECT_TRUE(fs::exists(path("w.png")));
  // Nothing in the depth range: the silhouette is empty, a clear error and no rig file.
  r = run("rig demo-mesh --view 0,0 --size 160x160 --depth-range 100,200 -o " + path("empty.json"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("anamorph: error: "), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(path("empty.json")));
}
