// Projects on skinned characters: a layer's pose and anchor in the file (version 2 only when used, old
// files read and written as before), authoring a layer at a time of a clip (the edit lands where its
// handles say on the posed character), and a model without a character taking the old path bit for bit.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <numbers>

#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"

using namespace anamorph;

namespace {

constexpr double kPi = std::numbers::pi;

// root → body (origin) → head (0, 0.4, 0); clip "turn": the body turns 90° about +y in 1 s.
Character turning_character() {
  Character c;
  c.skeleton.joints = {Joint{.name = "root"}, Joint{.name = "body", .parent = 0},
                       Joint{.name = "head", .parent = 1, .translation = {0, 0.4, 0}}};
  Eigen::Matrix4d head_inv = Eigen::Matrix4d::Identity();
  head_inv(1, 3) = -0.4;
  c.skeleton.inverse_bind = {Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity(), head_inv};
  const Eigen::Quaterniond q(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()));
  c.clips.push_back(Clip{.name = "turn",
                         .channels = {ClipChannel{.joint = 1,
                                                  .path = ClipPath::kRotation,
                                                  .times = {0.0, 1.0},
                                                  .values = {0, 0, 0, 1, q.x(), q.y(), q.z(), q.w()}}}});
  return c;
}

// A 10×10 grid in the plane z = 0 facing +z, x ∈ [−0.4, 0.4], y ∈ [−0.2, 0.7]: the body below y = 0.3,
// the head above (blended in between).
Model character_model() {
  Model m;
  m.character = turning_character();
  TriMesh t;
  const int n = 10;
  t.vertices.resize(n * n, 3);
  t.normals.resize(n * n, 3);
  t.skin.joints = Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(n * n, 8);
  t.skin.weights = Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(n * n, 8);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const int i = r * n + c;
      const float y = -0.2f + 0.9f * static_cast<float>(r) / (n - 1);
      t.vertices.row(i) << -0.4f + 0.8f * static_cast<float>(c) / (n - 1), y, 0.f;
      t.normals.row(i) << 0.f, 0.f, 1.f;
      const float head = std::clamp((y - 0.2f) / 0.2f, 0.f, 1.f);
      t.skin.joints(i, 0) = 1;
      t.skin.joints(i, 1) = 2;
      t.skin.weights(i, 0) = 1.f - head;
      t.skin.weights(i, 1) = head;
    }
  t.faces.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int r = 0; r + 1 < n; ++r)
    for (int c = 0; c + 1 < n; ++c) {
      const int a = r * n + c;
      t.faces.row(f++) << a, a + 1, a + n + 1;
      t.faces.row(f++) << a, a + n + 1, a + n;
    }
  m.meshes.push_back(t);
  return m;
}

// A CPU coverage mask of the meshes (both faces), for author_layer.
Image cpu_mask(const Model& model, const Camera& cam, const std::optional<Eigen::Vector2f>&) {
  Image mask(cam.width, cam.height, 1, 0);
  for (const TriMesh& m : model.meshes)
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
      Eigen::Vector2d q[3];
      for (int k = 0; k < 3; ++k)
        q[k] = cam.project(m.vertices.row(m.faces(f, k)).transpose().cast<double>());
      const double area = (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
      if (std::abs(area) < 1e-12) continue;
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min({q[0].x(), q[1].x(), q[2].x()}))));
      const int x1 =
          std::min(cam.width - 1, static_cast<int>(std::ceil(std::max({q[0].x(), q[1].x(), q[2].x()}))));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min({q[0].y(), q[1].y(), q[2].y()}))));
      const int y1 =
          std::min(cam.height - 1, static_cast<int>(std::ceil(std::max({q[0].y(), q[1].y(), q[2].y()}))));
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const Eigen::Vector2d p(x + 0.5, y + 0.5);
          double s[3];
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector2d a = q[(k + 1) % 3] - q[k], b = p - q[k];
            s[k] = (a.x() * b.y() - a.y() * b.x()) / area;
          }
          if (s[0] >= 0 && s[1] >= 0 && s[2] >= 0) *mask.pixel(x, y) = 255;
        }
    }
  return mask;
}

}  // namespace

TEST(ProjectCharacter, APoseAndAnAnchorNeedVersionTwoAndRoundTrip) {
  Project p;
  p.model_path = "demo";
  ProjectLayer l;
  l.name = "ears";
  Image mask(80, 80, 1, 0);
  for (int y = 20; y < 60; ++y)
    for (int x = 20; x < 60; ++x) *mask.pixel(x, y) = 255;
  l.rig = build_rig(mask, {0.2, 0.1}, {.radius = 3.0, .width = 80, .height = 80}, {{40.5, 30.5}});
  p.layers.push_back(l);
  const std::string v1 = project_to_json(p);
  EXPECT_NE(v1.find("\"version\": 1"), std::string::npos);  // nothing of version 2: as older files
  EXPECT_EQ(v1.find("pose"), std::string::npos);
  EXPECT_EQ(project_to_json(project_from_json(v1)), v1);
  p.layers[0].clip = "walk";
  p.layers[0].time = 0.7083333333333334;
  p.layers[0].anchor = "head";
  const std::string v2 = project_to_json(p);
  EXPECT_NE(v2.find("\"version\": 2"), std::string::npos);
  const Project q = project_from_json(v2);
  EXPECT_EQ(q.layers[0].clip, "walk");
  EXPECT_EQ(q.layers[0].time, 0.7083333333333334);  // bit for bit
  EXPECT_EQ(q.layers[0].anchor, "head");
  EXPECT_EQ(project_to_json(q), v2);
  // An anchor alone needs version 2 too; bad pose fields are named.
  p.layers[0].clip.clear();
  EXPECT_NE(project_to_json(p).find("\"version\": 2"), std::string::npos);
  std::string bad = v2;
  bad.replace(bad.find("\"walk\""), 6, "\"\"");
  EXPECT_THROW(project_from_json(bad), FormatError);
  bad = v2;
  bad.replace(bad.find("\"anchor\": \"head\""), 16, "\"anchor\": 3");
  EXPECT_THROW(project_from_json(bad), FormatError);
}

TEST(ProjectCharacter, BindingsNameTheClipsAndJointsThatExist) {
  Project p;
  p.model_path = "x.glb";
  ProjectLayer l;
  l.name = "ears";
  l.clip = "turn";
  l.time = 0.5;
  l.anchor = "head";
  p.layers.push_back(l);
  const Character c = turning_character();
  const std::vector<LayerBinding> b = layer_bindings(p, c);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].authored.clip, 0);
  EXPECT_EQ(b[0].authored.time, 0.5);
  EXPECT_EQ(b[0].anchor, 2);
  p.layers[0].clip = "wave";
  try {
    layer_bindings(p, c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("layer 1 'ears'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("clips: turn"), std::string::npos) << e.what();
  }
  p.layers[0].clip = "turn";
  p.layers[0].anchor = "ear";
  try {
    layer_bindings(p, c);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("joints: root, body, head"), std::string::npos) << e.what();
  }
  EXPECT_THROW(layer_bindings(p, Character{}), InputError);
}

// A layer authored at t = 1 s of "turn" (the body has turned 90°) from azimuth 90°, where the grid is seen
// face on: at that time and view the handle's vertex lands on the handle's target, as on a still model; the
// layer records the pose; at the rest pose, from the front, the same bind-space edit shows (anchor: body).
TEST(ProjectCharacter, ALayerAuthoredAtATimeMovesThePosedCharacterWhereItsHandlesSay) {
  const Model model = character_model();
  Project p;
  p.model_path = "character.glb";
  LayerRequest req;
  req.name = "head";
  req.view = {kPi / 2, 0.0};
  req.camera = {.target = {0, 0.25, 0}, .radius = 2.5, .width = 200, .height = 200};
  req.clip = "turn";
  req.time = 1.0;
  req.anchor = "body";
  const Camera cam = make_orbit_camera(req.view, req.camera);
  const CharacterField posed_only(DeformationField{}, model.character, {});
  const Model at_t0 = deform_character_model(posed_only, FieldView(req.view, req.camera), {0, 1.0}, model);
  const Eigen::Index top = 95, bottom = 4;  // grid vertices: top row middle, bottom row
  const Eigen::Vector2d top_px = cam.project(at_t0.meshes[0].vertices.row(top).transpose().cast<double>());
  const Eigen::Vector2d bottom_px =
      cam.project(at_t0.meshes[0].vertices.row(bottom).transpose().cast<double>());
  HandleScript script;
  script.handles.push_back({.at = top_px, .translate = {12.0, -8.0}, .rotate_deg = 0});
  script.handles.push_back({.at = bottom_px, .translate = {0, 0}, .rotate_deg = 0});
  const ProjectLayer layer = author_layer(p, model, req, script, cpu_mask);
  EXPECT_EQ(layer.clip, "turn");
  EXPECT_EQ(layer.time, 1.0);
  EXPECT_EQ(layer.anchor, "body");
  p.layers.push_back(layer);
  const CharacterField cf = build_character_field(p, model.character);
  const Model seen = deform_character_model(cf, FieldView(req.view, req.camera), {0, 1.0}, model);
  const Eigen::Vector2d moved = cam.project(seen.meshes[0].vertices.row(top).transpose().cast<double>());
  EXPECT_LT((moved - (top_px + Eigen::Vector2d(12.0, -8.0))).norm(), 0.05);
  const Eigen::Vector2d still = cam.project(seen.meshes[0].vertices.row(bottom).transpose().cast<double>());
  EXPECT_LT((still - bottom_px).norm(), 0.05);
  // The rest pose seen from the front (where the body faced then): the same correction, unturned.
  const OrbitView front{0.0, 0.0};
  const Model rest = deform_character_model(cf, FieldView(front, req.camera), {}, model);
  EXPECT_NEAR(cf.weights(FieldView(front, req.camera), pose_character(model.character, {}))[0], 1.0, 1e-9);
  const Camera front_cam = make_orbit_camera(front, req.camera);
  const Eigen::Vector2d rest_top =
      front_cam.project(model.meshes[0].vertices.row(top).transpose().cast<double>());
  const Eigen::Vector2d rest_moved =
      front_cam.project(rest.meshes[0].vertices.row(top).transpose().cast<double>());
  EXPECT_LT((rest_moved - (rest_top + Eigen::Vector2d(12.0, -8.0))).norm(), 0.05);
  // Without a skeleton a pose or anchor is refused before any render.
  Model still_model = model;
  still_model.character = Character{};
  for (TriMesh& m : still_model.meshes) m.skin = SkinWeights{};
  EXPECT_THROW(author_layer(Project{}, still_model, req, script, cpu_mask), InputError);
}

// A model without a character: deform_scene is deform_model itself, bit for bit (what render -p, bake,
// turntables and shots draw for every project made before characters).
TEST(ProjectCharacter, AStillModelTakesTheOldPathBitForBit) {
  const Model model = make_demo_model(false);
  Project p;
  p.model_path = "demo";
  LayerRequest req;
  req.view = {0.3, 0.1};
  req.camera = {.target = {0, 0.3, 0}, .radius = 3.0, .width = 120, .height = 120};
  HandleScript script;
  script.handles.push_back({.at = {60, 40}, .translate = {6, -4}, .rotate_deg = 0});
  script.handles.push_back({.at = {60, 90}, .translate = {0, 0}, .rotate_deg = 0});
  p.layers.push_back(author_layer(p, model, req, script, cpu_mask));
  EXPECT_EQ(project_version_needed(p), 1);
  const DeformationField field = build_field(p);
  const FieldView v(OrbitView{0.35, 0.05}, req.camera);
  const Model a = deform_model(field, v, model);
  const Model b = deform_scene(field, nullptr, v, {.clip = 0, .time = 3.0}, model);
  // Byte equality of two float arrays of n entries (memcmp's pointers may be null only when n is 0).
  const auto same = [](const float* x, const float* y, Eigen::Index n) {
    return n == 0 || std::memcmp(x, y, sizeof(float) * static_cast<size_t>(n)) == 0;
  };
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  ASSERT_FALSE(a.meshes.empty());
  for (size_t i = 0; i < a.meshes.size(); ++i) {
    ASSERT_EQ(a.meshes[i].vertices.size(), b.meshes[i].vertices.size());
    ASSERT_EQ(a.meshes[i].normals.size(), b.meshes[i].normals.size());
    EXPECT_TRUE(same(a.meshes[i].vertices.data(), b.meshes[i].vertices.data(), a.meshes[i].vertices.size()));
    EXPECT_TRUE(same(a.meshes[i].normals.data(), b.meshes[i].normals.data(), a.meshes[i].normals.size()));
  }
  ASSERT_EQ(a.splats.positions.size(), b.splats.positions.size());
  EXPECT_TRUE(same(a.splats.positions.data(), b.splats.positions.data(), a.splats.positions.size()));
  EXPECT_GT((a.meshes[0].vertices - model.meshes[0].vertices).cwiseAbs().maxCoeff(), 1e-3f);  // it acts
}
