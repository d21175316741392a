// Rig JSON files: bit-exact round trip and validation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "anamorph/core/error.h"
#include "anamorph/rig/rig_io.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

Rig sample_rig() {
  OrbitParams cam;
  cam.target = {0.1, -0.2, 0.3};
  cam.radius = 2.5;
  cam.fov_y = 0.7;
  OrbitView view{0.25, -0.125};
  Rig rig = build_rig(test::ring_mask(), view, cam, {{200, 100}, {300, 200}});
  rig.handles[0].translation = {1.0 / 3.0, -std::sqrt(2.0)};
  rig.handles[1].rotation = std::acos(-1.0) / 7;
  return rig;
}

void expect_identical(const Rig& a, const Rig& b) {
  EXPECT_EQ(a.view.azimuth, b.view.azimuth);
  EXPECT_EQ(a.view.polar, b.view.polar);
  EXPECT_EQ(a.camera.target, b.camera.target);
  EXPECT_EQ(a.camera.radius, b.camera.radius);
  EXPECT_EQ(a.camera.fov_y, b.camera.fov_y);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.mesh_options.min_angle_deg, b.mesh_options.min_angle_deg);
  EXPECT_EQ(a.mesh_options.max_area_px2, b.mesh_options.max_area_px2);
  ASSERT_EQ(a.silhouette.outlines.size(), b.silhouette.outlines.size());
  for (size_t k = 0; k < a.silhouette.outlines.size(); ++k) {
    EXPECT_EQ(a.silhouette.outlines[k].hole, b.silhouette.outlines[k].hole);
    EXPECT_EQ(a.silhouette.outlines[k].points, b.silhouette.outlines[k].points);
  }
  EXPECT_EQ(a.silhouette.hole_seeds, b.silhouette.hole_seeds);
  EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
  EXPECT_EQ(a.mesh.skirt_points, b.mesh.skirt_points);
  EXPECT_EQ(a.mesh.skirt_triangles, b.mesh.skirt_triangles);
  EXPECT_EQ(a.mesh.skirt_box, b.mesh.skirt_box);
  ASSERT_EQ(a.handles.size(), b.handles.size());
  for (size_t j = 0; j < a.handles.size(); ++j) {
    EXPECT_EQ(a.handles[j].rest, b.handles[j].rest);
    EXPECT_EQ(a.handles[j].vertex, b.handles[j].vertex);
    EXPECT_EQ(a.handles[j].translation, b.handles[j].translation);
    EXPECT_EQ(a.handles[j].rotation, b.handles[j].rotation);
  }
  EXPECT_EQ(a.weights, b.weights);  // bit-exact doubles
}

std::string mutate(const std::string& text, const std::function<void(nlohmann::json&)>& f) {
  nlohmann::json j = nlohmann::json::parse(text);
  f(j);
  return j.dump();
}

}  // namespace

TEST(RigIo, RoundTripIsBitExact) {
  const Rig rig = sample_rig();
  const auto path = std::filesystem::temp_directory_path() / "anamorph_test_rig_io.json";
  save_rig(path, rig, "models/bear.ply");
  std::string model;
  const Rig back = load_rig(path, &model);
  std::filesystem::remove(path);
  EXPECT_EQ(model, "models/bear.ply");
  expect_identical(rig, back);
  // And the text itself is stable.
  EXPECT_EQ(rig_to_json(back, "models/bear.ply"), rig_to_json(rig, "models/bear.ply"));
}

TEST(RigIo, NoHandlesRoundTrip) {
  const Rig rig = build_rig(test::ellipse_mask(), {}, OrbitParams{}, {});
  const Rig back = rig_from_json(rig_to_json(rig));
  expect_identical(rig, back);
  EXPECT_EQ(back.weights.cols(), 0);
}

TEST(RigIo, ValidationGivesFormatErrors) {
  const std::string good = rig_to_json(sample_rig());
  EXPECT_NO_THROW(rig_from_json(good));
  const std::vector<std::pair<std::string, std::function<void(nlohmann::json&)>>> bad = {
      {"version", [](nlohmann::json& j) { j["version"] = 2; }},
      {"format", [](nlohmann::json& j) { j["format"] = "something"; }},
      {"weights size", [](nlohmann::json& j) { j["weights"].erase(0); }},
      {"vertices size", [](nlohmann::json& j) { j["mesh"]["vertices"].erase(0); }},
      {"NaN weight", [](nlohmann::json& j) { j["weights"][3] = std::nan(""); }},  // dumped as null
      {"NaN vertex", [](nlohmann::json& j) { j["mesh"]["vertices"][0] = nullptr; }},
      {"infinite rotation", [](nlohmann::json& j) { j["handles"][0]["rotation"] = "inf"; }},
      {"triangle index", [](nlohmann::json& j) { j["mesh"]["triangles"][4] = 1000000; }},
      {"skirt index", [](nlohmann::json& j) { j["mesh"]["skirt_triangles"][0] = -1; }},
      {"handle vertex", [](nlohmann::json& j) { j["handles"][1]["vertex"] = 99999999; }},
      {"missing mesh", [](nlohmann::json& j) { j.erase("mesh"); }},
      {"missing camera width", [](nlohmann::json& j) { j["camera"].erase("width"); }},
      {"zero size", [](nlohmann::json& j) { j["camera"]["width"] = 0; }},
      // A vertex far outside the skirt box (the fuzzer's rig finding: an int overflow in the grid).
      {"vertex outside box", [](nlohmann::json& j) { j["mesh"]["vertices"][1] = 2.5e16; }},
      {"skirt point outside box", [](nlohmann::json& j) { j["mesh"]["skirt_points"][0] = -1e9; }},
      {"empty skirt box", [](nlohmann::json& j) { j["mesh"]["skirt_box"][2] = j["mesh"]["skirt_box"][0]; }},
      {"outline points",
       [](nlohmann::json& j) {
         j["silhouette"]["outlines"][0]["points"] = {1.0, 2.0, 3.0};
       }},
  };
  for (const auto& [name, f] : bad) {
    EXPECT_THROW(rig_from_json(mutate(good, f), "test"), FormatError) << name;
  }
  EXPECT_THROW(rig_from_json("{not json", "test"), FormatError);
  EXPECT_THROW(rig_from_json(good.substr(0, good.size() / 2), "test"), FormatError);
  EXPECT_THROW(load_rig("/nonexistent/rig.json"), IoError);
  try {
    rig_from_json(mutate(good, [](nlohmann::json& j) { j["version"] = 7; }), "bear.rig.json");
    FAIL() << "a rig of version 7 was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bear.rig.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("version 7"), std::string::npos);
  }
}
