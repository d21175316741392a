// Autosave, recovery offer, recent files and session-script parsing.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "anamorph/core/error.h"
#include "anamorph/studio/script.h"
#include "anamorph/studio/session_files.h"
#include "scoped_temp_dir.h"

namespace anamorph::studio {
namespace {

namespace fs = std::filesystem;

Image disc_mask(const Model&, const Camera& c, const std::optional<Eigen::Vector2f>&) {
  Image m(c.width, c.height, 1);
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      const double dx = x + 0.5 - c.width / 2.0, dy = y + 0.5 - c.height / 2.0;
      *m.pixel(x, y) = dx * dx + dy * dy < 0.16 * c.width * c.width ? 255 : 0;
    }
  return m;
}

// The message of the FormatError that parsing `text` throws ("" when it parses).
std::string error_of(const std::string& text) {
  try {
    parse_script(text, "t");
  } catch (const FormatError& e) {
    return std::string(e.what());
  }
  return std::string();
}

TEST(AutosavePath, SitsBesideTheProject) {
  EXPECT_EQ(autosave_path("/a/b/bun.anamorph.json"), fs::path("/a/b/bun.autosave.json"));
  EXPECT_EQ(autosave_path("/a/b/bun.json"), fs::path("/a/b/bun.json.autosave.json"));
}

TEST(Autosaver, WritesWhenDirtyAndDueAndOffersRecovery) {
  const test::ScopedTempDir tmp("autosave");
  const fs::path& dir = tmp.path();
  const fs::path file = dir / "a.anamorph.json";
  Document doc = Document::open("demo", {.demo_splats = 500}, disc_mask);
  doc.save(file);
  Autosaver saver({.interval_s = 10.0});
  const auto t0 = Autosaver::Clock::now();
  EXPECT_FALSE(saver.tick(doc, t0));  // clean: nothing to do
  LayerRequest r;
  r.camera = frame_model(doc.model(), framing_options(120));
  doc.new_layer(r);
  EXPECT_FALSE(saver.tick(doc, t0 + std::chrono::seconds(5)));  // dirty, not due yet
  const auto written = saver.tick(doc, t0 + std::chrono::seconds(11));
  ASSERT_TRUE(written);
  EXPECT_EQ(*written, dir / "a.autosave.json");
  EXPECT_EQ(project_to_json(load_project(*written)), project_to_json(doc.project()));
  EXPECT_FALSE(saver.tick(doc, t0 + std::chrono::seconds(30)));  // unchanged since the autosave
  // The autosave is newer than the project: offered for recovery; its model path still resolves.
  fs::last_write_time(file, fs::last_write_time(*written) - std::chrono::seconds(60));
  const auto rec = recovery_candidate(file);
  ASSERT_TRUE(rec);
  const Document recovered = Document::open(rec->string(), {.demo_splats = 500}, disc_mask);
  EXPECT_EQ(recovered.project().layers.size(), 1u);
  Autosaver::discard(doc);
  EXPECT_FALSE(recovery_candidate(file));
  // A broken autosave is not offered.
  std::ofstream(dir / "a.autosave.json") << "{ not json";
  EXPECT_FALSE(recovery_candidate(file));
  EXPECT_THROW(Autosaver({.interval_s = 0}), InputError);
}

TEST(RecentFiles, NewestFirstWithoutDuplicatesAndBounded) {
  const test::ScopedTempDir tmp("recent");
  const fs::path& dir = tmp.path();
  RecentFiles r(dir / "cfg" / "recent.json", 3);
  r.load();  // missing file: empty
  EXPECT_TRUE(r.entries().empty());
  r.add("demo");
  r.add((dir / "x.ply").string());
  r.add((dir / "y.ply").string());
  r.add("demo");
  ASSERT_EQ(r.entries().size(), 3u);
  EXPECT_EQ(r.entries()[0], "demo");
  EXPECT_EQ(r.entries()[1], (dir / "y.ply").string());
  r.add((dir / "z.ply").string());
  EXPECT_EQ(r.entries().size(), 3u);
  EXPECT_EQ(r.entries().back(), (dir / "y.ply").string());
  r.save();
  RecentFiles back(dir / "cfg" / "recent.json", 3);
  back.load();
  EXPECT_EQ(back.entries(), r.entries());
  std::ofstream(dir / "bad.json") << "[1, 2]";
  RecentFiles bad(dir / "bad.json");
  EXPECT_THROW(bad.load(), FormatError);
}

TEST(Script, ParsesCommandsAndRejectsMistakesWithTheLine) {
  const auto s = parse_script(
      "# a session\nopen demo\n\nview 0 10   # front\nnew-layer ears\n"
      "add-handle 200 120\ndrag-handle 0 15 -4 10\ndepth off\nscreenshot pane2 a.png\nquit\n");
  ASSERT_EQ(s.size(), 8u);
  EXPECT_EQ(s[0].name, "open");
  EXPECT_EQ(s[1].line, 4);
  EXPECT_DOUBLE_EQ(s[1].number(1), 10.0);
  EXPECT_EQ(s[4].integer(0), 0);
  EXPECT_DOUBLE_EQ(s[4].number(3), 10.0);
  EXPECT_NE(error_of("open demo\nfly 1").find("line 2: unknown command 'fly'"), std::string::npos);
  EXPECT_NE(error_of("view 10").find("line 1"), std::string::npos);
  EXPECT_NE(error_of("view 10 abc").find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("depth near").find("off"), std::string::npos);
  EXPECT_NE(error_of("add-handle 1 nan").find("not a finite number"), std::string::npos);
  EXPECT_EQ(s[4].integer(1), 15);
  EXPECT_THROW(s[4].integer(2), FormatError);  // -4 is not an index
  EXPECT_THROW(load_script("/nonexistent/session.txt"), IoError);
}

TEST(Script, RegionAndFramingCommands) {
  const auto s = parse_script(
      "lasso 10,20 30.5,20 30,-4e1\npick 12 40\nclear-region\nexpect-region pick\n"
      "double-click pane3 200 180\nframe-region\nframe-all\nzoom 0.3\nexpect-target 0.5 0 -1 0.01\n");
  ASSERT_EQ(s.size(), 9u);
  EXPECT_EQ(s[0].point(1), Eigen::Vector2d(30.5, 20));
  EXPECT_EQ(s[0].point(2), Eigen::Vector2d(30, -40));
  EXPECT_DOUBLE_EQ(s[4].number(2), 180.0);
  EXPECT_DOUBLE_EQ(s[8].number(2), -1.0);
  EXPECT_NE(error_of("lasso 1,2 3,4").find("takes 3.."), std::string::npos);
  for (const char* bad : {"lasso 1,2 3,4 5", "lasso 1,2 3,4 5,", "lasso 1,2 3,4 ,5", "lasso 1,2 3,4 5,6,7",
                          "lasso 1,2 3,4 nan,1"})
    EXPECT_NE(error_of(bad).find("is not a point X,Y"), std::string::npos) << bad;
  EXPECT_NE(error_of("expect-region lasso").find("none, polygon, pick or mask"), std::string::npos);
  EXPECT_NE(error_of("double-click pane3 1").find("takes 3"), std::string::npos);
  EXPECT_NE(error_of("double-click pane3 1 x").find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("zoom 0").find("zoom takes a factor > 0"), std::string::npos);
  EXPECT_NE(error_of("expect-target 1 2 3").find("takes 4"), std::string::npos);
}

}  // namespace
}  // namespace anamorph::studio
