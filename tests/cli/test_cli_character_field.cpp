// Edits on a moving character from the command line (docs/design.md §23): `edit --add-layer --clip
// --time --anchor` records the pose and anchor, `bake --clip --time` puts the pulled ear where the
// handle said at that time and view, the anchored edit shows at another time wherever the head faces
// the camera, `render -p --clip --time` draws it, and the bad options are one-line errors naming what exists.
// A turn layer on a skinned glTF (`edit --add-turn-layer --clip --time --anchor`, design §30) is made on the
// posed character, does nothing from its own view at its time, turns the ear elsewhere, and at another
// time turns it as the head sees the camera; `bake` and `render -p` at two times, on the CPU and the GPU.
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
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/project.h"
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

TEST_F(CliCharacterField, TurnLayerOnASkinnedGltfIsMadeAtItsPoseAndRidesOnTheHead) {
  const std::string glb = path("bun.glb"), proj = path("bun.anamorph.json");
  ASSERT_EQ(run("convert demo-character " + glb).code, 0);
  ASSERT_EQ(run("new " + glb + " -o " + proj).code, 0);
  const Model bun = load_model(glb);
  ASSERT_FALSE(bun.character.empty());
  const TriMesh& bind = bun.meshes[0];
  const Clip& clip = bun.character.clips[0];
  // At t0 = 2 s the bunny has turned half round: the view of its face is (180, 0); at t1 = 1 s a quarter.
  const double t0 = 2.0, t1 = 1.0;
  auto face_view = [&](double t) {
    const Eigen::Vector3d f =
        pose_joints(bun.character.skeleton, &clip, t)[0].topLeftCorner<3, 3>() * Eigen::Vector3d::UnitZ();
    return orbit_view_of(Eigen::Vector3d(f.x(), 0.0, f.z()));
  };
  const OrbitView v0 = face_view(t0), v1 = face_view(t1);
  const OrbitParams params = frame_model(bun, {.width = 200, .height = 200});
  const TriMesh posed0 = pose_mesh(bind, bun.character, &clip, t0),
                posed1 = pose_mesh(bind, bun.character, &clip, t1);
  const Eigen::Index ear = nearest_vertex(bind, demo_feature_point("left_ear_tip").position * 0.9f);
  const Eigen::Index foot = nearest_vertex(bind, demo_feature_point("left_foot").position);
  const Eigen::Vector2d px =
      make_orbit_camera(v0, params).project(posed0.vertices.row(ear).transpose().cast<double>());
  char pick[64];
  std::snprintf(pick, sizeof pick, "%.0f,%.0f", px.x(), px.y());
  RunResult r =
      run("edit " + proj + " --add-turn-layer --view " + view_arg(v0) + " --size 200x200 --pick " + pick +
          " --clip turn_and_wave --time 2 --anchor head --limit-az -60,60 --gain-el 0 --name ear");
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "at turn_and_wave 2.000000 s; anchored to head")) << r.out;
  const Project p = load_project(proj);
  ASSERT_EQ(p.layers.size(), 1u);
  ASSERT_TRUE(p.layers[0].turn.has_value());
  EXPECT_EQ(p.layers[0].clip, "turn_and_wave");
  EXPECT_EQ(p.layers[0].time, 2.0);
  EXPECT_EQ(p.layers[0].anchor, "head");
  // The part was taken from the character posed at t0: its box holds the posed ear, not the bind one
  // (half a turn away).
  EXPECT_EQ(turn_falloff(*p.layers[0].turn, posed0.vertices.row(ear).transpose().cast<double>()), 1.0);
  EXPECT_EQ(turn_falloff(*p.layers[0].turn, bind.vertices.row(ear).transpose().cast<double>()), 0.0);

  // The displacement of a vertex from the posed character at time t, baked as seen from `view`.
  int n = 0;
  auto baked = [&](const OrbitView& view, double t) {
    const std::string out = path("b" + std::to_string(n++) + ".obj");
    const RunResult b = run("bake " + proj + " --view " + view_arg(view) + " --clip turn_and_wave --time " +
                            std::to_string(t) + " -o " + out);
    EXPECT_EQ(b.code, 0) << b.out;
    const TriMesh m = load_model(out).meshes[0];
    const TriMesh& posed = t == t0 ? posed0 : posed1;
    return [m, &posed](Eigen::Index vertex) {
      return (m.vertices.row(vertex) - posed.vertices.row(vertex)).norm();
    };
  };
  const OrbitView side0{wrap_angle(v0.azimuth + deg_to_rad(40.0)), 0.0};
  const OrbitView side1{wrap_angle(v1.azimuth + deg_to_rad(40.0)), 0.0};
  EXPECT_LT(baked(v0, t0)(ear), 1e-4) << "from its own view at its time the turn is zero";
  const auto at_side0 = baked(side0, t0);
  const float turned0 = at_side0(ear);
  EXPECT_GT(turned0, 0.02f) << "40 degrees to the side the ear turns";
  EXPECT_LT(at_side0(foot), 1e-5) << "the feet stay";
  // At t1 the head has turned with the body: seen from where the face now looks the ear keeps still,
  // and 40 degrees to the side of that it turns as it did at t0 (the view measured in the head's frame);
  // from the t0 face view, 90 degrees off the face at t1, it turns to its 60 degree limit.
  EXPECT_LT(baked(v1, t1)(ear), 0.2f * turned0);
  EXPECT_NEAR(baked(side1, t1)(ear), turned0, 0.2f * turned0);
  EXPECT_GT(baked(v0, t1)(ear), 1.25f * turned0);

  // Drawn at the two times, it differs from the plain posed render around the ear only, and the GPU pass
  // draws what the CPU path draws.
  for (const auto& [t, view] : {std::make_pair(t0, side0), std::make_pair(t1, side1)}) {
    SCOPED_TRACE("t = " + std::to_string(t));
    const std::string common = " --view " + view_arg(view) + " --size 160x160 --clip turn_and_wave --time " +
                               std::to_string(t) + " -o ";
    ASSERT_EQ(run("render " + glb + common + path("plain.png")).code, 0);
    Image img[2];
    for (int k = 0; k < 2; ++k) {
      const std::string out = path(k ? "gpu.png" : "cpu.png");
      r = run("render " + glb + " -p " + proj + " --field " + (k ? "gpu" : "cpu") + common + out);
      ASSERT_EQ(r.code, 0) << r.out;
      img[k] = read_image(out);
    }
    const Image plain = read_image(path("plain.png"));
    ASSERT_EQ(img[0].data.size(), plain.data.size());
    size_t changed = 0, gpu_off = 0;
    double gpu_sum = 0;
    for (size_t i = 0; i < plain.data.size(); ++i) {
      changed += std::abs(int(img[0].data[i]) - int(plain.data[i])) > 32;
      const int d = std::abs(int(img[0].data[i]) - int(img[1].data[i]));
      gpu_sum += d;
      gpu_off += d > 8;
    }
    EXPECT_GT(changed, 20u) << "the turned ear shows";
    EXPECT_LT(gpu_sum / static_cast<double>(plain.data.size()), 0.05);
    EXPECT_LE(gpu_off, plain.data.size() / 1000) << "GPU and CPU channels more than 8 levels apart";
  }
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
  EXPECT_TRUE(has(r.out, "need --add-layer or --add-turn-layer")) << r.out;
  r = run("edit " + proj + " --add-turn-layer --view 0,0 --pick 100,40 --anchor tail");
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(has(r.out, "--anchor: no joint 'tail'")) << r.out;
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
