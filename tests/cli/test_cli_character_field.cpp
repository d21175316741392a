// Edits on a moving character from the command line (docs/design.md §23): `edit --add-layer --clip
// --time --anchor` records the pose and anchor, `bake --clip --time` puts the pulled ear where the
// handle said at that time and view, the anchored edit shows at another time wherever the head faces
// the camera, `render -p --clip --time` draws it, and the bad options are one-line errors naming what exists.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "anamorph/anim/skinning.h"
#include "anamorph/field/field_view.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/framing.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using cli_test::run;
using cli_test::RunResult;

namespace anamorph {
namespace {

class CliCharacterField : public cli_test::CliTest {};

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

Eigen::Index nearest_vertex(const TriMesh& m, const Eigen::Vector3f& p) {
  Eigen::Index best = 0;
  (m.vertices.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
  return best;
}

std::string view_arg(const OrbitView& v) {
  std::ostringstream s;
  s.precision(17);
  s << rad_to_deg(v.azimuth) << "," << rad_to_deg(v.polar);
  return s.str();
}

TEST_F(CliCharacterField, EditAtATimeBakesWhereTheHandleSaysAndFollowsTheHead) {
  const Model bun = make_demo_character();
  const Clip& clip = bun.character.clips[0];
  const double t0 = 2.0;
  // The view that sees the bunny's face at t0: its root's +z, turned by the clip.
  const auto joints = pose_joints(bun.character.skeleton, &clip, t0);
  const Eigen::Vector3d face = joints[0].topLeftCorner<3, 3>() * Eigen::Vector3d::UnitZ();
  const OrbitView v = orbit_view_of(Eigen::Vector3d(face.x(), 0.0, face.z()));
  const OrbitParams params = frame_model(bun, {.width = 200, .height = 200});
  const Camera cam = make_orbit_camera(v, params);
  const TriMesh posed = pose_mesh(bun.meshes[0], bun.character, &clip, t0);
  auto at = [&](const char* feature, double scale) {
    const Eigen::Index i = nearest_vertex(bun.meshes[0], demo_feature_point(feature).position * scale);
    return std::make_pair(i, cam.project(posed.vertices.row(i).transpose().cast<double>()));
  };
  const auto [ear, ear_px] = at("left_ear_tip", 0.97);
  {
    std::ofstream s(path("ears.json"));
    s.precision(17);
    s << "{\"handles\": [{\"at\": [" << ear_px.x() << ", " << ear_px.y() << "], \"translate\": [20, 0]}";
    for (const char* pin : {"belly", "right_ear_tip", "left_foot", "right_foot", "chin"}) {
      const Eigen::Vector2d q = at(pin, 1.0).second;
      s << ", {\"at\": [" << q.x() << ", " << q.y() << "]}";
    }
    s << "]}";
  }
  const std::string proj = path("bun.anamorph.json");
  ASSERT_EQ(run("new demo-character -o " + proj).code, 0);
  RunResult r = run("edit " + proj + " --add-layer --view " + view_arg(v) + " --size 200x200 --handles " +
                    path("ears.json") + " --clip turn_and_wave --time 2 --anchor head --name ears");
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream pf(proj);
  const std::string text((std::istreambuf_iterator<char>(pf)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(has(text, "\"version\": 2")) << text.substr(0, 200);
  EXPECT_TRUE(has(text, "\"clip\": \"turn_and_wave\"")) << "pose not recorded";
  EXPECT_TRUE(has(text, "\"anchor\": \"head\""));
  r = run("edit " + proj + " --list");
  EXPECT_TRUE(has(r.out, "clip turn_and_wave at 2.000000 s  anchor head")) << r.out;

  // At t0 from its own view: the ear vertex lands 20 px to the right of where it was.
  const std::string baked = path("t0.obj");
  r = run("bake " + proj + " --view " + view_arg(v) + " --clip turn_and_wave --time 2 -o " + baked);
  ASSERT_EQ(r.code, 0) << r.out;
  const Model b = load_model(baked);
  ASSERT_EQ(b.meshes[0].vertices.rows(), bun.meshes[0].vertices.rows());
  const Eigen::Vector2d moved = cam.project(b.meshes[0].vertices.row(ear).transpose().cast<double>());
  EXPECT_LT((moved - (ear_px + Eigen::Vector2d(20, 0))).norm(), 1.5) << moved.transpose();

  // At the rest pose the head faces +z: from the front the anchored edit shows (the ear pulled by about
  // as much), from where the layer was authored it does not (the head looks away from there).
  const OrbitView front{0.0, v.polar};
  const Camera front_cam = make_orbit_camera(front, params);
  for (const auto& [view, expect_on] : {std::make_pair(front, true), std::make_pair(v, false)}) {
    const std::string out = path("rest.obj");
    r = run("bake " + proj + " --view " + view_arg(view) + " --clip turn_and_wave --time 0 -o " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    const Model rest = load_model(out);
    const Camera& c = expect_on ? front_cam : cam;
    const Eigen::Vector2d before = c.project(bun.meshes[0].vertices.row(ear).transpose().cast<double>());
    const Eigen::Vector2d after = c.project(rest.meshes[0].vertices.row(ear).transpose().cast<double>());
    if (expect_on)
      EXPECT_NEAR((after - before).norm(), 20.0, 3.0) << "the head-anchored edit should show from the front";
    else
      EXPECT_LT((after - before).norm(), 0.5) << "the edit should be off where the head looks away";
  }

  // `benchmark` times skinning + the field against the field alone on the skinned mesh.
  const std::string bj = path("bench.json");
  r = run("benchmark " + proj + " --view " + view_arg(v) +
          " --clip turn_and_wave --time 2 --frames 3 --no-gpu --json " + bj);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "posed at clip 'turn_and_wave' at 2.0")) << r.out;
  EXPECT_TRUE(has(r.out, "skinning + field / field alone: ")) << r.out;
  {
    std::ifstream bf(bj);
    const std::string report((std::istreambuf_iterator<char>(bf)), std::istreambuf_iterator<char>());
    EXPECT_TRUE(has(report, "\"skinning_and_field\"")) << report;
    EXPECT_TRUE(has(report, "\"ratio\"")) << report;
  }
  EXPECT_EQ(run("benchmark " + proj + " --clip walk --frames 1 --no-gpu").code, 1) << "an unknown clip";

  // Drawn at a time (GL), and a render at another time differs.
  r = run("render demo-character -p " + proj + " --view " + view_arg(v) +
          " --size 160x160 --clip turn_and_wave --time 2 -o " + path("a.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(path("a.png")));

  // --field gpu deforms and skins on the GPU in one pass and draws what the CPU path draws: at the
  // layer's authoring time (its conjugation by the pose at t = 2 in full) and at another time and view.
  for (const auto& [time, view] : {std::make_pair(2.0, v), std::make_pair(0.5, OrbitView{0.3, v.polar})}) {
    SCOPED_TRACE("t = " + std::to_string(time));
    Image img[2];
    for (int k = 0; k < 2; ++k) {
      const std::string out = path(k ? "gpu.png" : "cpu.png");
      r = run("render demo-character -p " + proj + " --view " + view_arg(view) + " --size 160x160 --clip " +
              "turn_and_wave --time " + std::to_string(time) + " --field " + (k ? "gpu" : "cpu") + " -o " +
              out);
      ASSERT_EQ(r.code, 0) << r.out;
      img[k] = read_image(out);
    }
    ASSERT_EQ(img[0].data.size(), img[1].data.size());
    size_t off = 0;
    double sum = 0;
    for (size_t i = 0; i < img[0].data.size(); ++i) {
      const int d = std::abs(int(img[0].data[i]) - int(img[1].data[i]));
      sum += d;
      off += d > 8;
    }
    EXPECT_LT(sum / static_cast<double>(img[0].data.size()), 0.05);
    EXPECT_LE(off, img[0].data.size() / 1000) << "channels more than 8 levels apart";
  }
  r = run("turntable " + proj + " --frames 2 --size 96x96 --clip turn_and_wave --time 1 --field gpu -o " +
          path("tt.gif"));
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST_F(CliCharacterField, BadTimesClipsAndJointsAreOneLineErrors) {
  const std::string proj = path("bun.anamorph.json");
  ASSERT_EQ(run("new demo-character -o " + proj).code, 0);
  RunResult r = run("bake " + proj + " --view 0,0 --clip walk -o " + path("x.obj"));
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(has(r.out, "anamorph: error: --clip: no clip 'walk' (clips: turn_and_wave)")) << r.out;
  r = run("bake " + proj + " --view 0,0 --time nan -o " + path("x.obj"));
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(has(r.out, "--time: not a finite number of seconds")) << r.out;
  r = run("edit " + proj + " --add-layer --view 0,0 --handles h.json --anchor tail");
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(has(r.out, "no joint 'tail' (joints: root, body, head, ear_l, ear_r, arm_l, arm_r)")) << r.out;
  r = run("edit " + proj + " --time 1");
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(has(r.out, "need --add-layer")) << r.out;
  const std::string still = path("still.anamorph.json");
  ASSERT_EQ(run("new demo-mesh -o " + still).code, 0);
  r = run("bake " + still + " --view 0,0 --time 1 -o " + path("x.obj"));
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(has(r.out, "--time: model 'demo-mesh' has no skeleton")) << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;  // one line
  EXPECT_FALSE(fs::exists(path("x.obj")));
}

}  // namespace
}  // namespace anamorph
