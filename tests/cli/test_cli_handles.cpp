// Bones, cages and cuts from the command line: `edit --add-layer --handles SCRIPT` with a bone that turns
// the demo bunny's left ear, a cage and a cut; the project keeps them, the render shows the ear turned
// where the bone's map puts it, the preview draws the bone, and bad entries are clear errors that leave
// the project as it was.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "anamorph/io/image_io.h"
#include "anamorph/project/project.h"
#include "cli_run.h"

using namespace anamorph;
using cli_test::run;
using cli_test::RunResult;

namespace {

class CliHandles : public cli_test::CliTest {
 protected:
  void write(const std::string& name, const std::string& text) const { std::ofstream(path(name)) << text; }
};

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

bool covered(const Image& mask, double x, double y) {
  const uint8_t* p = mask.pixel(static_cast<int>(x), static_cast<int>(y));
  return p[mask.channels - 1] > 128;
}

}  // namespace

TEST_F(CliHandles, BoneTurnsTheEarCageAndCutAreStoredAndPreviewed) {
  const std::string proj = path("b.anamorph.json");
  ASSERT_EQ(run("new demo -o " + proj).code, 0);
  // The bunny at view 0,0 on a 200x200 rig: its left ear (on the image's left) spans x 80..92,
  // y 20..75. The bone runs up the ear from its base and turns 25 degrees counterclockwise on screen.
  write("h.json", R"({"handles": [
      {"at": [100, 140]},
      {"bone": [[88, 68], [84, 35]], "rotate_deg": -25},
      {"cage": [[80, 150], [95, 150], [95, 175], [80, 175]], "moves": [[0, 0], [0, 0], [6, 4], [0, 0]]},
      {"cut": [[112, 75], [112, 40]]}]})");
  const RunResult r = run("edit " + proj + " --add-layer --view 0,0 --size 200x200 --handles " +
                          path("h.json") + " --preview " + path("p.png"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 handles"), std::string::npos) << r.out;
  // Stored in the project.
  const Project p = load_project(proj);
  ASSERT_EQ(p.layers.size(), 1u);
  const Rig& rig = p.layers[0].rig;
  ASSERT_EQ(rig.bones.size(), 1u);
  EXPECT_EQ(rig.bones[0].from, Eigen::Vector2d(88, 68));
  EXPECT_EQ(rig.bones[0].to, Eigen::Vector2d(84, 35));
  EXPECT_NEAR(rig.handles[static_cast<size_t>(rig.bones[0].handle)].rotation, -25 * std::numbers::pi / 180,
              1e-12);
  ASSERT_EQ(rig.cages.size(), 1u);
  EXPECT_EQ(rig.handles[static_cast<size_t>(rig.cages[0].handles[2])].translation, Eigen::Vector2d(6, 4));
  ASSERT_EQ(rig.cuts.size(), 1u);
  EXPECT_EQ(rig.cuts[0].points[1], Eigen::Vector2d(112, 40));
  // The render: the ear's tip lands where the bone's transform takes it, and that pixel was background.
  const double c = std::cos(-25 * std::numbers::pi / 180), s = std::sin(-25 * std::numbers::pi / 180);
  const Eigen::Vector2d d = Eigen::Vector2d(84, 35) - Eigen::Vector2d(88, 68);
  const Eigen::Vector2d tip =
      Eigen::Vector2d(88, 68) + Eigen::Vector2d(c * d.x() - s * d.y(), s * d.x() + c * d.y());
  ASSERT_EQ(
      run("render demo --view 0,0 --size 200x200 -o " + path("a.png") + " --mask " + path("am.png")).code, 0);
  ASSERT_EQ(run("render demo -p " + proj + " --view 0,0 --size 200x200 -o " + path("e.png") + " --mask " +
                path("em.png"))
                .code,
            0);
  const Image before = read_image(path("am.png"), true), after = read_image(path("em.png"), true);
  EXPECT_FALSE(covered(before, tip.x() - 1, tip.y())) << tip.transpose();
  EXPECT_TRUE(covered(after, tip.x(), tip.y())) << tip.transpose();
  EXPECT_TRUE(covered(before, 84, 35));
  // The preview draws the posed bone in violet (150, 40, 200) at its middle.
  const Image pv = read_image(path("p.png"), true);
  const Eigen::Vector2d mid = 0.5 * (Eigen::Vector2d(88, 68) + tip);
  bool violet = false;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const uint8_t* px = pv.pixel(static_cast<int>(mid.x()) + dx, static_cast<int>(mid.y()) + dy);
      violet |= px[0] > 110 && px[0] < 190 && px[1] < 90 && px[2] > 160;
    }
  EXPECT_TRUE(violet) << "no bone drawn at " << mid.transpose();
  // Bad entries: one line naming the script, the project untouched.
  const std::string saved = slurp(proj);
  write("bad1.json", R"({"handles": [{"bone": [[88, 68], [84, 35]], "parent": 0}]})");
  write("bad2.json", R"({"handles": [{"bone": [[5, 5], [84, 35]]}]})");
  write("bad3.json", R"({"handles": [{"cage": [[80, 150], [95, 150]]}]})");
  for (const char* bad : {"bad1.json", "bad2.json", "bad3.json"}) {
    const RunResult rb =
        run("edit " + proj + " --add-layer --view 0,0 --size 200x200 --handles " + path(bad));
    EXPECT_EQ(rb.code, 1) << rb.out;
    EXPECT_NE(rb.out.find("anamorph: error:"), std::string::npos) << rb.out;
    EXPECT_EQ(rb.out.find("terminate"), std::string::npos) << rb.out;
  }
  EXPECT_EQ(slurp(proj), saved);
}
