// `anamorph bind CLOUD --to RIGGED -o OUT` (apply/bind_splats.h): splats sampled on the demo character's
// surface, bound to its skeleton, pose with the clip: the render's silhouette at a time matches the posed
// mesh's; a project on the bound cloud bakes the splats where the posed mesh's vertices are and takes a
// head-anchored layer; bad inputs are one-line errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include "anamorph/anim/skinning.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/splat_skin.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using cli_test::run;
using cli_test::RunResult;

namespace anamorph {
namespace {

class CliBind : public cli_test::CliTest {};

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

void write_file(const std::string& p, const std::string& text) { std::ofstream(p) << text; }

// One round splat per vertex of the built-in demo-character's mesh, about an edge across, opaque.
SplatCloud splats_on_the_character() {
  const Model character = make_demo_character();
  const TriMesh& m = character.meshes.at(0);
  double edge = 0;
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
    edge += (m.vertices.row(m.faces(f, 0)) - m.vertices.row(m.faces(f, 1))).norm();
  edge /= static_cast<double>(m.faces.rows());
  SplatCloud c;
  c.resize(static_cast<size_t>(m.vertices.rows()), 0);
  c.positions = m.vertices;
  c.log_scales.setConstant(static_cast<float>(std::log(0.5 * edge)));
  c.rotations.setZero();
  c.rotations.col(0).setOnes();
  c.opacity_logits.setConstant(5.f);
  c.sh_dc.setConstant(0.5f);
  return c;
}

// The share of a's covered pixels with a covered pixel of b within 2 px (the splats' soft rims and the
// mesh's anti-aliased edge differ by a pixel or so; a part in the wrong place is far off).
double near_share(const Image& a, const Image& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  constexpr int kReach = 2;
  size_t on = 0, near = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      if (a.pixel(x, y)[0] <= 127) continue;
      ++on;
      bool hit = false;
      for (int dy = -kReach; dy <= kReach && !hit; ++dy)
        for (int dx = -kReach; dx <= kReach && !hit; ++dx) {
          const int u = x + dx, v = y + dy;
          hit = u >= 0 && v >= 0 && u < b.width && v < b.height && b.pixel(u, v)[0] > 127;
        }
      near += hit;
    }
  return on ? static_cast<double>(near) / static_cast<double>(on) : 0.0;
}

TEST_F(CliBind, BoundSplatsPoseLikeTheMesh) {
  Model cloud;
  cloud.splats = splats_on_the_character();
  save_model(path("cloud.ply"), cloud);
  RunResult r = run("bind " + path("cloud.ply") + " --to demo-character -o " + path("bound.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "bound to 7 joints, 1 clips")) << r.out;
  const Model bound = load_model(path("bound.ply"));
  ASSERT_TRUE(has_splat_skin(bound.splats));
  ASSERT_EQ(bound.character.clips.size(), 1u);
  r = run("info " + path("bound.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "'turn_and_wave': 4 s")) << r.out;
  EXPECT_TRUE(has(r.out, "bound splats: " + std::to_string(bound.splats.size()) + ", up to 2 influences"))
      << r.out;

  // Silhouettes at t = 1 (a quarter turn, the arm raised): the bound splats against the posed mesh, from
  // one camera.
  const std::string cam = " --view 20,10 --size 320x320 --target 0,0,0 --radius 4";
  for (const auto& [model, mask] : {std::pair{path("bound.ply"), path("splats1.png")},
                                    std::pair{std::string("demo-character"), path("mesh1.png")}}) {
    r = run("render " + model + cam + " --clip turn_and_wave --time 1 -o " + path("c.png") + " --mask " +
            mask);
    ASSERT_EQ(r.code, 0) << r.out;
  }
  r = run("render " + path("bound.ply") + cam + " -o " + path("c.png") + " --mask " + path("splats0.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Image s1 = read_image(path("splats1.png")), m1 = read_image(path("mesh1.png"));
  const Image s0 = read_image(path("splats0.png"));
  EXPECT_GT(near_share(s1, m1), 0.99) << "the posed splats should lie on the posed mesh's silhouette";
  EXPECT_GT(near_share(m1, s1), 0.99) << "the posed splats should cover the posed mesh's silhouette";
  EXPECT_LT(near_share(s0, m1), 0.9) << "the rest-pose splats should not (else the test shows nothing)";

  // A project on the bound cloud: bake at a time puts each splat where the posed mesh has its vertex.
  ASSERT_EQ(run("new " + path("bound.ply") + " -o " + path("p.anamorph.json")).code, 0);
  r = run("bake " + path("p.anamorph.json") + " --view 0,0 --clip turn_and_wave --time 1 -o " +
          path("posed.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Model baked = load_model(path("posed.ply"));
  EXPECT_TRUE(baked.character.empty());
  const Model ch = make_demo_character();
  const TriMesh want = pose_mesh(ch.meshes[0], ch.character, &ch.character.clips[0], 1.0);
  ASSERT_EQ(baked.splats.size(), static_cast<size_t>(want.vertices.rows()));
  EXPECT_LT((baked.splats.positions - want.vertices).cwiseAbs().maxCoeff(), 1e-5f);
  // A layer on the bound cloud, anchored to the head (the ears pulled apart from the front): baked at a
  // time from the front, the ear splats move; the body's stay where the posed mesh has them.
  write_file(
      path("ears.json"),
      R"({"handles": [{"at": [162, 51], "translate": [-40, -30]}, {"at": [238, 51], "translate": [40, -30]},
                 {"at": [200, 285]}, {"at": [168, 349]}, {"at": [232, 349]}, {"at": [200, 210]}]})");
  r = run("edit " + path("p.anamorph.json") + " --add-layer --view 0,10 --width 20,20 --handles " +
          path("ears.json") + " --anchor head");
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("bake " + path("p.anamorph.json") + " --view 0,10 --clip turn_and_wave --time 0 -o " +
          path("ears.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Model ears = load_model(path("ears.ply"));
  const TriMesh at0 = pose_mesh(ch.meshes[0], ch.character, &ch.character.clips[0], 0.0);
  ASSERT_EQ(ears.splats.size(), static_cast<size_t>(at0.vertices.rows()));
  float ear_moved = 0.f, foot_moved = 0.f;
  for (Eigen::Index i = 0; i < at0.vertices.rows(); ++i) {
    const float d = (ears.splats.positions.row(i) - at0.vertices.row(i)).norm();
    if (at0.vertices(i, 1) > 0.7f) ear_moved = std::max(ear_moved, d);
    if (at0.vertices(i, 1) < -0.8f) foot_moved = std::max(foot_moved, d);
  }
  EXPECT_GT(ear_moved, 0.1f) << "the ears layer should act from the front";
  EXPECT_LT(foot_moved, 1e-4f) << "the feet are pinned";
  // Bake without a time keeps the bound cloud (weights, skeleton, clips) in bind space.
  r = run("bake " + path("p.anamorph.json") + " --view 0,0 -o " + path("rest.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  const Model rest_bake = load_model(path("rest.ply"));
  EXPECT_TRUE(has_splat_skin(rest_bake.splats));
  EXPECT_EQ(rest_bake.character.skeleton.joints.size(), 7u);
}

TEST_F(CliBind, BadInputsAreOneLineErrors) {
  Model cloud;
  cloud.splats = splats_on_the_character();
  save_model(path("cloud.ply"), cloud);
  RunResult r = run("bind " + path("cloud.ply") + " --to demo-mesh -o " + path("x.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "anamorph: error: cannot bind '" + path("cloud.ply") +
                             "' to 'demo-mesh': the rigged model has no skeleton"))
      << r.out;
  cloud.splats.positions.col(0).array() += 10.f;
  save_model(path("far.ply"), cloud);
  r = run("bind " + path("far.ply") + " --to demo-character -o " + path("x.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "the cloud is not on the mesh")) << r.out;
  EXPECT_TRUE(has(r.out, "median distance")) << r.out;
  EXPECT_FALSE(fs::exists(path("x.ply")));
  r = run("bind demo-mesh --to demo-character -o " + path("x.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "holds no splats")) << r.out;
}

}  // namespace
}  // namespace anamorph
