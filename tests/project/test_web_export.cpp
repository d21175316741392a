// The web export's library side: field.bin's layout and manifest, the model (.spz by default, PLY, a
// mesh as .glb), the VDG triangulation in the manifest, the folder written atomically, and
// the refusals (existing folder, --force on a non-export, missing or changed model, too many splats,
// missing runtime), a skinned character's glb and layer groups. The page itself is tested in a browser by
// tests/web/test_export_web.mjs (and test_web_character.mjs for characters).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_character.h"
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

// The layer most tests export: disc_rig's.
ProjectLayer disc_layer() {
  ProjectLayer l;
  l.name = "disc";
  l.rig = disc_rig();
  return l;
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
         {"src/index.html", "src/anamorph-field.js", "src/anamorph-player.js", "src/anamorph-views.js",
          "node_modules/three/build/three.module.js", "node_modules/three/build/three.core.js",
          "node_modules/three/examples/jsm/postprocessing/Pass.js",
          "node_modules/three/examples/jsm/controls/OrbitControls.js",
          "node_modules/three/examples/jsm/loaders/GLTFLoader.js",
          "node_modules/three/examples/jsm/utils/BufferGeometryUtils.js", "node_modules/three/LICENSE",
          "node_modules/@sparkjsdev/spark/dist/spark.module.js", "node_modules/@sparkjsdev/spark/LICENSE"}) {
      fs::create_directories((runtime / f).parent_path());
      std::ofstream(runtime / f) << f;
    }
    // A project on a model file (so that it can go missing or change).
    DemoOptions demo;
    demo.splat_count = 500;
    write_splats_ply(dir / "model.ply", make_demo_splats(demo));
    project_path = save_project_on((dir / "model.ply").string(), "p");
  }
  void TearDown() override { fs::remove_all(dir); }
  WebExportInputs inputs() const { return {project_path, "// field\n", runtime}; }
  // A project on `model` with `layers`, saved as dir/NAME.anamorph.json: its path.
  fs::path save_project_on(const std::string& model, const std::string& name,
                           const std::vector<ProjectLayer>& layers = {disc_layer()}) const {
    const fs::path path = dir / (name + ".anamorph.json");
    Project p = new_project(model, path);
    p.layers = layers;
    save_project(path, p);
    return path;
  }
  // The inputs that export that project.
  WebExportInputs inputs_on(const std::string& model, const std::string& name,
                            const std::vector<ProjectLayer>& layers = {disc_layer()}) const {
    WebExportInputs in = inputs();
    in.project_path = save_project_on(model, name, layers);
    return in;
  }
  // field.json of the export in dir/OUT.
  nlohmann::json manifest(const std::string& out = "out") const {
    return nlohmann::json::parse(slurp(dir / out / "field.json"));
  }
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
        "model.spz", "vendor/spark/spark.module.js", "vendor/three/three.module.js",
        "vendor/three/addons/controls/OrbitControls.js", "anamorph-export.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::exists(out / "model.ply"));  // SPZ is the default
  EXPECT_EQ(slurp(out / "field.glsl"), "// field\n");
  EXPECT_EQ(read_splats(out / "model.spz").size(), 500u);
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
  EXPECT_EQ(m["model"]["file"], "model.spz");
  EXPECT_EQ(m["framing"]["width"].get<int>(), 800);
}

// The .spz in the export reads back (with our reader) to the project's model within SPZ's quantisation
// (io/splat_io.h): positions to 2^-12 (half a step after rounding), log scales to 1/16, opacity to 1/255
// after the sigmoid, DC colour to 1/(0.15*255), rotations 9 bits per component; --format ply keeps it
// exactly.
TEST_F(WebExport, SpzModelReadsBackToTheModelWithinQuantisation) {
  const SplatCloud model = read_splats(dir / "model.ply");
  export_web(dir / "out", inputs());
  const SplatCloud back = read_splats(dir / "out" / "model.spz");
  ASSERT_EQ(back.size(), model.size());
  ASSERT_EQ(back.sh_degree, model.sh_degree);
  const auto sigmoid = [](float x) { return 1.0f / (1.0f + std::exp(-x)); };
  float pos = 0, scale = 0, opacity = 0, colour = 0, angle = 0;
  for (size_t i = 0; i < model.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    pos = std::max(pos, (back.positions.row(r) - model.positions.row(r)).cwiseAbs().maxCoeff());
    scale = std::max(scale, (back.log_scales.row(r) - model.log_scales.row(r)).cwiseAbs().maxCoeff());
    opacity = std::max(opacity, std::abs(sigmoid(back.opacity_logits[r]) - sigmoid(model.opacity_logits[r])));
    colour = std::max(colour, (back.sh_dc.row(r) - model.sh_dc.row(r)).cwiseAbs().maxCoeff());
    angle = std::max(angle, back.unit_rotation(i).angularDistance(model.unit_rotation(i)));
  }
  EXPECT_LE(pos, 0.5f / 4096 + 1e-6f);
  EXPECT_LE(scale, 0.5f / 16 + 1e-5f);
  EXPECT_LE(opacity, 0.5f / 255 + 1e-5f);
  EXPECT_LE(colour, 0.5f / (0.15f * 255) + 1e-5f);
  EXPECT_LE(angle, 0.01f);       // 9 bits over [-1/sqrt 2, 1/sqrt 2] per component: < 0.6 degrees
  EXPECT_GT(pos + scale, 0.0f);  // it is the quantised file, not a copy of the PLY
  // The compact format is much smaller than the PLY of the same model.
  EXPECT_LT(fs::file_size(dir / "out" / "model.spz"), fs::file_size(dir / "model.ply") / 3);

  WebExportOptions ply;
  ply.format = WebModelFormat::kPly;
  export_web(dir / "out_ply", inputs(), ply);
  EXPECT_FALSE(fs::exists(dir / "out_ply" / "model.spz"));
  const SplatCloud same = read_splats(dir / "out_ply" / "model.ply");
  EXPECT_EQ(same.positions, model.positions);
  EXPECT_EQ(same.log_scales, model.log_scales);
  EXPECT_EQ(manifest("out_ply")["model"]["file"], "model.ply");
}

// --format sog: model.sog, our SOG writer's bundle of the same model, in the model's axes (flip_yz
// false: SOG stores the PLY frame); it reads back to the model within SOG's quantisation (16-bit
// log-mapped positions, 8-bit opacity and rotations; codebooks for scales and colours).
TEST_F(WebExport, SogModelIsTheModelsSog) {
  const SplatCloud model = read_splats(dir / "model.ply");
  WebExportOptions sog;
  sog.format = WebModelFormat::kSog;
  export_web(dir / "out_sog", inputs(), sog);
  EXPECT_FALSE(fs::exists(dir / "out_sog" / "model.spz"));
  const nlohmann::json m = manifest("out_sog")["model"];
  EXPECT_EQ(m["file"], "model.sog");
  EXPECT_EQ(m["flip_yz"], false);
  SplatReadInfo info;
  const SplatCloud back = read_splats(dir / "out_sog" / "model.sog", &info);
  EXPECT_EQ(info.format, SplatFormat::kSog);
  ASSERT_EQ(back.size(), model.size());
  // The writer reorders the splats (Morton order): compare each with its nearest.
  const float extent =
      (model.positions.colwise().maxCoeff() - model.positions.colwise().minCoeff()).maxCoeff();
  float worst = 0;
  for (size_t i = 0; i < back.size(); i += 97) {
    const auto r = static_cast<Eigen::Index>(i);
    Eigen::Index at = 0;
    const float d = (model.positions.rowwise() - back.positions.row(r)).rowwise().norm().minCoeff(&at);
    worst = std::max(worst, d);
  }
  EXPECT_LT(worst, 1e-3f * extent);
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

// A VDG project exports (the VDG blend was refused before): the manifest names the blend and carries the
// key-view triangulation the page needs to redo DeformationField's weights (each triangulated view's
// layer, -1 for the automatic identity views; weights per distinct direction through the hull's faces).
TEST_F(WebExport, VdgProjectCarriesItsKeyViewTriangulation) {
  Project p = load_project(project_path);
  p.blend = BlendMode::kVdg;
  save_project(project_path, p);
  export_web(dir / "out", inputs());
  const auto m = manifest();
  EXPECT_EQ(m["blend"], "vdg");
  ASSERT_TRUE(m.contains("vdg"));
  const auto& v = m["vdg"];
  const DeformationField field = build_field(p);
  ASSERT_EQ(v["views"].size(), 1 + field.vdg_auto_identity_views().size());
  EXPECT_EQ(v["views"][0]["layer"], 0);
  for (size_t i = 1; i < v["views"].size(); ++i) EXPECT_EQ(v["views"][i]["layer"], -1);
  EXPECT_EQ(v["mode"], "faces");
  EXPECT_GE(v["faces"].size(), 4u);
  const size_t real = v["real"].get<size_t>();
  EXPECT_EQ(v["shares"].size(), v["directions"].size() - real);
  // The key view's own direction is one of the distinct directions, and its group points at it.
  const Eigen::Vector3d key = orbit_direction(p.layers[0].rig.view);
  const auto& d = v["directions"][v["views"][0]["group"].get<size_t>()];
  EXPECT_NEAR((Eigen::Vector3d(d[0], d[1], d[2]) - key).norm(), 0.0, 1e-12);
  // The composition manifest has no triangulation.
  p.blend = BlendMode::kComposition;
  save_project(project_path, p);
  WebExportOptions force;
  force.force = true;
  export_web(dir / "out", inputs(), force);
  const auto c = manifest();
  EXPECT_EQ(c["blend"], "composition");
  EXPECT_FALSE(c.contains("vdg"));
}

// A mesh project exports its mesh as one .glb (meshes were refused before) that reads back with its
// triangles, and the manifest says "mesh" with the counts the page checks.
TEST_F(WebExport, MeshProjectWritesAGlb) {
  const WebExportResult r = export_web(dir / "out", inputs_on("demo-mesh", "mesh"));
  EXPECT_EQ(r.splats, 0u);
  EXPECT_TRUE(fs::exists(dir / "out" / "model.glb"));
  EXPECT_FALSE(fs::exists(dir / "out" / "model.spz"));
  const auto m = manifest();
  EXPECT_EQ(m["model"]["kind"], "mesh");
  EXPECT_EQ(m["model"]["file"], "model.glb");
  const std::vector<TriMesh> back = read_meshes(dir / "out" / "model.glb");
  size_t tris = 0;
  for (const TriMesh& t : back) tris += static_cast<size_t>(t.faces.rows());
  EXPECT_EQ(m["model"]["triangles"].get<size_t>(), tris);
  EXPECT_GT(tris, 100u);
  for (const TriMesh& t : back) EXPECT_EQ(t.normals.rows(), t.vertices.rows());
}

// A project on the rigged demo bunny: the .glb keeps the skeleton, weights and clip (the bind mesh bit for
// bit), and field.json's "character" carries each layer group's range, anchor, the anchor's matrix and
// every joint's skinning matrix at the group's authoring pose, exactly (JSON doubles round-trip).
TEST_F(WebExport, CharacterKeepsItsSkinAndWritesItsLayerGroups) {
  ProjectLayer rest = disc_layer();
  rest.name = "rest";
  rest.anchor = "head";
  ProjectLayer turned = rest;
  turned.name = "turned";
  turned.clip = "turn_and_wave";
  turned.time = 2.0;
  turned.anchor = "body";
  export_web(dir / "out", inputs_on("demo-character", "character", {rest, turned}));
  const Model ref = make_demo_character();
  const Model back = load_model(dir / "out" / "model.glb");
  ASSERT_EQ(back.meshes.size(), 1u);
  EXPECT_EQ(back.character.skeleton.joints.size(), ref.character.skeleton.joints.size());
  ASSERT_EQ(back.character.clips.size(), 1u);
  EXPECT_EQ(back.character.clips[0].name, "turn_and_wave");
  EXPECT_TRUE(back.meshes[0].vertices == ref.meshes[0].vertices);
  EXPECT_TRUE(back.meshes[0].skin.joints == ref.meshes[0].skin.joints);
  EXPECT_TRUE(back.meshes[0].skin.weights == ref.meshes[0].skin.weights);

  const auto m = manifest();
  ASSERT_TRUE(m.contains("character"));
  const auto& c = m["character"];
  EXPECT_EQ(c["joints"].size(), 7u);
  EXPECT_EQ(c["joints"][2], "head");
  EXPECT_EQ(c["clips"][0]["duration"].get<double>(), 4.0);
  ASSERT_EQ(c["groups"].size(), 2u);
  const auto& g0 = c["groups"][0];
  const auto& g1 = c["groups"][1];
  EXPECT_EQ(g0["first"], 0);
  EXPECT_EQ(g0["count"], 1);
  EXPECT_EQ(g0["anchor"], ref.character.skeleton.find("head"));
  EXPECT_TRUE(g0["identity"].get<bool>());
  EXPECT_TRUE(g0["pose"]["clip"].is_null());
  EXPECT_EQ(g1["first"], 1);
  EXPECT_EQ(g1["anchor"], ref.character.skeleton.find("body"));
  EXPECT_FALSE(g1["identity"].get<bool>());
  EXPECT_EQ(g1["pose"]["clip"], "turn_and_wave");
  EXPECT_EQ(g1["pose"]["time"].get<double>(), 2.0);
  const CharacterPose pose = pose_character(ref.character, {.clip = 0, .time = 2.0});
  const auto body = static_cast<size_t>(ref.character.skeleton.find("body"));
  for (int e = 0; e < 16; ++e)
    EXPECT_EQ(g1["anchor_world"][static_cast<size_t>(e)].get<double>(), pose.joint_world[body](e % 4, e / 4));
  ASSERT_EQ(g1["skinning"].size(), 12 * pose.skinning.size());
  for (size_t j = 0; j < pose.skinning.size(); ++j)
    for (int e = 0; e < 12; ++e)
      EXPECT_EQ(g1["skinning"][12 * j + static_cast<size_t>(e)].get<double>(),
                pose.skinning[j](e / 4, e % 4));
}

// three.js skins with four influences: a vertex with more is refused, naming the model and the vertex.
TEST_F(WebExport, RefusesASkinWithMoreThanFourInfluences) {
  Model rig = make_demo_character();
  SkinWeights& s = rig.meshes[0].skin;
  s.joints(3, 4) = 1;
  s.weights(3, 4) = 0.25f;
  s.weights(3, 0) -= 0.25f;
  save_model(dir / "rig8.glb", rig);
  const std::string e = error_of(dir / "out", inputs_on((dir / "rig8.glb").string(), "rig8"));
  EXPECT_NE(e.find("rig8.glb"), std::string::npos) << e;
  EXPECT_NE(e.find("vertex 3"), std::string::npos) << e;
  EXPECT_NE(e.find("at most 4"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(dir / "out"));
}
