// The web export's library side: field.bin's layout and manifest, the folder written atomically, and
// the refusals (existing folder, --force on a non-export, missing or changed model, too many splats,
// missing runtime). The page itself is tested in a browser by tests/web/test_export_web.mjs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/web_export.h"
#include "anamorph/rig/rig.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

Rig disc_rig() {
  OrbitParams cam{.radius = 3.0, .width = 120, .height = 100};
  Image mask(cam.width, cam.height, 1, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if ((x - 60.0) * (x - 60.0) + (y - 50.0) * (y - 50.0) < 35.0 * 35.0) *mask.pixel(x, y) = 255;
  Rig rig = build_rig(mask, {0.3, 0.1}, cam, {{60.5, 30.5}, {60.5, 70.5}});
  rig.handles[0].translation = {4.0, -2.0};
  return rig;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct WebExport : ::testing::Test {
  fs::path dir, runtime, project_path;
  void SetUp() override {
    dir = fs::temp_directory_path() / ("anamorph_web_export_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    // A stand-in runtime: the files export_web copies (their contents do not matter here).
    runtime = dir / "web";
    for (const char* f :
         {"src/index.html", "src/anamorph-field.js", "src/anamorph-player.js",
          "node_modules/three/build/three.module.js", "node_modules/three/build/three.core.js",
          "node_modules/three/examples/jsm/postprocessing/Pass.js",
          "node_modules/three/examples/jsm/controls/OrbitControls.js", "node_modules/three/LICENSE",
          "node_modules/@sparkjsdev/spark/dist/spark.module.js", "node_modules/@sparkjsdev/spark/LICENSE"}) {
      fs::create_directories((runtime / f).parent_path());
      std::ofstream(runtime / f) << f;
    }
    // A project on a model file (so that it can go missing or change).
    DemoOptions demo;
    demo.splat_count = 500;
    write_splats_ply(dir / "model.ply", make_demo_splats(demo));
    project_path = dir / "p.anamorph.json";
    Project p = new_project((dir / "model.ply").string(), project_path);
    ProjectLayer l;
    l.name = "disc";
    l.rig = disc_rig();
    p.layers.push_back(l);
    save_project(project_path, p);
  }
  void TearDown() override { fs::remove_all(dir); }
  WebExportInputs inputs() const { return {project_path, "// field\n", runtime}; }
};

std::string error_of(const fs::path& out, const WebExportInputs& in, const WebExportOptions& o = {}) {
  try {
    export_web(out, in, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_F(WebExport, WritesTheFolderWithAConsistentBinaryAndManifest) {
  const fs::path out = dir / "out";
  const WebExportResult r = export_web(out, inputs());
  EXPECT_EQ(r.splats, 500u);
  EXPECT_EQ(r.layers, 1u);
  for (const char* f :
       {"index.html", "anamorph-field.js", "anamorph-player.js", "field.glsl", "field.json", "field.bin",
        "model.ply", "vendor/spark/spark.module.js", "vendor/three/three.module.js",
        "vendor/three/addons/controls/OrbitControls.js", "anamorph-export.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_EQ(slurp(out / "field.glsl"), "// field\n");
  EXPECT_EQ(read_splats(out / "model.ply").size(), 500u);
  // No temporary left beside it.
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".out.tmp"), std::string::npos);

  // The binary is the packed field, at the manifest's offsets.
  const Project p = load_project(project_path);
  const DeformationField field = build_field(p);
  FieldGpuOptions go;
  go.width = kWebMaxTextureSize;
  const FieldGpuData d = pack_field_gpu(field, go);
  const std::string bin = slurp(out / "field.bin");
  EXPECT_EQ(bin, web_field_binary(d));
  ASSERT_EQ(bin.substr(0, 8), "ANMFIELD");
  uint32_t head[6];
  std::memcpy(head, bin.data() + 8, sizeof head);
  EXPECT_EQ(head[0], 1u);
  EXPECT_EQ(head[1], 2048u);
  EXPECT_EQ(static_cast<int>(head[2]), d.layer_rows());
  const auto m = nlohmann::json::parse(slurp(out / "field.json"));
  EXPECT_EQ(m["format"], "anamorph-web-field");
  EXPECT_EQ(m["bytes"].get<size_t>(), bin.size());
  const auto& off = m["tables"]["offsets"];
  EXPECT_EQ(0,
            std::memcmp(bin.data() + off["tri_map"].get<size_t>(), d.tri_map.data(), 4 * d.tri_map.size()));
  EXPECT_EQ(0, std::memcmp(bin.data() + off["uints"].get<size_t>(), d.uints.data(), 4 * d.uints.size()));
  EXPECT_EQ(off["tri_map"].get<size_t>() + 4 * d.tri_map.size(), bin.size());
  ASSERT_EQ(m["layers"].size(), 1u);
  EXPECT_NEAR(m["layers"][0]["view"]["azimuth_deg"].get<double>(), rad_to_deg(0.3), 1e-9);
  // σ = 1/(2w²), w = 15° in radians: the player's B_k(v) is DeformationField's.
  const double w = deg_to_rad(15.0);
  EXPECT_NEAR(m["layers"][0]["basis"]["sigma_azimuth"].get<double>(), 1.0 / (2 * w * w), 1e-9);
  EXPECT_EQ(m["model"]["splats"].get<size_t>(), 500u);
  EXPECT_EQ(m["framing"]["width"].get<int>(), 800);
}

TEST_F(WebExport, RefusesAnExistingFolderAndReplacesOnlyAnExport) {
  const fs::path out = dir / "out";
  export_web(out, inputs());
  EXPECT_NE(error_of(out, inputs()).find("exists (pass --force"), std::string::npos);
  WebExportOptions force;
  force.force = true;
  EXPECT_EQ(error_of(out, inputs(), force), "");
  const fs::path mine = dir / "mine";
  fs::create_directories(mine);
  std::ofstream(mine / "notes.txt") << "keep";
  EXPECT_NE(error_of(mine, inputs(), force).find("not an Anamorph web export"), std::string::npos);
  EXPECT_TRUE(fs::exists(mine / "notes.txt"));
  std::ofstream(dir / "file") << "x";
  EXPECT_NE(error_of(dir / "file", inputs(), force).find("not a folder"), std::string::npos);
}

TEST_F(WebExport, RefusesAMissingOrChangedModel) {
  std::ofstream(dir / "model.ply", std::ios::app) << "changed";
  const std::string changed = error_of(dir / "out", inputs());
  EXPECT_NE(changed.find("changed since the project was made"), std::string::npos) << changed;
  fs::remove(dir / "model.ply");
  const std::string missing = error_of(dir / "out", inputs());
  EXPECT_NE(missing.find("is missing"), std::string::npos) << missing;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST_F(WebExport, RefusesTooManySplatsNamingTheLimit) {
  WebExportOptions o;
  o.max_splats = 499;
  const std::string e = error_of(dir / "out", inputs(), o);
  EXPECT_NE(e.find("500 splats"), std::string::npos) << e;
  EXPECT_NE(e.find("at most 499"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(dir / "out"));
  // The default limit is WebGL2's guaranteed 2D array texture (2048 x 2048 x 256).
  EXPECT_EQ(kWebMaxSplats, size_t{1} << 30);
}

TEST_F(WebExport, RefusesAMissingRuntimeNamingNpmCi) {
  WebExportInputs in = inputs();
  in.runtime_dir = dir / "nowhere";
  const std::string e = error_of(dir / "out", in);
  EXPECT_NE(e.find("npm ci"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(dir / "out"));
}
