// `edit --add-turn-layer` end to end on the demo bunny: the ears, picked from the front, turn toward a
// camera that orbits away (the render's ear silhouette moves, the lower body stays pixel for pixel),
// nothing changes at the layer's own view, the project is version 3, and bad values are one-line errors
// that leave the project as it was.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "anamorph/io/image_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/project.h"
#include "cli_run.h"

using namespace anamorph;
using cli_test::run;
using cli_test::RunResult;

namespace {

class CliTurn : public cli_test::CliTest {
 protected:
  std::string read(const std::string& name) const {
    std::ifstream in(path(name), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
};

// Pixels whose alpha (coverage) differs by more than 64, in rows [y0, y1).
size_t alpha_changes(const Image& a, const Image& b, int y0, int y1) {
  size_t n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < a.width; ++x)
      n += std::abs(static_cast<int>(a.pixel(x, y)[3]) - static_cast<int>(b.pixel(x, y)[3])) > 64;
  return n;
}

// The largest difference of a channel value in rows [y0, y1) (the project's render deforms every splat
// through the field, with Jacobian I where nothing moves: equal up to the covariances' rounding).
int max_diff(const Image& a, const Image& b, int y0, int y1) {
  int m = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < a.channels; ++c)
        m = std::max(m, std::abs(static_cast<int>(a.pixel(x, y)[c]) - static_cast<int>(b.pixel(x, y)[c])));
  return m;
}

}  // namespace

TEST_F(CliTurn, EarsTurnTowardTheCamera) {
  const std::string p = path("p.anamorph.json");
  ASSERT_EQ(run("new demo -o " + p).code, 0);
  // The left ear's middle, seen from the front in the layer's 200 × 200 view.
  const Model bun = make_demo_model(true);
  const OrbitParams params = frame_model(bun, {.width = 200, .height = 200});
  const Camera cam = make_orbit_camera({0.0, 0.0}, params);
  const Eigen::Vector3d tip = demo_feature_point("left_ear_tip").position.cast<double>();
  const Eigen::Vector2d at = cam.project(tip + 0.25 * (Eigen::Vector3d(0.1, 0.62, 0.0) - tip));
  char pick[64];
  std::snprintf(pick, sizeof pick, "%.0f,%.0f", at.x(), at.y());
  RunResult r = run("edit " + p + " --add-turn-layer --view 0,0 --size 200x200 --pick " + pick +
                    " --limit-az -60,60 --gain-el 0 --name ears");
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("added turn layer 1 'ears'"), std::string::npos) << r.out;
  const std::string text = read("p.anamorph.json");
  EXPECT_NE(text.find("\"version\": 3"), std::string::npos);
  EXPECT_NE(text.find("\"turn\""), std::string::npos);
  const Project proj = load_project(p);
  ASSERT_EQ(proj.layers.size(), 1u);
  ASSERT_TRUE(proj.layers[0].turn.has_value());
  // The part's box holds the ear tip's region and not the feet.
  const TurnLayer& t = *proj.layers[0].turn;
  EXPECT_GT(turn_falloff(t, tip + 0.25 * (Eigen::Vector3d(0.1, 0.62, 0.0) - tip)), 0.99);
  EXPECT_EQ(turn_falloff(t, Eigen::Vector3d(0.0, -0.5, 0.2)), 0.0);
  // `edit --list` tells the layer by its turn (pivot, gains), not by a rig it does not use.
  const RunResult list = run("edit " + p + " --list");
  ASSERT_EQ(list.code, 0) << list.out;
  EXPECT_NE(list.out.find("1. ears"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("turn about"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("gains 1,0"), std::string::npos) << list.out;
  EXPECT_EQ(list.out.find("0 handles"), std::string::npos) << list.out;

  const auto render = [&](const std::string& view, const std::string& out, bool with_project) {
    const RunResult rr = run("render demo" + (with_project ? " -p " + p : std::string()) + " --view " + view +
                             " --size 200x200 -o " + path(out));
    EXPECT_EQ(rr.code, 0) << rr.out;
    return read_image(path(out));
  };
  // At the layer's own view the turn is zero: the render is the plain one.
  const Image front = render("0,0", "front.png", true), front_plain = render("0,0", "front_plain.png", false);
  EXPECT_LE(max_diff(front, front_plain, 0, 200), 2);
  // From 40 degrees to the side the ears have turned: their silhouette moves, the lower body does not.
  const Image side = render("40,0", "side.png", true), side_plain = render("40,0", "side_plain.png", false);
  ASSERT_EQ(side.channels, 4);
  EXPECT_GT(alpha_changes(side, side_plain, 0, 90), 40u);
  EXPECT_LE(max_diff(side, side_plain, 130, 200), 2);
}

TEST_F(CliTurn, BadValuesAreOneLineErrors) {
  const std::string p = path("p.anamorph.json");
  ASSERT_EQ(run("new demo -o " + p).code, 0);
  const std::string before = read("p.anamorph.json");
  const auto expect_error = [&](const std::string& args, const std::string& what) {
    const RunResult r = run("edit " + p + " --add-turn-layer --view 0,0 --size 200x200 " + args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("anamorph: error:"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(what), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_EQ(read("p.anamorph.json"), before);
  };
  expect_error("--pick 100,40 --gain-az nan", "--gain-az");
  expect_error("--pick 100,40 --limit-az 30,-30", "--limit-az");
  expect_error("--pick 100,40 --limit-el 1", "--limit-el");
  expect_error("--pick 100,40 --axis 0,0,0", "--axis");
  expect_error("--pick 100,40 --falloff -1", "--falloff");
  expect_error("--pick 100,40 --pivot 1,2", "--pivot");
  expect_error("", "--pick X,Y or --region");
  expect_error("--pick 100,40 --clip walk", "has no skeleton");
  expect_error("--pick 100,40 --handles x.json", "--handles");
}
