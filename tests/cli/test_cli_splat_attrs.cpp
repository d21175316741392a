// Splat attributes and .ksplat end to end: `info` lists a PLY's extra properties, elements and
// comments; `convert` to PLY keeps them bit-exactly and to .spz/.splat warns naming what it drops;
// a project's `bake` carries them through the deformation unchanged; .ksplat files convert, describe
// themselves and serve as a project's model.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "../io/ksplat_encoder.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "cli_run.h"
#include "demo_edit.h"

namespace fs = std::filesystem;
using namespace anamorph;
using cli_test::run;
using cli_test::RunResult;

namespace {

class CliSplatAttrs : public cli_test::CliTest {};

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The demo bunny's splats with what a trainer adds: a per-splat label and feature, a camera element
// with a list, a metadata element after the splats, and comments.
SplatCloud trainer_splats() {
  SplatCloud c = make_demo_splats({.splat_count = 3000, .sh_degree = 1});
  ExtraProperty label{"label", "uchar", {}}, feature{"feature_0", "float", {}};
  for (size_t i = 0; i < c.size(); ++i) {
    label.bytes.push_back(static_cast<uint8_t>(i % 7));
    const float f = 0.001f * static_cast<float>(i);
    const auto* b = reinterpret_cast<const uint8_t*>(&f);
    feature.bytes.insert(feature.bytes.end(), b, b + 4);
  }
  c.extras = {label, feature};
  c.ply_comments = {"comment trained by a test", "obj_info iterations 30000"};
  c.extra_elements.push_back({"camera",
                              2,
                              {{"fx", "float", ""}, {"ids", "int", "uchar"}},
                              {0, 0, 0x80, 0x3f, 1, 9, 0, 0, 0, 0, 0, 0, 0x40, 0}});
  c.extra_elements.push_back({"metadata", 1, {{"version", "uint", ""}}, {5, 0, 0, 0}});
  c.extra_elements_before = 1;
  return c;
}

}  // namespace

TEST_F(CliSplatAttrs, InfoListsThemConvertKeepsThemOrSaysWhatItDrops) {
  write_splats_ply(path("s.ply"), trainer_splats());
  RunResult r = run("info " + path("s.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("extra properties: label(uchar) feature_0(float)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("extra element: camera (2 rows): fx(float) ids(list uchar int)\n"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("extra element: metadata (1 rows): version(uint)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("header: obj_info iterations 30000\n"), std::string::npos) << r.out;

  r = run("convert " + path("s.ply") + " " + path("t.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
  EXPECT_TRUE(slurp(path("s.ply")) == slurp(path("t.ply"))) << "convert to PLY is not bit-exact";

  for (const char* ext : {"spz", "splat"}) {
    r = run("convert " + path("s.ply") + " " + path(std::string("s.") + ext));
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("anamorph: warning: '" + path(std::string("s.") + ext) +
                         "' keeps no extra PLY data: dropped properties label (uchar), feature_0 (float); "
                         "elements camera (2 rows), metadata (1 rows); 2 header comment line(s)\n"),
              std::string::npos)
        << r.out;
    EXPECT_EQ(read_splats(path(std::string("s.") + ext)).size(), 3000u);
  }
}

// A bake deforms the splats and carries everything else through in the same order and types.
TEST_F(CliSplatAttrs, BakeCarriesThemThroughTheDeformation) {
  const SplatCloud src = trainer_splats();
  write_splats_ply(path("s.ply"), src);
  const std::string proj = path("p.anamorph.json");
  ASSERT_EQ(run("new " + path("s.ply") + " -o " + proj).code, 0);
  cli_test::write_ear_pull_handles(path("h.json"));
  const RunResult e = run("edit " + proj + " --add-layer --view 0,0 --size 200x200 --width 20,20 --handles " +
                          path("h.json"));
  if (no_gl(e)) GTEST_SKIP() << "no headless GL here: " << e.out;
  ASSERT_EQ(e.code, 0) << e.out;
  const RunResult b = run("bake " + proj + " --view 0,0 -o " + path("baked.ply"));
  ASSERT_EQ(b.code, 0) << b.out;
  const SplatCloud baked = read_splats(path("baked.ply"));
  ASSERT_EQ(baked.size(), src.size());
  EXPECT_GT((baked.positions - src.positions).cwiseAbs().maxCoeff(), 1e-3f) << "the edit moved nothing";
  ASSERT_EQ(baked.extras.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(baked.extras[k].name, src.extras[k].name);
    EXPECT_EQ(baked.extras[k].type, src.extras[k].type);
    EXPECT_EQ(baked.extras[k].bytes, src.extras[k].bytes);
  }
  EXPECT_EQ(baked.ply_comments, src.ply_comments);
  ASSERT_EQ(baked.extra_elements.size(), 2u);
  EXPECT_EQ(baked.extra_elements_before, 1u);
  for (size_t k = 0; k < 2; ++k) EXPECT_EQ(baked.extra_elements[k].bytes, src.extra_elements[k].bytes);
  // The header is the source's, property for property.
  const std::string a = slurp(path("s.ply")), c = slurp(path("baked.ply"));
  EXPECT_EQ(a.substr(0, a.find("end_header")), c.substr(0, c.find("end_header")));
}

TEST_F(CliSplatAttrs, KsplatConvertsDescribesItselfAndServesAProject) {
  const SplatCloud src = make_demo_splats({.splat_count = 2000, .sh_degree = 2});
  {
    std::ofstream out(path("b.ksplat"), std::ios::binary);
    out << test::encode_ksplat(src, {.level = 1, .sections = 2, .bucket_capacity = 256});
  }
  RunResult r = run("info " + path("b.ksplat"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("format: GaussianSplats3D .ksplat"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("splats: 2000\nsh degree: 2"), std::string::npos) << r.out;
  r = run("convert " + path("b.ksplat") + " " + path("b.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  const SplatCloud ply = read_splats(path("b.ply"));
  const SplatCloud direct = read_splats(path("b.ksplat"));
  EXPECT_EQ(ply.positions, direct.positions);
  EXPECT_LT((ply.positions - src.positions).cwiseAbs().maxCoeff(), 1e-3f);
  // A project on the .ksplat: a bake with no edit gives the decoded splats back.
  const std::string proj = path("k.anamorph.json");
  ASSERT_EQ(run("new " + path("b.ksplat") + " -o " + proj).code, 0);
  r = run("bake " + proj + " --view 0,0 -o " + path("k.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  const SplatCloud baked = read_splats(path("k.ply"));
  EXPECT_EQ(baked.positions, direct.positions);
  EXPECT_EQ(baked.sh_rest, direct.sh_rest);
  // Bad input: one line naming the file.
  {
    std::ofstream out(path("bad.ksplat"), std::ios::binary);
    out << std::string(5000, '\0');
  }
  r = run("info " + path("bad.ksplat"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("anamorph: error: .ksplat file '" + path("bad.ksplat") + "': unsupported version 0.0"),
            std::string::npos)
      << r.out;
  r = run("convert " + path("b.ply") + " " + path("out.ksplat"));
  EXPECT_EQ(r.code, 1) << r.out;
}
