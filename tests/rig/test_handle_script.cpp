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
