// Skinned characters on the command line: `convert demo-character X.glb` writes a valid skinned file,
// `info` lists its joints as a tree, the weights normalised on load and its clips with durations;
// a bad skin is a one-line error; `bake` of a project on the character keeps the rig.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "../gltf/gltf_check.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using cli_test::run;
using cli_test::RunResult;

namespace anamorph {
namespace {

class CliCharacter : public cli_test::CliTest {};

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST_F(CliCharacter, ConvertAndInfo) {
  const std::string glb = path("bun.glb");
  RunResult r = run("convert demo-character " + glb);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GLTF_VALID(glb);
  r = run("info " + glb);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "skinned")) << r.out;
  EXPECT_TRUE(has(r.out, "skeleton: 7 joints, root 'root'; 1 skinned mesh, up to 2 influences per vertex"))
      << r.out;
  EXPECT_TRUE(
      has(r.out, "\n  root\n    body\n      head\n        ear_l\n        ear_r\n      arm_l\n      arm_r\n"))
      << r.out;
  EXPECT_TRUE(has(r.out, "skin weights normalised on load: 0 vertices")) << r.out;
  EXPECT_TRUE(has(r.out, "clips: 1\n  'turn_and_wave': 4 s, 4 channels")) << r.out;
  // The built-in name itself.
  r = run("info demo-character");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "skeleton: 7 joints")) << r.out;
}

TEST_F(CliCharacter, InfoCountsNormalisedWeightsAndBadSkinsAreOneLine) {
  Model c = make_demo_character({.mesh_resolution = 12});
  c.meshes[0].skin.weights.topRows(10) *= 2.f;  // ten vertices whose weights sum to 2
  save_model(path("heavy.glb"), c);
  RunResult r = run("info " + path("heavy.glb"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "skin weights normalised on load: 10 vertices")) << r.out;
  c = make_demo_character({.mesh_resolution = 12});
  c.character.skeleton.inverse_bind[1].topLeftCorner<3, 3>().setZero();
  save_model(path("singular.glb"), c);
  r = run("info " + path("singular.glb"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "anamorph: error: cannot read mesh '" + path("singular.glb") +
                             "': skin 0: the inverse bind matrix of joint 'body' is singular or not finite"))
      << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;  // one line
}

TEST_F(CliCharacter, BakeKeepsTheRig) {
  const std::string proj = path("bun.anamorph.json");
  ASSERT_EQ(run("new demo-character -o " + proj).code, 0);
  const std::string out = path("baked.glb");
  RunResult r = run("bake " + proj + " --view 0,0 -o " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GLTF_VALID(out);
  const Model m = load_model(out);
  EXPECT_EQ(m.character.skeleton.joints.size(), 7u);
  ASSERT_EQ(m.character.clips.size(), 1u);
  EXPECT_FALSE(m.meshes[0].skin.empty());
}

}  // namespace
}  // namespace anamorph
