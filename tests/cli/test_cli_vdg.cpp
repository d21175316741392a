// `anamorph edit --blend vdg` and the VDG identity view options end to end: set in the project, listed,
// and a baked VDG edit gone far from its key view (no GL needed: the project is written directly).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include "anamorph/io/model_io.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

using cli_test::run;
using cli_test::RunResult;

// The demo mesh with one layer seen from the front that drags the middle of a disc sideways.
void write_project(const std::string& path) {
  const OrbitParams cam{.radius = 3.0, .width = 200, .height = 200};
  Image mask(cam.width, cam.height, 1, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if ((x - 100.0) * (x - 100.0) + (y - 100.0) * (y - 100.0) < 85.0 * 85.0) *mask.pixel(x, y) = 255;
  Project p;
  p.model_path = "demo-mesh";
  ProjectLayer l;
  l.name = "drag";
  l.rig = build_rig(mask, {0.0, 0.0}, cam, {{100.5, 100.5}, {100.5, 25.5}, {100.5, 175.5}});
  l.rig.handles[0].translation = {25.0, 0.0};
  p.layers.push_back(l);
  save_project(path, p);
}

double max_vertex_gap(const Model& a, const Model& b) {
  EXPECT_EQ(a.meshes.size(), 1u);
  EXPECT_EQ(b.meshes.size(), 1u);
  if (a.meshes.size() != 1 || b.meshes.size() != 1) return -1;
  return (a.meshes[0].vertices - b.meshes[0].vertices).cwiseAbs().maxCoeff();
}

}  // namespace

TEST(CliVdg, EditSetsTheBlendAndIdentityViewsAndBakesFadeOut) {
  const fs::path dir = fs::temp_directory_path() / ("anamorph_cli_vdg_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string proj = (dir / "p.anamorph.json").string();
  const auto file = [&](const char* name) { return (dir / name).string(); };
  write_project(proj);

  RunResult r =
      run("edit " + proj + " --blend vdg --add-identity-view 180,0 --add-identity-view -90,45 --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("blend: vdg"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("vdg identity views: automatic on (8), set 2 180,0 -90,45"), std::string::npos)
      << r.out;
  Project p = load_project(proj);
  EXPECT_EQ(p.blend, BlendMode::kVdg);
  ASSERT_EQ(p.vdg.identity_views_deg.size(), 2u);
  EXPECT_EQ(p.vdg.identity_views_deg[1], Eigen::Vector2d(-90, 45));

  // At the key view the edit acts; 90° away it is gone: the bake equals the bake without the layer.
  ASSERT_EQ(run("bake " + proj + " --view 0,0 -o " + file("key.obj")).code, 0);
  ASSERT_EQ(run("bake " + proj + " --view 90,0 -o " + file("side.obj")).code, 0);
  ASSERT_EQ(run("edit " + proj + " --disable 1").code, 0);
  ASSERT_EQ(run("bake " + proj + " --view 90,0 -o " + file("plain.obj")).code, 0);
  const Model plain = load_model(file("plain.obj"));
  EXPECT_GT(max_vertex_gap(load_model(file("key.obj")), plain), 0.05);
  EXPECT_EQ(max_vertex_gap(load_model(file("side.obj")), plain), 0.0);

  // Automatic views off: only the two set views bound the edit, so from the side it still acts.
  r = run("edit " + proj +
          " --enable 1 --auto-identity-views off --clear-identity-views --add-identity-view 180,0 --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("automatic off (0), set 1 180,0"), std::string::npos) << r.out;
  p = load_project(proj);
  EXPECT_FALSE(p.vdg.auto_identity_views);
  ASSERT_EQ(p.vdg.identity_views_deg.size(), 1u);
  ASSERT_EQ(run("bake " + proj + " --view 90,0 -o " + file("side_off.obj")).code, 0);
  EXPECT_GT(max_vertex_gap(load_model(file("side_off.obj")), plain), 0.01);

  // Bad values: one clear line, non-zero exit, the project untouched.
  const std::string before = project_to_json(load_project(proj));
  r = run("edit " + proj + " --add-identity-view 0,100");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--add-identity-view"), std::string::npos) << r.out;
  EXPECT_NE(run("edit " + proj + " --auto-identity-views maybe").code, 0);
  EXPECT_NE(run("edit " + proj + " --blend additive").code, 0);
  EXPECT_EQ(project_to_json(load_project(proj)), before);
  fs::remove_all(dir);
}
