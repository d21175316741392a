// The VDG settings of a project: identity views round-trip, older files load with the default, bad
// values are clear errors, and the field built from the project uses them.
#include <gtest/gtest.h>

#include <string>

#include "anamorph/core/error.h"
#include "anamorph/field/vdg_identity_views.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig.h"

using namespace anamorph;

namespace {

// A project with one layer at azimuth 20°, elevation 10° (a rig on a filled disc).
Project one_layer_project() {
  const OrbitParams cam{.radius = 3.0, .width = 120, .height = 100};
  Image mask(cam.width, cam.height, 1, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if ((x - 60.0) * (x - 60.0) + (y - 50.0) * (y - 50.0) < 35.0 * 35.0) *mask.pixel(x, y) = 255;
  Project p;
  p.model_path = "demo";
  ProjectLayer l;
  l.name = "disc";
  l.rig = build_rig(mask, {deg_to_rad(20), deg_to_rad(10)}, cam, {{60.5, 30.5}, {60.5, 70.5}});
  l.rig.handles[0].translation = {6.0, -3.0};
  p.layers.push_back(l);
  return p;
}

std::string with_vdg(const std::string& vdg) {
  return R"({"format": "anamorph-project", "version": 1, "model": {"path": "demo"}, "blend": "vdg", "vdg": )" +
         vdg + R"(, "layers": []})";
}

}  // namespace

TEST(ProjectVdg, IdentityViewsRoundTripAndOlderFilesKeepTheirText) {
  Project p = one_layer_project();
  // The default (automatic views only) writes nothing new: files from before load and save unchanged.
  const std::string plain = project_to_json(p);
  EXPECT_EQ(plain.find("\"vdg\""), std::string::npos);
  EXPECT_TRUE(project_from_json(plain).vdg.is_default());
  p.blend = BlendMode::kVdg;
  p.vdg.auto_identity_views = false;
  p.vdg.identity_views_deg = {{90.0, 0.0}, {-135.5, 45.25}, {0.0, -90.0}};
  const std::string text = project_to_json(p);
  const Project q = project_from_json(text);
  EXPECT_EQ(project_to_json(q), text);
  EXPECT_FALSE(q.vdg.auto_identity_views);
  EXPECT_EQ(q.vdg.identity_views_deg, p.vdg.identity_views_deg);
  // Either field alone is enough; the other keeps its default.
  const Project only_views =
      project_from_json(with_vdg(R"({"identity_views": [{"azimuth_deg": 180, "polar_deg": 0}]})"));
  EXPECT_TRUE(only_views.vdg.auto_identity_views);
  ASSERT_EQ(only_views.vdg.identity_views_deg.size(), 1u);
  EXPECT_FALSE(project_from_json(with_vdg(R"({"auto_identity_views": false})")).vdg.auto_identity_views);
}

TEST(ProjectVdg, BadSettingsNameTheProblem) {
  const auto expect_error = [](const std::string& vdg, const std::string& needle) {
    try {
      project_from_json(with_vdg(vdg), "p.anamorph.json");
      FAIL() << "accepted " << vdg;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("p.anamorph.json"), std::string::npos) << e.what();
    }
  };
  expect_error("[]", "'vdg' must be an object");
  expect_error(R"({"auto_identity_views": "yes"})", "auto_identity_views");
  expect_error(R"({"identity_views": {}})", "'identity_views' must be an array");
  expect_error(R"({"identity_views": [{"azimuth_deg": 0, "polar_deg": 95}]})", "identity view 1");
  expect_error(R"({"identity_views": [{"azimuth_deg": 0, "polar_deg": 0}, {"polar_deg": 0}]})",
               "identity view 2");
  expect_error(R"({"identity_views": [[0, 0]]})", "identity view 1: must be an object");
  expect_error(R"({"identity_views": [{"azimuth_deg": "east", "polar_deg": 0}]})",
               "'azimuth_deg' must be a number");
  Project p;
  p.vdg.identity_views_deg = {{0.0, 91.0}};
  EXPECT_THROW(vdg_identity_views(p.vdg), InputError);
  EXPECT_THROW(build_field(p), InputError);
}

TEST(ProjectVdg, TheFieldUsesTheProjectsIdentityViews) {
  Project p = one_layer_project();
  p.blend = BlendMode::kVdg;
  const OrbitView key = p.layers[0].rig.view;
  const Eigen::Vector3d x(0.1, 0.2, 0.05);
  {
    // Automatic views: the edit acts at its view and is gone 90° away.
    const DeformationField f = build_field(p);
    EXPECT_EQ(f.options().mode, BlendMode::kVdg);
    EXPECT_EQ(f.vdg_auto_identity_views().size(), static_cast<size_t>(kVdgRingViews));
    EXPECT_EQ(f.weights(key)[0], 1.0);
    EXPECT_TRUE(f.is_identity({key.azimuth + deg_to_rad(90), key.polar}));
    EXPECT_EQ(f.evaluate_point(x, {key.azimuth + deg_to_rad(90), key.polar}, nullptr), x);
  }
  // Automatic views off and no view set: the one key view acts from everywhere (plain VDG).
  p.vdg.auto_identity_views = false;
  EXPECT_EQ(build_field(p).weights({key.azimuth + deg_to_rad(90), key.polar})[0], 1.0);
  // One identity view set 30° to the side: half-way there the edit has half its weight.
  p.vdg.identity_views_deg = {{50.0, 10.0}};
  const DeformationField f = build_field(p);
  ASSERT_EQ(f.vdg_identity_views().size(), 1u);
  EXPECT_NEAR(f.vdg_identity_views()[0].azimuth, deg_to_rad(50.0), 1e-15);
  EXPECT_NEAR(f.weights({deg_to_rad(35), deg_to_rad(10)})[0], 0.5, 0.01);
  EXPECT_EQ(f.weights({deg_to_rad(50), deg_to_rad(10)})[0], 0.0);
  // apply_vdg_settings gives a field built elsewhere the same settings.
  FieldOptions o;
  o.mode = BlendMode::kVdg;
  DeformationField g(o);
  g.add_layer(field_layer(p.layers[0]));
  apply_vdg_settings(p, g);
  EXPECT_FALSE(g.options().vdg_auto_identity_views);
  EXPECT_EQ(g.weights({deg_to_rad(35), deg_to_rad(10)}), f.weights({deg_to_rad(35), deg_to_rad(10)}));
}
