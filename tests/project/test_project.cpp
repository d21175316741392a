// Project files: round trip, validation of broken and newer files, checksums, field building.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/lift.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

// A rig on a filled disc with two handles, one of them moved.
Rig disc_rig() {
  OrbitParams cam{.radius = 3.0, .width = 120, .height = 100};
  Image mask(cam.width, cam.height, 1, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if ((x - 60.0) * (x - 60.0) + (y - 50.0) * (y - 50.0) < 35.0 * 35.0) *mask.pixel(x, y) = 255;
  Rig rig = build_rig(mask, {0.3, 0.1}, cam, {{60.5, 30.5}, {60.5, 70.5}});
  rig.handles[0].translation = {4.0, -2.0};
  rig.handles[1].rotation = 0.1;
  return rig;
}

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("anamorph_project_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(Project, RoundTripsExactly) {
  Project p;
  p.model_path = "demo";
  ProjectLayer l;
  l.name = "ears";
  l.basis = {.kind = BasisKind::kGeodesic, .width_azimuth_deg = 20.0, .width_polar_deg = 12.5};
  l.depth.use_range = true;
  l.depth.near = 2.0;
  l.depth.far = 3.5;
  l.rig = disc_rig();
  p.layers.push_back(l);
  l.name = "second";
  l.enabled = false;
  p.layers.push_back(l);
  const std::string text = project_to_json(p);
  const Project q = project_from_json(text);
  EXPECT_EQ(project_to_json(q), text);
  ASSERT_EQ(q.layers.size(), 2u);
  EXPECT_EQ(q.layers[0].name, "ears");
  EXPECT_FALSE(q.layers[1].enabled);
  EXPECT_EQ(q.layers[0].basis.kind, BasisKind::kGeodesic);
  EXPECT_EQ(q.layers[0].depth.far, 3.5);
  EXPECT_EQ(q.layers[0].rig.weights, p.layers[0].rig.weights);
  EXPECT_EQ(q.layers[0].rig.handles[0].translation, p.layers[0].rig.handles[0].translation);
}

TEST(Project, RejectsBrokenAndNewerFiles) {
  EXPECT_THROW(project_from_json("{not json"), FormatError);
  EXPECT_THROW(project_from_json(R"({"format": "something-else"})"), FormatError);
  // A number beyond double: nlohmann throws out_of_range (406), not parse_error, while parsing (the
  // project fuzz target's finding, fuzz/regressions/project/); still a FormatError naming JSON.
  try {
    project_from_json(R"({"format": "anamorph-project", "version": 1, "x": 0.87266e6259971648})");
    FAIL() << "a number beyond double was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("not valid JSON"), std::string::npos) << e.what();
  }
  try {
    project_from_json(
        R"({"format": "anamorph-project", "version": 99, "model": {"path": "demo"}, "layers": []})");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
  EXPECT_THROW(project_from_json(R"({"format": "anamorph-project", "version": 1, "layers": []})"),
               FormatError);
  Project p;
  p.model_path = "demo";
  ProjectLayer l;
  l.name = "x";
  l.rig = disc_rig();
  p.layers.push_back(l);
  std::string text = project_to_json(p);
  const auto pos = text.find("\"width_azimuth_deg\": 15.0");
  ASSERT_NE(pos, std::string::npos) << text.substr(0, 400);
  text.replace(pos, std::string("\"width_azimuth_deg\": 15.0").size(), "\"width_azimuth_deg\": 0.0");
  EXPECT_THROW(project_from_json(text), FormatError);
}

TEST(Project, StoresTheModelsUpAxis) {
  Project p;
  p.model_path = "scene.ply";
  const std::string plain = project_to_json(p);
  EXPECT_EQ(plain.find("\"up\""), std::string::npos);  // +y is the default and is not written
  EXPECT_EQ(project_from_json(plain).up, UpAxis::kPlusY);
  p.up = UpAxis::kMinusY;
  const std::string text = project_to_json(p);
  EXPECT_NE(text.find("\"up\": \"-y\""), std::string::npos) << text;
  EXPECT_EQ(project_from_json(text).up, UpAxis::kMinusY);
  std::string bad = text;
  bad.replace(bad.find("\"-y\""), 4, "\"-x\"");
  try {
    project_from_json(bad, "p.anamorph.json");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("up axis"), std::string::npos) << e.what();
  }
}

TEST(Project, RelativeModelPathAndChecksum) {
  const fs::path dir = temp_dir();
  fs::create_directories(dir / "models");
  std::ofstream(dir / "models" / "m.ply") << "ply bytes";
  const fs::path proj = dir / "p.anamorph.json";
  const Project p = new_project((dir / "models" / "m.ply").string(), proj);
  EXPECT_EQ(p.model_path, "models/m.ply");
  EXPECT_EQ(p.model_checksum.rfind("fnv1a64:", 0), 0u);
  save_project(proj, p);
  const Project q = load_project(proj);
  EXPECT_EQ(fs::path(resolve_model_path(q, proj)), (dir / "models" / "m.ply").lexically_normal());
  EXPECT_TRUE(model_matches_checksum(q, proj));
  std::ofstream(dir / "models" / "m.ply") << "changed";
  EXPECT_FALSE(model_matches_checksum(q, proj));
  EXPECT_THROW(new_project((dir / "missing.ply").string(), proj), IoError);
  fs::remove_all(dir);
}

// "demo:N" names the splat bunny with N Gaussians: a project on it stores the name (no file, no
// checksum) and reopens exactly that model; a bad count is one clear error, not a missing file.
TEST(Project, BuiltinDemoWithASplatCount) {
  EXPECT_TRUE(is_builtin_model("demo:1500"));
  EXPECT_TRUE(is_builtin_model("demo-splats:7"));
  EXPECT_FALSE(is_builtin_model("demo-mesh:10"));
  EXPECT_FALSE(is_builtin_model("mydemo:10"));
  EXPECT_EQ(builtin_model_name(1500), "demo:1500");
  const Model a = load_model_or_builtin("demo:1500", {.splat_count = 99});  // the name's count wins
  EXPECT_EQ(a.splats.size(), 1500u);
  EXPECT_EQ(a.splats.positions, make_demo_model(true, {.splat_count = 1500}).splats.positions);
  EXPECT_EQ(load_model_or_builtin("demo", {.splat_count = 99}).splats.size(), 99u);
  const fs::path dir = temp_dir();
  const fs::path proj = dir / "d.anamorph.json";
  const Project p = new_project("demo:1500", proj);
  EXPECT_EQ(p.model_path, "demo:1500");
  EXPECT_TRUE(p.model_checksum.empty());
  save_project(proj, p);
  EXPECT_EQ(resolve_model_path(load_project(proj), proj), "demo:1500");
  EXPECT_TRUE(model_matches_checksum(load_project(proj), proj));
  for (const char* bad : {"demo:", "demo:0", "demo:x", "demo:-5", "demo:99999999999"}) {
    try {
      load_model_or_builtin(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("splat count after ':'"), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

TEST(Project, BuildFieldReproducesRigAtItsView) {
  Project p;
  p.model_path = "demo";
  ProjectLayer l;
  l.name = "disc";
  l.rig = disc_rig();
  p.layers.push_back(l);
  const DeformationField field = build_field(p);
  ASSERT_EQ(field.layer_count(), 1u);
  const Camera cam = make_orbit_camera(l.rig.view, l.rig.camera);
  // A point that projects onto the first handle lands on the handle's target at the layer's view.
  const Eigen::Vector3d p_cam = cam.unproject(l.rig.handles[0].rest, 2.5);
  const Eigen::Vector3d out = field.evaluate_point(cam.to_world(p_cam), l.rig.view, nullptr);
  const Eigen::Vector2d uv = cam.project(out);
  const Eigen::Vector2d target = l.rig.handles[0].rest + l.rig.handles[0].translation;
  EXPECT_NEAR((uv - target).norm(), 0.0, 1e-6);
}

// A layer's camera clip scales with its orbit radius, so the same edit on the same scene in other
// units (a capture in millimetres) is the same field, scaled: Φ_s(s·p) = s·Φ(p) and J_s(s·p) = J(p),
// also for points in the clip's ramp just in front of the camera (where g' enters J). With the
// clip in fixed world units this fails there by the whole displacement.
TEST(LayerDepth, CameraClipScalesWithTheOrbitRadius) {
  LayerRequest small, large;
  small.camera = {.radius = 3.0, .width = 200, .height = 200};
  large.camera = small.camera;
  const double s = 1000.0;
  large.camera.radius *= s;
  const LayerDepth ds = layer_depth(small), dl = layer_depth(large);
  EXPECT_DOUBLE_EQ(ds.min_depth, 1e-3);  // the earlier fixed values at the default radius
  EXPECT_DOUBLE_EQ(ds.min_depth_falloff, 1e-2);
  EXPECT_DOUBLE_EQ(dl.min_depth, s * ds.min_depth);
  EXPECT_DOUBLE_EQ(dl.min_depth_falloff, s * ds.min_depth_falloff);

  const OrbitView v{0.3, 0.1};
  const Camera cs = make_orbit_camera(v, small.camera), cl = make_orbit_camera(v, large.camera);
  const BumpWarp warp({100.0, 100.0}, 80.0, {25.0, -10.0});  // a drag at the image centre
  const Eigen::Vector3d eye = cs.eye();
  const Eigen::Vector3d forward = (small.camera.target - eye).normalized();
  int in_ramp = 0;
  for (double z : {5e-4, 2e-3, 6e-3, 1.05e-2, 0.5, 2.9}) {  // camera depths: clipped, ramp, full
    const Eigen::Vector3d p = eye + z * forward + Eigen::Vector3d(0.2, -0.1, 0.05) * z;
    Eigen::Matrix3d js, jl;
    const Eigen::Vector3d fs = lift_world(warp, cs, ds, p, &js);
    const Eigen::Vector3d fl = lift_world(warp, cl, dl, s * p, &jl);
    EXPECT_LT((fl - s * fs).norm(), 1e-9 * s * (1.0 + p.norm())) << "z = " << z;
    EXPECT_LT((jl - js).norm(), 1e-7 * (1.0 + js.norm())) << "z = " << z;
    const double g = depth_gate(ds, cs.to_camera(p).z());
    in_ramp += g > 0.0 && g < 1.0;
  }
  EXPECT_GE(in_ramp, 2) << "the check must reach into the clip's ramp";
}
