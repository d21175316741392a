// The command line on glTF splats (KHR_gaussian_splatting): `convert` both ways (a PLY back byte for
// byte), `info`, `bake` of a splat project to .glb (the same splats as its .ply bake), and a bad .glb
// as a one-line error.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_run.h"
#include "demo_edit.h"

namespace {

using cli_test::run;

std::string read_all(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class CliSplatGltf : public cli_test::CliTest {};

TEST_F(CliSplatGltf, ConvertBothWaysAndInfo) {
  ASSERT_EQ(run("convert demo:2000 " + path("s.ply")).code, 0);
  const auto to_glb = run("convert " + path("s.ply") + " " + path("s.glb"));
  ASSERT_EQ(to_glb.code, 0) << to_glb.out;
  EXPECT_NE(to_glb.out.find("2000 splats"), std::string::npos) << to_glb.out;
  const auto info = run("info " + path("s.glb"));
  ASSERT_EQ(info.code, 0) << info.out;
  EXPECT_NE(info.out.find("format: glTF KHR_gaussian_splatting"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("sh degree: 3"), std::string::npos) << info.out;
  ASSERT_EQ(run("convert " + path("s.glb") + " " + path("back.ply")).code, 0);
  EXPECT_EQ(read_all(path("back.ply")), read_all(path("s.ply")));
  ASSERT_EQ(run("convert " + path("s.glb") + " " + path("s.gltf")).code, 0);
  ASSERT_EQ(run("convert " + path("s.gltf") + " " + path("back2.ply")).code, 0);
  EXPECT_EQ(read_all(path("back2.ply")), read_all(path("s.ply")));
}

TEST_F(CliSplatGltf, BakeOfASplatProjectToGlb) {
  ASSERT_EQ(run("convert demo:3000 " + path("s.glb")).code, 0);
  ASSERT_EQ(run("new " + path("s.glb") + " -o " + path("p.anamorph.json")).code, 0);
  cli_test::write_ear_pull_handles(path("h.json"));
  const auto edit = run("edit " + path("p.anamorph.json") +
                        " --add-layer --view 0,0 --size 200x200 --handles " + path("h.json"));
  if (no_gl(edit)) GTEST_SKIP() << "no headless GL here: " << edit.out;
  ASSERT_EQ(edit.code, 0) << edit.out;
  for (const char* out : {"b.glb", "b.ply"}) {
    const auto bake = run("bake " + path("p.anamorph.json") + " --view 10,0 -o " + path(out));
    ASSERT_EQ(bake.code, 0) << bake.out;
  }
  ASSERT_EQ(run("convert " + path("b.glb") + " " + path("b2.ply")).code, 0);
  EXPECT_EQ(read_all(path("b2.ply")), read_all(path("b.ply")));
  ASSERT_EQ(run("convert " + path("s.glb") + " " + path("s.ply")).code, 0);
  EXPECT_NE(read_all(path("b.ply")), read_all(path("s.ply"))) << "the layer moved nothing";
}

TEST_F(CliSplatGltf, BadGlbIsAOneLineError) {
  ASSERT_EQ(run("convert demo:100 " + path("s.glb")).code, 0);
  std::string bytes = read_all(path("s.glb"));
  bytes.resize(bytes.size() - 40);  // the binary chunk cut short
  std::ofstream(path("bad.glb"), std::ios::binary) << bytes;
  const auto r = run("convert " + path("bad.glb") + " " + path("x.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_EQ(r.out.rfind("anamorph: error: ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("bad.glb"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;
  EXPECT_FALSE(std::filesystem::exists(path("x.ply")));
}

}  // namespace
