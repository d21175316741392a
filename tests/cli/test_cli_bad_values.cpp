// Bad values inside splat files, end to end: `info` counts each kind, every command that reads a model
// repairs them (warning on stderr) unless --keep-invalid keeps them verbatim (`convert` then gives the
// file back byte for byte), and a project on such a model renders exactly as on the same model cleaned
// by hand and bakes a file without a single non-finite value.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "anamorph/io/image_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/splat_validity.h"
#include "anamorph/project/pipeline.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

using cli_test::run;
using cli_test::RunResult;

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class CliBadValues : public cli_test::CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    // The demo bunny with bad values in a few splats, and the same cloud cleaned by hand by the rules.
    const SplatCloud good = make_demo_splats({.splat_count = 4000, .sh_degree = 1});
    SplatCloud bad = good;
    bad.positions(3, 0) = kNaN;       // dropped
    bad.positions(40, 2) = -kInf;     // dropped
    bad.log_scales(50, 1) = 1e3f;     // absurd: dropped
    bad.opacity_logits[60] = kNaN;    // dropped
    bad.rotations.row(70).setZero();  // identity
    bad.rotations.row(71).setZero();
    bad.sh_rest(80, 2) = kInf;  // 0
    write_splats_ply(path("bad.ply"), bad);
    SplatCloud clean;
    const std::vector<Eigen::Index> drop = {3, 40, 50, 60};
    clean.resize(good.size() - drop.size(), good.sh_degree, good.normals.rows() > 0);
    for (Eigen::Index i = 0, k = 0; i < static_cast<Eigen::Index>(good.size()); ++i) {
      if (std::find(drop.begin(), drop.end(), i) != drop.end()) continue;
      clean.positions.row(k) = good.positions.row(i);
      clean.log_scales.row(k) = good.log_scales.row(i);
      clean.rotations.row(k) = i == 70 || i == 71 ? Eigen::RowVector4f(1, 0, 0, 0) : good.rotations.row(i);
      clean.opacity_logits[k] = good.opacity_logits[i];
      clean.sh_dc.row(k) = good.sh_dc.row(i);
      clean.sh_rest.row(k) = good.sh_rest.row(i);
      if (good.normals.rows() > 0) clean.normals.row(k) = good.normals.row(i);
      if (i == 80) clean.sh_rest(k, 2) = 0.f;
      ++k;
    }
    write_splats_ply(path("clean.ply"), clean);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(CliBadValues, InfoCountsEachKindWhetherRepairedOrKept) {
  RunResult r = run("info " + path("bad.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("bad values (splats as found in the file; repaired or dropped on load):"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("a non-finite or absurd position (|x| > 1e18): 2 (first: splat 3) -> dropped"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(
                "a non-finite or absurd scale (log scale NaN, +inf or > 20): 1 (first: splat 50) -> dropped"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("a non-finite opacity: 1 (first: splat 60) -> dropped"), std::string::npos) << r.out;
  EXPECT_NE(
      r.out.find("a zero or non-finite quaternion: 2 (first: splat 70) -> rotation set to the identity"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("a non-finite SH coefficient: 1 (first: splat 80) -> those coefficients set to 0"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("splats dropped: 4"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("splats: 3996\n"), std::string::npos) << r.out;
  r = run("info --keep-invalid " + path("bad.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("kept as stored, --keep-invalid"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("a zero or non-finite quaternion: 2 (first: splat 70) -> kept"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("splats: 4000\n"), std::string::npos) << r.out;
  r = run("info " + path("clean.ply"));
  EXPECT_NE(r.out.find("bad values: none"), std::string::npos) << r.out;
}

TEST_F(CliBadValues, ConvertRepairsWithAWarningOrKeepsTheFileByteForByte) {
  RunResult r = run("convert " + path("bad.ply") + " " + path("out.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(
      r.out.find("anamorph: warning: '" + path("bad.ply") +
                 "': 2 splats with a non-finite or absurd position (|x| > 1e18) (first: splat 3): dropped"),
      std::string::npos)
      << r.out;
  EXPECT_EQ(bytes_of(path("out.ply")), bytes_of(path("clean.ply")));  // the rules, as applied by hand
  r = run("convert " + path("bad.ply") + " " + path("same.ply") + " --keep-invalid");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("kept as stored"), std::string::npos) << r.out;
  EXPECT_EQ(bytes_of(path("same.ply")), bytes_of(path("bad.ply")));
  // A file whose every splat is bad: one clear error, no output.
  SplatCloud all = make_demo_splats({.splat_count = 10, .sh_degree = 0});
  all.opacity_logits.setConstant(kNaN);
  write_splats_ply(path("all.ply"), all);
  r = run("convert " + path("all.ply") + " " + path("none.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("all its 10 splats have a non-finite or absurd position, scale or opacity"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(path("none.ply")));
}

TEST_F(CliBadValues, AProjectOnABadModelRendersAsTheCleanOneAndBakesFinite) {
  const std::string proj = path("p.anamorph.json");
  ASSERT_EQ(run("new " + path("bad.ply") + " -o " + proj).code, 0);
  const Model bun = make_demo_model(true, {.splat_count = 4000});
  const Camera cam = make_orbit_camera({0.0, 0.0}, frame_model(bun, {.width = 200, .height = 200}));
  {
    std::ofstream s(path("h.json"));
    const Eigen::Vector2d ear =
        cam.project(demo_feature_point("left_ear_tip").position.cast<double>() * 0.97);
    s << "{\"handles\": [{\"at\": [" << ear.x() << ", " << ear.y() << "], \"translate\": [25, 0]}";
    for (const char* pin : {"belly", "left_foot", "right_foot"}) {
      const Eigen::Vector2d at = cam.project(demo_feature_point(pin).position.cast<double>());
      s << ", {\"at\": [" << at.x() << ", " << at.y() << "]}";
    }
    s << "]}";
  }
  RunResult r = run("edit " + proj + " --add-layer --view 0,0 --size 200x200 --width 30,30 --handles " +
                    path("h.json"));
  if (r.code != 0 && r.out.find("EGL") != std::string::npos) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* view : {"0,0", "10,5", "180,-90"}) {
    SCOPED_TRACE(view);
    const std::string args = std::string(" -p ") + proj + " --view " + view + " --size 120x120 -o ";
    r = run("render " + path("bad.ply") + args + path("b.png"));
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_EQ(run("render " + path("clean.ply") + args + path("c.png")).code, 0);
    EXPECT_EQ(read_image(path("b.png")).data, read_image(path("c.png")).data);
    r = run("bake " + proj + " --view " + view + " -o " + path("baked.ply"));
    ASSERT_EQ(r.code, 0) << r.out;
    SplatReadInfo info;
    const SplatCloud baked = read_splats(path("baked.ply"), &info, {.keep_invalid = true});
    EXPECT_EQ(baked.size(), 3996u);
    EXPECT_FALSE(info.defects.any());
  }
}

}  // namespace
