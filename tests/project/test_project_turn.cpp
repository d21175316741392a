// Turn layers in projects (design §29): stored as version 3 only when present, loaded and saved bit for
// bit, built into the field as the same turn; authored from a selection mask (the part's box, the
// automatic pivot) with one-line errors for bad values.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "anamorph/anim/skinning.h"
#include "anamorph/core/error.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/layer_part.h"
#include "anamorph/project/project.h"
#include "anamorph/project/turn.h"

using namespace anamorph;

namespace {

TurnLayer sample_turn() {
  TurnLayer t;
  t.pivot = {0.1, 0.35, -0.02};
  t.axis = Eigen::Vector3d(0.1, 1.0, 0.2).normalized();
  t.gain_azimuth = 0.75;
  t.gain_elevation = 1.0 / 3.0;
  t.min_azimuth = -deg_to_rad(40.0);
  t.max_azimuth = deg_to_rad(60.0);
  t.min_elevation = -0.1;
  t.max_elevation = 0.7;
  t.box_centre = {0.05, 0.4, 0.0};
  t.box_frame = make_orbit_camera({0.3, 0.1}, OrbitParams{}).R;
  t.box_half = {0.12, 0.08, 0.05};
  t.falloff = 0.0625;
  t.always_on = false;
  return t;
}

Project turn_project() {
  Project p;
  p.model_path = "demo";
  TurnRequest r;
  r.view = {0.3, 0.1};
  r.camera.target = {0.0, 0.1, 0.0};
  ProjectLayer l = turn_project_layer(r, sample_turn(), 0);
  p.layers.push_back(l);
  return p;
}

TEST(ProjectTurn, RoundTripIsBitExactAndVersion3) {
  const Project p = turn_project();
  EXPECT_EQ(project_version_needed(p), 3);
  const std::string text = project_to_json(p);
  EXPECT_NE(text.find("\"version\": 3"), std::string::npos);
  const Project q = project_from_json(text);
  ASSERT_EQ(q.layers.size(), 1u);
  ASSERT_TRUE(q.layers[0].turn.has_value());
  const TurnLayer& a = *p.layers[0].turn;
  const TurnLayer& b = *q.layers[0].turn;
  EXPECT_EQ(a.pivot, b.pivot);
  EXPECT_EQ(*a.axis, *b.axis);
  EXPECT_EQ(a.box_frame, b.box_frame);
  EXPECT_EQ(a.box_half, b.box_half);
  EXPECT_EQ(a.min_azimuth, b.min_azimuth);
  EXPECT_EQ(a.max_elevation, b.max_elevation);
  EXPECT_EQ(a.gain_elevation, b.gain_elevation);
  EXPECT_EQ(a.always_on, b.always_on);
  EXPECT_EQ(project_to_json(q), text);
  // The field built from the loaded project turns as the original.
  const DeformationField f = build_field(p), g = build_field(q);
  ASSERT_TRUE(g.layer(0).turn.has_value());
  const FieldView v(OrbitView{0.6, 0.2});
  const Eigen::Vector3d x(0.08, 0.42, 0.01);
  EXPECT_EQ(f.evaluate_point(x, v, nullptr), g.evaluate_point(x, v, nullptr));
  EXPECT_GT((g.evaluate_point(x, v, nullptr) - x).norm(), 1e-3);
}

TEST(ProjectTurn, WithoutTurnLayersTheVersionIsUnchanged) {
  Project p = turn_project();
  p.layers[0].turn.reset();
  EXPECT_EQ(project_version_needed(p), 1);
  EXPECT_NE(project_to_json(p).find("\"version\": 1"), std::string::npos);
  EXPECT_EQ(project_to_json(p).find("\"turn\""), std::string::npos);
}

TEST(ProjectTurn, BadTurnInFileNamesTheLayer) {
  std::string text = project_to_json(turn_project());
  const std::string good = "\"falloff\": 0.0625";
  ASSERT_NE(text.find(good), std::string::npos);
  std::string bad = text;
  bad.replace(bad.find(good), good.size(), "\"falloff\": -1");
  try {
    project_from_json(bad, "p.anamorph.json");
    FAIL() << "a negative falloff was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("p.anamorph.json layer 1 turn"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("falloff"), std::string::npos) << e.what();
  }
  bad = text;
  const size_t at = bad.find("\"pivot\"");
  bad.replace(at, 7, "\"pivotx\"");
  EXPECT_THROW(project_from_json(bad), FormatError);
}

// A model of points: a block (the head) and, above it, a small cube (the ear), seen from the front.
TEST(ProjectTurn, PartBoxAndAutomaticPivot) {
  Model m;
  SplatCloud c;
  std::vector<Eigen::Vector3f> pts;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) pts.emplace_back(0.04f * i, 0.04f * j, 0.f);  // head, y ∈ [−0.2, 0.2]
  for (int i = -2; i <= 2; ++i)
    for (int j = 0; j <= 4; ++j) pts.emplace_back(0.02f * i, 0.3f + 0.02f * j, 0.f);  // ear, y ∈ [0.3, 0.38]
  c.resize(pts.size(), 0);
  for (size_t k = 0; k < pts.size(); ++k) c.positions.row(static_cast<Eigen::Index>(k)) = pts[k].transpose();
  m.splats = c;
  OrbitParams op;
  op.radius = 2.0;
  const Camera cam = make_orbit_camera({0.0, 0.0}, op);
  // The mask: the ear's pixels (y above 0.25 in the world).
  Image mask(op.width, op.height, 1, 0);
  for (int j = 0; j < op.height; ++j)
    for (int i = 0; i < op.width; ++i) {
      const Eigen::Vector3d w = cam.to_world(cam.unproject({i + 0.5, j + 0.5}, 2.0));
      if (w.y() > 0.25)
        mask.data[static_cast<size_t>(j) * static_cast<size_t>(op.width) + static_cast<size_t>(i)] = 255;
    }
  const std::vector<Eigen::Vector3d> part = part_points(m, cam, mask, {1.0, 3.0}, {});
  EXPECT_EQ(part.size(), 25u);
  TurnRequest r;
  r.view = {0.0, 0.0};
  r.camera = op;
  const TurnLayer t = make_turn(r, cam, part, Eigen::Vector3d::Zero());
  EXPECT_NEAR(t.box_centre.y(), 0.34, 1e-6);
  EXPECT_NEAR(t.box_half.x(), 0.04, 1e-6);
  EXPECT_NEAR(t.box_half.y(), 0.04, 1e-6);
  EXPECT_NEAR(t.pivot.y(), 0.3, 1e-6);  // the ear's base, nearest the model's centre
  EXPECT_NEAR(t.pivot.x(), 0.0, 1e-6);
  EXPECT_NEAR(t.falloff, 0.02, 1e-6);
  // Bad values: one line naming the option.
  auto message = [&](TurnRequest bad, const std::vector<Eigen::Vector3d>& p) {
    try {
      make_turn(bad, cam, p, Eigen::Vector3d::Zero());
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  TurnRequest b = r;
  b.gain_azimuth = std::nan("");
  EXPECT_NE(message(b, part).find("--gain-az"), std::string::npos);
  b = r;
  b.limit_elevation_deg = {10, -10};
  EXPECT_NE(message(b, part).find("--limit-el"), std::string::npos);
  b = r;
  b.axis = Eigen::Vector3d::Zero();
  EXPECT_NE(message(b, part).find("--axis"), std::string::npos);
  EXPECT_NE(message(r, {}).find("no point"), std::string::npos);
}

// On a skinned character (design §30): the layer's pose and anchor are saved with the turn and loaded bit
// for bit, and bind it to that clip and joint.
TEST(ProjectTurn, OnACharacterThePoseAndAnchorRoundTripAndBindTheLayer) {
  Project p = turn_project();
  p.model_path = "demo-character";
  TurnRequest r;
  r.view = {0.3, 0.1};
  r.clip = "turn_and_wave";
  r.time = 1.0 / 3.0;
  r.anchor = "head";
  p.layers.push_back(turn_project_layer(r, sample_turn(), 1));
  const std::string text = project_to_json(p);
  EXPECT_NE(text.find("\"version\": 3"), std::string::npos);
  const Project q = project_from_json(text);
  ASSERT_EQ(q.layers.size(), 2u);
  EXPECT_TRUE(q.layers[0].clip.empty() && q.layers[0].anchor.empty());
  EXPECT_EQ(q.layers[1].clip, "turn_and_wave");
  EXPECT_EQ(q.layers[1].time, 1.0 / 3.0);  // bit for bit
  EXPECT_EQ(q.layers[1].anchor, "head");
  ASSERT_TRUE(q.layers[1].turn.has_value());
  EXPECT_EQ(q.layers[1].turn->pivot, p.layers[1].turn->pivot);
  EXPECT_EQ(project_to_json(q), text);
  const Model bun = make_demo_character();
  const std::vector<LayerBinding> b = layer_bindings(q, bun.character);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_TRUE(b[0].authored.is_rest());
  EXPECT_EQ(b[1].authored.clip, 0);
  EXPECT_EQ(b[1].authored.time, 1.0 / 3.0);
  EXPECT_EQ(b[1].anchor, bun.character.skeleton.find("head"));
  EXPECT_EQ(build_character_field(q, bun.character).group_count(), 2u);
}

// Authored at a time, the part's box is made on the character as posed there (layer_scene), so it holds
// the posed ear, not the bind-pose one; the layer records the pose and anchor.
TEST(ProjectTurn, AuthoredAtATimeThePartIsTakenFromThePosedCharacter) {
  const Model bun = make_demo_character();
  Project p;
  p.model_path = "demo-character";
  LayerRequest req;
  req.view = {0.0, 0.0};
  req.camera = frame_model(bun, {.width = 200, .height = 200});
  req.clip = "turn_and_wave";
  req.time = 1.0;  // the bunny turned a quarter round
  req.anchor = "head";
  const DeformationField field = build_field(p);
  const Model seen = layer_scene(p, field, bun, req);
  const TriMesh posed = pose_mesh(bun.meshes[0], bun.character, &bun.character.clips[0], 1.0);
  ASSERT_EQ(seen.meshes[0].vertices.rows(), posed.vertices.rows());
  EXPECT_LT((seen.meshes[0].vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-5f);
  // The mask: every pixel (the part: the whole posed model), so the box is the posed model's.
  const Camera cam = make_orbit_camera(req.view, req.camera);
  const Image mask(cam.width, cam.height, 1, 255);
  TurnRequest r;
  r.view = req.view;
  r.camera = req.camera;
  r.clip = req.clip;
  r.time = req.time;
  r.anchor = req.anchor;
  size_t points = 0;
  const ProjectLayer l = author_turn_layer(r, seen, mask, {0.0, 1e9}, {}, 0, &points);
  EXPECT_EQ(points, static_cast<size_t>(posed.vertices.rows()));
  EXPECT_EQ(l.clip, "turn_and_wave");
  EXPECT_EQ(l.time, 1.0);
  EXPECT_EQ(l.anchor, "head");
  ASSERT_TRUE(l.turn.has_value());
  // Every posed vertex is in the box; the bind pose (turned a quarter back) is not.
  size_t outside = 0;
  for (Eigen::Index i = 0; i < posed.vertices.rows(); ++i) {
    ASSERT_EQ(turn_falloff(*l.turn, posed.vertices.row(i).transpose().cast<double>()), 1.0) << i;
    outside += turn_falloff(*l.turn, bun.meshes[0].vertices.row(i).transpose().cast<double>()) < 1.0;
  }
  EXPECT_GT(outside, static_cast<size_t>(posed.vertices.rows()) / 100);
  // A time on a model without a skeleton is refused, naming the model.
  Model still = bun;
  still.character = Character{};
  EXPECT_THROW(layer_scene(p, field, still, req), InputError);
}

}  // namespace
