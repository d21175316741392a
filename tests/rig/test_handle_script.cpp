// Handle scripts: parsing, validation and application to a rig.
#include <gtest/gtest.h>

#include <numbers>

#include "anamorph/core/error.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

using namespace anamorph;

TEST(HandleScript, ParsesWithDefaults) {
  const HandleScript s = parse_handle_script(
      R"({"handles": [{"at": [10, 20.5], "translate": [3, -4], "rotate_deg": 90}, {"at": [400, 0]}]})", 400,
      400);
  ASSERT_EQ(s.handles.size(), 2u);
  EXPECT_EQ(s.handles[0].at, Eigen::Vector2d(10, 20.5));
  EXPECT_EQ(s.handles[0].translate, Eigen::Vector2d(3, -4));
  EXPECT_EQ(s.handles[0].rotate_deg, 90);
  EXPECT_EQ(s.handles[1].translate, Eigen::Vector2d::Zero());
  EXPECT_EQ(s.handles[1].rotate_deg, 0);
  EXPECT_TRUE(parse_handle_script(R"({"handles": []})", 10, 10).handles.empty());
}

TEST(HandleScript, InvalidScriptsGiveFormatErrors) {
  const std::vector<std::string> bad = {
      "not json",
      R"({})",
      R"({"handles": 3})",
      R"({"handles": [{"translate": [1, 2]}]})",  // missing at
      R"({"handles": [{"at": [1]}]})",            // wrong arity
      R"({"handles": [{"at": [1, null]}]})",      // NaN is written as null
      R"({"handles": [{"at": [NaN, 1]}]})",       // not JSON at all
      R"({"handles": [{"at": ["1", 2]}]})",
      R"({"handles": [{"at": [1, 2], "rotate_deg": null}]})",
      R"({"handles": [{"at": [1, 2], "rotate": 30}]})",  // unknown key (typo)
      R"({"handles": [{"at": [-1, 2]}]})",               // outside the image
      R"({"handles": [{"at": [1, 401]}]})",
      R"({"handles": [{"at": [1, 2]}, {"at": [1.2, 2.2]}]})",       // duplicates
      R"({"handles": [{"at": [1, 2], "translate": [1e999, 0]}]})",  // overflow to infinity
      R"({"handles": [], "extra": 1})",
  };
  for (const std::string& text : bad)
    EXPECT_THROW(parse_handle_script(text, 400, 400, "s.json"), FormatError) << text;
  try {
    parse_handle_script(R"({"handles": [{"at": [1, 2]}, {"at": [500, 2]}]})", 400, 400, "s.json");
    FAIL() << "a handle outside the 400x400 image was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("handles[1]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_handle_script("/nonexistent/script.json", 400, 400), IoError);
}

TEST(HandleScript, UpdatesExistingAndAddsNewHandles) {
  Rig rig = build_rig(test::ring_mask(), {}, OrbitParams{}, {{200, 100}});
  const HandleScript s = parse_handle_script(
      R"({"handles": [{"at": [200.3, 100.2], "translate": [5, 0]},
                      {"at": [300.5, 200.25], "translate": [0, 7], "rotate_deg": 30}]})",
      400, 400);
  const ScriptResult r = apply_handle_script(rig, s);
  ASSERT_EQ(r.updated, std::vector<int>{0});
  ASSERT_EQ(r.added, std::vector<int>{1});
  ASSERT_EQ(rig.handles.size(), 2u);
  EXPECT_EQ(rig.handles[0].rest, Eigen::Vector2d(200, 100));
  EXPECT_EQ(rig.handles[0].translation, Eigen::Vector2d(5, 0));
  // The new handle is a mesh vertex exactly at its point, with its own weight column.
  EXPECT_EQ(rig.handles[1].rest, Eigen::Vector2d(300.5, 200.25));
  EXPECT_EQ(rig.mesh.vertices.row(rig.handles[1].vertex).transpose(), Eigen::Vector2d(300.5, 200.25));
  EXPECT_NEAR(rig.handles[1].rotation, std::numbers::pi / 6, 1e-15);
  ASSERT_EQ(rig.weights.cols(), 2);
  EXPECT_EQ(rig.weights(rig.handles[1].vertex, 1), 1.0);
  EXPECT_EQ(rig.weights(rig.handles[0].vertex, 0), 1.0);
  for (Eigen::Index i = 0; i < rig.weights.rows(); ++i) ASSERT_NEAR(rig.weights.row(i).sum(), 1.0, 1e-12);
  const RigWarp warp(rig);
  EXPECT_LT((warp.map({200, 100}, nullptr) - Eigen::Vector2d(205, 100)).norm(), 1e-9);
  EXPECT_LT((warp.map({300.5, 200.25}, nullptr) - Eigen::Vector2d(300.5, 207.25)).norm(), 1e-9);

  // Applying the same script again only updates.
  const ScriptResult again = apply_handle_script(rig, s);
  EXPECT_EQ(again.updated.size(), 2u);
  EXPECT_TRUE(again.added.empty());
}

namespace {
// Two "ears" (discs at x = 150 and x = 250) on a "head" (a disc at the centre), symmetric about x = 200.
Image two_ears_mask() {
  Image m(400, 400, 1, 0);
  for (int y = 0; y < 400; ++y)
    for (int x = 0; x < 400; ++x) {
      const auto in = [&](double cx, double cy, double r) {
        return (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy) < r * r;
      };
      if (in(200, 240, 90) || in(150, 110, 40) || in(250, 110, 40)) *m.pixel(x, y) = 255;
    }
  return m;
}
}  // namespace

TEST(HandleScript, MirrorPartnersMoveMirrored) {
  const HandleScript s = parse_handle_script(
      R"({"mirror_line": [[200, 0], [200, 400]],
          "handles": [{"at": [150, 100], "translate": [-30, -20], "rotate_deg": 10},
                      {"mirror_of": 0}, {"at": [200, 300]}]})",
      400, 400);
  ASSERT_EQ(s.handles.size(), 3u);
  EXPECT_EQ(s.handles[1].at, Eigen::Vector2d(250, 100));
  EXPECT_EQ(s.handles[1].translate, Eigen::Vector2d(30, -20));
  EXPECT_EQ(s.handles[1].rotate_deg, -10.0);
  // A tilted line (y = x): (x, y) → (y, x).
  const HandleScript t = parse_handle_script(
      R"({"mirror_line": [[0, 0], [10, 10]], "handles": [{"at": [100, 50], "translate": [4, 1]}, {"mirror_of": 0}]})",
      400, 400);
  EXPECT_LT((t.handles[1].at - Eigen::Vector2d(50, 100)).norm(), 1e-12);
  EXPECT_LT((t.handles[1].translate - Eigen::Vector2d(1, 4)).norm(), 1e-12);
  // The ears move apart together: each ear's handle moves by its mirrored translation, the head's
  // bottom stays, and the warp is mirror-symmetric to within the (not exactly symmetric) mesh.
  Rig rig = build_rig(two_ears_mask(), {}, OrbitParams{}, {});
  apply_handle_script(rig, s);
  const RigWarp warp(rig);
  const Eigen::Vector2d left = warp.map({150, 100}, nullptr), right = warp.map({250, 100}, nullptr);
  EXPECT_LT((left - Eigen::Vector2d(120, 80)).norm(), 1e-9);
  EXPECT_LT((right - Eigen::Vector2d(280, 80)).norm(), 1e-9);
  EXPECT_NEAR((right - left).x(), 160.0, 1e-9);  // 100 px apart at rest
  for (const Eigen::Vector2d& p :
       {Eigen::Vector2d(140, 120), Eigen::Vector2d(165, 90), Eigen::Vector2d(175, 200)}) {
    const Eigen::Vector2d a = warp.map(p, nullptr), b = warp.map({400 - p.x(), p.y()}, nullptr);
    EXPECT_NEAR(a.x(), 400 - b.x(), 1.0) << p.transpose();
    EXPECT_NEAR(a.y(), b.y(), 1.0) << p.transpose();
  }
  // Bad mirror scripts name the problem.
  for (
      const char* bad :
      {R"({"handles": [{"at": [1, 1]}, {"mirror_of": 0}]})",
       R"({"mirror_line": [[1, 1], [1, 1]], "handles": [{"at": [1, 1]}, {"mirror_of": 0}]})",
       R"({"mirror_line": [[200, 0], [200, 1]], "handles": [{"at": [1, 1]}, {"mirror_of": 1}]})",
       R"({"mirror_line": [[200, 0], [200, 1]], "handles": [{"at": [1, 1]}, {"mirror_of": 0, "translate": [1, 0]}]})",
       R"({"mirror_line": [[0, 0], [0, 1]], "handles": [{"at": [10, 1]}, {"mirror_of": 0}]})"})
    EXPECT_THROW(parse_handle_script(bad, 400, 400), FormatError) << bad;
}
