// `edit --add-layer --pick` with the separating selection (--select grabcut, the default for a pick):
// on a generated scene — a statue on a plinth on a ground plane, a wall behind, one connected
// silhouette — picking the statue moves the statue and leaves every splat of the plinth, the ground
// and the wall bit-identical; `--select connected` (the old behaviour) takes all four and moves the
// plinth too.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "anamorph/io/splat_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/project.h"
#include "cli_run.h"
#include "pick_scenes.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

using cli_test::run;
using cli_test::RunResult;

class CliSelect : public cli_test::CliTest {};

using test::kGround;
using test::kPlinth;
using test::kStatue;
using test::kWall;
using test::statue_scene;
using Scene = test::StatueScene;

// Largest displacement of each part's splats between two bakes.
std::array<double, 4> moved(const Scene& scene, const SplatCloud& before, const SplatCloud& after) {
  std::array<double, 4> m{0, 0, 0, 0};
  for (size_t i = 0; i < scene.part.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const double d = (before.positions.row(k) - after.positions.row(k)).cast<double>().norm();
    m[scene.part[i]] = std::max(m[scene.part[i]], d);
  }
  return m;
}

}  // namespace

TEST_F(CliSelect, PickingTheStatueMovesItAndLeavesPlinthGroundAndWall) {
  const Scene scene = statue_scene();
  write_splats_ply(path("scene.ply"), scene.splats);
  const std::string view = "0,-3", size = "400x400";
  // The pixel of the statue's centre, and one on its upper half for the handle.
  FramingOptions fo;
  fo.width = 400, fo.height = 400;
  Model m;
  m.splats = read_splats(path("scene.ply"));
  const OrbitParams op = frame_model(m, fo);
  const Camera cam = make_orbit_camera(OrbitView{0.0, deg_to_rad(-3.0)}, op);
  const Eigen::Vector2d centre = cam.project(Eigen::Vector3d(0, 0.5, 0.3));
  const Eigen::Vector2d top = cam.project(Eigen::Vector3d(0, 0.65, 0.26));
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.1f,%.1f", centre.x(), centre.y());
  const std::string pick = buf;
  std::snprintf(buf, sizeof buf, R"({"handles": [{"at": [%.1f, %.1f], "translate": [10, 0]}]})", top.x(),
                top.y());
  std::ofstream(path("h.json")) << buf;

  for (const std::string mode : {"grabcut", "connected"}) {
    const std::string proj = path(mode + ".anamorph.json");
    ASSERT_EQ(run("new " + path("scene.ply") + " -o " + proj).code, 0);
    RunResult r = run("bake " + proj + " --view " + view + " -o " + path(mode + "_before.ply"));
    if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
    ASSERT_EQ(r.code, 0) << r.out;
    r = run("edit " + proj + " --add-layer --view " + view + " --size " + size + " --pick " + pick +
            (mode == "connected" ? " --select connected" : "") + " --handles " + path("h.json"));
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_EQ(run("bake " + proj + " --view " + view + " -o " + path(mode + "_after.ply")).code, 0);
    const auto d =
        moved(scene, read_splats(path(mode + "_before.ply")), read_splats(path(mode + "_after.ply")));
    std::printf("%s: max displacement statue %g plinth %g ground %g wall %g\n%s", mode.c_str(), d[kStatue],
                d[kPlinth], d[kGround], d[kWall], r.out.c_str());
    EXPECT_GT(d[kStatue], 0.03) << mode << ": the statue moves";
    const Project p = load_project(proj);
    ASSERT_EQ(p.layers.size(), 1u);
    EXPECT_EQ(p.layers[0].rig.silhouette.region.kind, "pick");
    if (mode == "grabcut") {
      EXPECT_NE(r.out.find("selection (grabcut)"), std::string::npos) << r.out;
      EXPECT_TRUE(p.layers[0].depth.use_range) << "the statue's depth span becomes the layer's range";
      EXPECT_EQ(d[kPlinth], 0.0);
      EXPECT_EQ(d[kGround], 0.0);
      EXPECT_EQ(d[kWall], 0.0);
    } else {
      EXPECT_EQ(r.out.find("selection (grabcut)"), std::string::npos) << r.out;
      EXPECT_GT(d[kPlinth] + d[kWall], 0.01) << "the connected silhouette takes the plinth and wall too";
    }
  }
}

// `--select grabcut` with a lasso: a box around the statue that also takes some of the wall and the
// plinth's top; GrabCut keeps the statue, and the plinth, the wall and the ground stay put.
TEST_F(CliSelect, ALassoAroundTheStatueSelectsIt) {
  const Scene scene = statue_scene();
  write_splats_ply(path("scene.ply"), scene.splats);
  const std::string view = "0,-3";
  FramingOptions fo;
  fo.width = 400, fo.height = 400;
  Model m;
  m.splats = read_splats(path("scene.ply"));
  const Camera cam = make_orbit_camera(OrbitView{0.0, deg_to_rad(-3.0)}, frame_model(m, fo));
  const Eigen::Vector2d lo = cam.project(Eigen::Vector3d(-0.38, 0.88, 0.3)),
                        hi = cam.project(Eigen::Vector3d(0.38, 0.12, 0.3)),
                        top = cam.project({0, 0.65, 0.26});
  char buf[256];
  std::snprintf(buf, sizeof buf, R"({"polygon": [[%.1f, %.1f], [%.1f, %.1f], [%.1f, %.1f], [%.1f, %.1f]]})",
                lo.x(), lo.y(), hi.x(), lo.y(), hi.x(), hi.y(), lo.x(), hi.y());
  std::ofstream(path("lasso.json")) << buf;
  std::snprintf(buf, sizeof buf, R"({"handles": [{"at": [%.1f, %.1f], "translate": [10, 0]}]})", top.x(),
                top.y());
  std::ofstream(path("h.json")) << buf;
  const std::string proj = path("l.anamorph.json");
  ASSERT_EQ(run("new " + path("scene.ply") + " -o " + proj).code, 0);
  RunResult r = run("bake " + proj + " --view " + view + " -o " + path("before.ply"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("edit " + proj + " --add-layer --view " + view + " --size 400x400 --select grabcut --region " +
          path("lasso.json") + " --handles " + path("h.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("selection (grabcut)"), std::string::npos) << r.out;
  ASSERT_EQ(run("bake " + proj + " --view " + view + " -o " + path("after.ply")).code, 0);
  const auto d = moved(scene, read_splats(path("before.ply")), read_splats(path("after.ply")));
  std::printf("lasso: max displacement statue %g plinth %g ground %g wall %g\n%s", d[kStatue], d[kPlinth],
              d[kGround], d[kWall], r.out.c_str());
  EXPECT_GT(d[kStatue], 0.03);
  EXPECT_EQ(d[kGround], 0.0);
  EXPECT_EQ(d[kWall], 0.0);
  EXPECT_EQ(d[kPlinth], 0.0);
}

// A GrabCut pick on a real capture, then a handle on it (the studio's donut session): donut_fused.ply
// (45,624 trained Gaussians, a ring about 0.21 across in the XY plane) with a generated blue ball
// (radius 0.06, 3,000 opaque splats) beside it at (0.25, 0, 0.04). GrabCut's part of the donut used to
// mesh with a zero-area triangle ("BbwSolver: triangle … is degenerate"); the layer must rig and the
// donut move while the ball stays put. Skipped without ../shared/data.
TEST_F(CliSelect, GrabCutPickOfARealCaptureRigs) {
  const fs::path data = fs::path(ANAMORPH_SHARED_DATA) / "splats" / "donut_fused.ply";
  if (!fs::exists(data)) GTEST_SKIP() << "no shared test data at " << data;
  const SplatCloud d = read_splats(data);
  const auto nd = static_cast<Eigen::Index>(d.size());
  const SplatCloud s = test::with_blue_ball(d);  // tests/support/pick_scenes.h
  write_splats_ply(path("scene.ply"), s);
  Model m;
  m.splats = read_splats(path("scene.ply"));
  FramingOptions fo;
  fo.width = fo.height = 400;
  const Camera cam = make_orbit_camera(OrbitView{0.0, 0.0}, frame_model(m, fo));
  // An opaque donut splat on the ring's left side, in front: its pixel is on the donut.
  const Eigen::Index best = test::donut_pick_splat(d);
  ASSERT_GE(best, 0) << "the donut has an opaque splat to pick";
  const Eigen::Vector2d at = cam.project(d.positions.row(best).transpose().cast<double>());
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.1f,%.1f", at.x(), at.y());
  const std::string pick = buf;
  std::snprintf(buf, sizeof buf, R"({"handles": [{"at": [%.1f, %.1f], "translate": [15, -10]}]})", at.x(),
                at.y());
  std::ofstream(path("h.json")) << buf;
  const std::string proj = path("donut.anamorph.json");
  ASSERT_EQ(run("new " + path("scene.ply") + " -o " + proj).code, 0);
  RunResult r = run("bake " + proj + " --view 0,0 -o " + path("before.ply"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("edit " + proj + " --add-layer --view 0,0 --size 400x400 --pick " + pick + " --handles " +
          path("h.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("selection (grabcut)"), std::string::npos) << r.out;
  ASSERT_EQ(run("bake " + proj + " --view 0,0 -o " + path("after.ply")).code, 0);
  const SplatCloud before = read_splats(path("before.ply")), after = read_splats(path("after.ply"));
  double donut = 0, other = 0;
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(s.size()); ++i) {
    const double dist = (before.positions.row(i) - after.positions.row(i)).cast<double>().norm();
    (i < nd ? donut : other) = std::max(i < nd ? donut : other, dist);
  }
  std::printf("donut: max displacement donut %g ball %g\n%s", donut, other, r.out.c_str());
  EXPECT_GT(donut, 0.005) << "the donut moves";
  EXPECT_EQ(other, 0.0) << "the ball stays put";
}
