// `edit --mirror-layer N --plane …` end to end, in pixels: on a model symmetric about x = 0 (the demo
// bunny mirrored into itself), a layer edited from one side and its mirrored layer rendered from the
// mirrored view is the mirror image of the original layer's render; the mirrored layer does nothing at
// the original view; bad input is a one-line error that leaves the project as it was.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/project.h"
#include "cli_run.h"

using namespace anamorph;
using cli_test::run;
using cli_test::RunResult;

namespace {

class CliMirror : public cli_test::CliTest {};

// Every 4th splat of the demo bunny and its mirror image through x = 0 (DC colour only, so that the
// colours do not depend on the view and the renders can be compared as mirror images).
Model symmetric_bunny() {
  const Model bun = make_demo_model(true);
  const SplatCloud& s = bun.splats;
  const size_t half = (s.size() + 3) / 4;
  Model out;
  out.splats.resize(2 * half, 0);
  for (size_t i = 0; i < half; ++i) {
    const auto k = static_cast<Eigen::Index>(4 * i);
    for (int m = 0; m < 2; ++m) {
      const auto r = static_cast<Eigen::Index>(2 * i + static_cast<size_t>(m));
      out.splats.positions.row(r) = s.positions.row(k);
      out.splats.log_scales.row(r) = s.log_scales.row(k);
      out.splats.rotations.row(r) = s.rotations.row(k);
      out.splats.opacity_logits[r] = s.opacity_logits[k];
      out.splats.sh_dc.row(r) = s.sh_dc.row(k);
      if (m == 1) {  // x → −x: the rotation S R S is the quaternion (w, x, −y, −z)
        out.splats.positions(r, 0) = -out.splats.positions(r, 0);
        out.splats.rotations(r, 2) = -out.splats.rotations(r, 2);
        out.splats.rotations(r, 3) = -out.splats.rotations(r, 3);
      }
    }
  }
  return out;
}

// Mean absolute difference per channel value, with b mirrored left–right when `flip`.
double mean_diff(const Image& a, const Image& b, bool flip) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.channels, b.channels);
  double sum = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < a.channels; ++c)
        sum += std::abs(static_cast<int>(a.pixel(x, y)[c]) -
                        static_cast<int>(b.pixel(flip ? b.width - 1 - x : x, y)[c]));
  return sum / (static_cast<double>(a.width) * a.height * a.channels);
}

}  // namespace

TEST_F(CliMirror, MirroredLayerRendersAsTheMirrorImage) {
  const Model sym = symmetric_bunny();
  save_model(path("sym.ply"), sym);
  ASSERT_EQ(run("new " + path("sym.ply") + " -o " + path("p.anamorph.json")).code, 0);
  // Pull the left ear seen from 40° to the right, pin the belly and the feet.
  const OrbitParams params = frame_model(sym, {.width = 200, .height = 200});
  const Camera cam = make_orbit_camera({deg_to_rad(40), deg_to_rad(10)}, params);
  const auto at = [&](const char* name, double s = 1.0) {
    return cam.project(demo_feature_point(name).position.cast<double>() * s);
  };
  const Eigen::Vector2d ear = at("left_ear_tip", 0.97);
  std::ofstream(path("h.json")) << "{\"handles\": [{\"at\": [" << ear.x() << ", " << ear.y()
                                << "], \"translate\": [25, 0]}, {\"at\": [" << at("belly").x() << ", "
                                << at("belly").y() << "]}, {\"at\": [" << at("left_foot").x() << ", "
                                << at("left_foot").y() << "]}]}";
  const std::string p = path("p.anamorph.json");
  RunResult r = run("edit " + p + " --add-layer --view 40,10 --size 200x200 --handles " + path("h.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("edit " + p + " --mirror-layer 1 --plane x");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("view -40.0,10.0"), std::string::npos) << r.out;
  ASSERT_EQ(load_project(p).layers.size(), 2u);

  const auto render = [&](const std::string& view, const std::string& out) {
    const RunResult rr =
        run("render " + path("sym.ply") + " -p " + p + " --view " + view + " --size 200x200 -o " + path(out));
    EXPECT_EQ(rr.code, 0) << rr.out;
    return read_image(path(out));
  };
  ASSERT_EQ(run("edit " + p + " --disable 2").code, 0);
  const Image original = render("40,10", "a.png");
  ASSERT_EQ(run("edit " + p + " --disable 1").code, 0);
  const Image plain_left = render("40,10", "c0.png");
  const Image plain_right = render("-40,10", "c1.png");
  ASSERT_EQ(run("edit " + p + " --enable 2").code, 0);
  const Image mirrored = render("-40,10", "b.png");
  const Image mirrored_at_left = render("40,10", "b0.png");

  // The model itself renders as its own mirror image (the comparison's floor), the edit is visible…
  const double floor = mean_diff(plain_right, plain_left, true);
  EXPECT_LT(floor, 0.5);
  EXPECT_GT(mean_diff(original, plain_left, false), 1.0) << "the edit should show";
  // …and the mirrored layer from the mirrored view is the original's mirror image.
  EXPECT_LT(mean_diff(mirrored, original, true), floor + 0.3);
  EXPECT_GT(mean_diff(mirrored, plain_right, false), 1.0);
  // At the original view the mirrored layer has (almost) no weight.
  EXPECT_LT(mean_diff(mirrored_at_left, plain_left, false), 0.1);
}

TEST_F(CliMirror, BadInputIsAOneLineErrorAndTheProjectIsKept) {
  const std::string p = path("p.anamorph.json");
  ASSERT_EQ(run("new demo -o " + p).code, 0);
  const auto fails = [&](const std::string& args, const std::string& says) {
    const RunResult r = run("edit " + p + " " + args);
    EXPECT_EQ(r.code, 1) << args << ": " << r.out;
    EXPECT_NE(r.out.find("anamorph: error: "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(says), std::string::npos) << args << ": " << r.out;
  };
  fails("--mirror-layer 1 --plane x", "no layer 1");
  fails("--mirror-layer 0", "no layer 0");
  EXPECT_EQ(load_project(p).layers.size(), 0u);
  std::ofstream(path("h.json")) << R"({"handles": [{"at": [60, 60], "translate": [5, 0]}]})";
  const RunResult r = run("edit " + p + " --add-layer --view 0,0 --size 120x120 --handles " + path("h.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  fails("--mirror-layer 2", "no layer 2");
  fails("--mirror-layer 1 --plane 0,0,0,1", "normal (nx, ny, nz) is zero");
  fails("--mirror-layer 1 --plane nan,0,1,0", "must be finite");
  fails("--mirror-layer 1 --plane 1,2", "expected auto, x, y, z or NX,NY,NZ,D");
  fails("--mirror-layer 1 --plane 1,1,0,0", "neither vertical nor horizontal");
  EXPECT_EQ(load_project(p).layers.size(), 1u);
  // The demo bunny's own plane: near x = 0 (it is nearly symmetric), its residual printed.
  const RunResult a = run("edit " + p + " --mirror-layer 1 --plane auto");
  EXPECT_NE(a.out.find("mirror plane (auto): normal"), std::string::npos) << a.out;
  EXPECT_NE(a.out.find("the nearest vertical plane"), std::string::npos) << a.out;
  EXPECT_EQ(a.code, 0) << a.out;
  const Project back = load_project(p);
  ASSERT_EQ(back.layers.size(), 2u);
  EXPECT_LT(std::abs(back.layers[1].rig.view.azimuth), 1e-3);  // the front view mirrors onto itself
}

// "mirror_line": "auto" from the CLI: the demo bunny's symmetry plane projected into the front view
// (printed); the mirrored handle lands at the handle's mirror image about the image's centre column.
TEST_F(CliMirror, AutoMirrorLineFromTheModel) {
  const std::string p = path("auto.anamorph.json");
  ASSERT_EQ(run("new demo -o " + p).code, 0);
  std::ofstream(path("m.json"))
      << R"({"mirror_line": "auto", "handles": [{"at": [88, 120], "translate": [-6, -3]}, {"mirror_of": 0}]})";
  const RunResult r =
      run("edit " + p + " --add-layer --view 0,10 --size 200x200 --handles " + path("m.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("mirror line (auto): the plane normal"), std::string::npos) << r.out;
  const Project back = load_project(p);
  ASSERT_EQ(back.layers.size(), 1u);
  const Rig& rig = back.layers[0].rig;
  ASSERT_EQ(rig.handles.size(), 2u);
  EXPECT_NEAR(0.5 * (rig.handles[0].rest.x() + rig.handles[1].rest.x()), 100.0, 1.5);
  EXPECT_NEAR(rig.handles[1].rest.y(), rig.handles[0].rest.y(), 1.0);
  EXPECT_NEAR(rig.handles[1].translation.x(), 6.0, 0.2);
  EXPECT_NEAR(rig.handles[1].translation.y(), -3.0, 0.2);
  // A rig on its own has no model: "auto" is a one-line error there.
  ASSERT_EQ(run("rig demo --view 0,10 --size 200x200 -o " + path("r.json")).code, 0);
  const RunResult w =
      run("warp " + path("r.json") + " --handles " + path("m.json") + " -o " + path("w.json"));
  EXPECT_EQ(w.code, 1) << w.out;
  EXPECT_NE(w.out.find("\"auto\" needs the model"), std::string::npos) << w.out;
}
