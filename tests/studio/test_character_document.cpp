// The studio's document on a skinned character (docs/studio.md, "Timeline"; docs/design.md §23): the
// timeline's clip, time, playback and frame rate; the rig kept through opening a .glb and through the
// preview copy; "new layer here" rendered on the character posed at the timeline's time and recorded with
// that pose; the anchor set as an undoable step, validated and saved; the weights and the view sphere's
// ring as the anchor sees the camera; the document's field equal to the project's character field.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "anamorph/anim/skinning.h"
#include "anamorph/core/error.h"
#include "anamorph/field/turn_layer.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/rig/region.h"
#include "anamorph/studio/document.h"
#include "scoped_temp_dir.h"

namespace anamorph::studio {
namespace {

namespace fs = std::filesystem;

// A CPU stand-in for the GL mask renderer that keeps what it was asked to draw: an ellipse filling the
// middle of the image, and the model it was handed (the character as posed for the new layer).
struct RecordingMask {
  std::shared_ptr<Model> seen = std::make_shared<Model>();
  Image operator()(const Model& m, const Camera& c, const std::optional<Eigen::Vector2f>&) const {
    *seen = m;
    Image out(c.width, c.height, 1);
    const double cx = c.width / 2.0, cy = c.height / 2.0, rx = 0.3 * c.width, ry = 0.4 * c.height;
    for (int y = 0; y < c.height; ++y)
      for (int x = 0; x < c.width; ++x) {
        const double dx = (x + 0.5 - cx) / rx, dy = (y + 0.5 - cy) / ry;
        *out.pixel(x, y) = dx * dx + dy * dy <= 1.0 ? 255 : 0;
      }
    return out;
  }
};

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Timeline, ClampsLoopsStopsAndCountsFrames) {
  const Model bun = make_demo_character({.mesh_resolution = 16});
  const Character& c = bun.character;
  Timeline tl;
  EXPECT_EQ(timeline_duration(tl, c), 0.0);
  EXPECT_TRUE(timeline_time(tl).is_rest());
  EXPECT_THROW(set_timeline_time(tl, c, 1.0), InputError);  // the rest pose has no time axis
  set_timeline_clip(tl, c, "turn_and_wave");
  EXPECT_EQ(tl.clip, 0);
  EXPECT_DOUBLE_EQ(timeline_duration(tl, c), 4.0);
  set_timeline_time(tl, c, 9.0);
  EXPECT_EQ(tl.time, 4.0);  // clamped to the clip
  set_timeline_time(tl, c, -1.0);
  EXPECT_EQ(tl.time, 0.0);
  EXPECT_THROW(set_timeline_time(tl, c, NAN), InputError);
  try {
    set_timeline_clip(tl, c, "walk");
    ADD_FAILURE() << "an unknown clip was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no clip 'walk' (clips: turn_and_wave)"), std::string::npos)
        << e.what();
  }
  // Playback: paused does not move; playing loops past the end, or stops there without loop.
  set_timeline_time(tl, c, 3.5);
  advance_timeline(tl, c, 1.0);
  EXPECT_EQ(tl.time, 3.5);
  tl.playing = true;
  advance_timeline(tl, c, 0.25);
  EXPECT_DOUBLE_EQ(tl.time, 3.75);
  advance_timeline(tl, c, 0.5);
  EXPECT_NEAR(tl.time, 0.25, 1e-12);
  EXPECT_TRUE(tl.playing);
  tl.loop = false;
  set_timeline_time(tl, c, 3.9);
  advance_timeline(tl, c, 0.5);
  EXPECT_EQ(tl.time, 4.0);
  EXPECT_FALSE(tl.playing);
  // Frames at 30 fps (and 24): exact frame times fall in their own frame.
  set_timeline_time(tl, c, 1.0);
  EXPECT_EQ(timeline_frame(tl), 30);
  EXPECT_EQ(timeline_frame_count(tl, c), 120);
  set_timeline_fps(tl, 24);
  EXPECT_EQ(timeline_frame(tl), 24);
  EXPECT_EQ(timeline_frame_count(tl, c), 96);
  EXPECT_THROW(set_timeline_fps(tl, 0), InputError);
  EXPECT_THROW(set_timeline_fps(tl, NAN), InputError);
  set_timeline_clip(tl, c, "");
  EXPECT_TRUE(timeline_time(tl).is_rest());
  EXPECT_EQ(tl.time, 0.0);
}

TEST(CharacterDocument, KeepsTheRigThroughGlbAndPreview) {
  const test::ScopedTempDir dir("character");
  const Model bun = make_demo_character({.mesh_resolution = 16});
  const fs::path glb = dir / "bun.glb";
  save_model(glb, bun);
  const Document d = Document::open(glb.string());
  ASSERT_TRUE(d.has_character());
  ASSERT_NE(d.character_field(), nullptr);
  ASSERT_NE(d.rest_character_field(), nullptr);
  EXPECT_EQ(d.model().character.skeleton.joints.size(), 7u);
  ASSERT_EQ(d.model().character.clips.size(), 1u);
  EXPECT_EQ(d.clip_name(), "turn_and_wave");  // the timeline starts on the first clip at 0 s
  EXPECT_EQ(d.now().clip, 0);
  EXPECT_EQ(d.now().time, 0.0);
  ASSERT_EQ(d.model().meshes.size(), 1u);
  EXPECT_EQ(d.model().meshes[0].skin.joints.rows(), bun.meshes[0].vertices.rows());
  // The preview copy keeps the character (a model with splats and a rig would lose it otherwise).
  Model with_splats = bun;
  with_splats.splats.resize(10, 0);
  with_splats.splats.positions.setZero();
  with_splats.splats.log_scales.setZero();
  with_splats.splats.rotations.setZero();
  with_splats.splats.rotations.col(0).setOnes();
  with_splats.splats.opacity_logits.setZero();
  with_splats.splats.sh_dc.setZero();
  const Model preview = preview_model(with_splats, 3);
  EXPECT_EQ(preview.splats.size(), 3u);  // every 4th of 10
  EXPECT_EQ(preview.character.skeleton.joints.size(), 7u);
  EXPECT_EQ(preview.character.clips.size(), 1u);
  EXPECT_EQ(preview.meshes[0].skin.weights.rows(), bun.meshes[0].vertices.rows());
  // A model without a skeleton takes none of the character paths.
  const Document still = Document::open("demo-mesh", {.demo_mesh_resolution = 16});
  EXPECT_FALSE(still.has_character());
  EXPECT_EQ(still.character_field(), nullptr);
  EXPECT_TRUE(still.now().is_rest());
}

class CharacterDocumentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    doc_ = std::make_unique<Document>(
        Document::open("demo-character", {.demo_mesh_resolution = 16}, RecordingMask{mask_.seen}));
  }
  LayerRequest request(double az_deg) const {
    LayerRequest r;
    r.view = {az_deg * kDeg, 10 * kDeg};
    r.camera = frame_model(doc_->model(), framing_options(160));
    r.rig.mesh.max_area_px2 = 40;
    return r;
  }
  std::string json() const { return project_to_json(doc_->project()); }
  RecordingMask mask_;
  std::unique_ptr<Document> doc_;
};

TEST_F(CharacterDocumentTest, NewLayerIsAuthoredOnThePosedCharacterAndRecordsItsPose) {
  set_timeline_time(doc_->timeline(), doc_->model().character, 1.5);
  LayerRequest r = request(30);
  r.clip = doc_->clip_name();
  r.time = doc_->timeline().time;
  const size_t i = doc_->new_layer(r);
  // The mask was rendered on the character posed at 1.5 s (no layer below acts): its vertices are
  // pose_mesh's there, not the bind pose's.
  const Model& bun = doc_->model();
  const TriMesh posed = pose_mesh(bun.meshes[0], bun.character, &bun.character.clips[0], 1.5);
  ASSERT_EQ(mask_.seen->meshes.size(), 1u);
  ASSERT_EQ(mask_.seen->meshes[0].vertices.rows(), posed.vertices.rows());
  EXPECT_LT((mask_.seen->meshes[0].vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT((mask_.seen->meshes[0].vertices - bun.meshes[0].vertices).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_TRUE(mask_.seen->character.empty()) << "the mask is drawn from a still (posed) model";
  const ProjectLayer& l = doc_->project().layers.at(i);
  EXPECT_EQ(l.clip, "turn_and_wave");
  EXPECT_EQ(l.time, 1.5);
  EXPECT_EQ(l.anchor, "");
  // The rig is the one author_layer (`anamorph edit --add-layer --clip --time`) builds from the same mask.
  Project before = doc_->project();
  before.layers.clear();
  HandleScript script;
  script.handles.push_back({});
  script.handles[0].at = {80, 80};
  const ProjectLayer cli = author_layer(before, bun, r, script, RecordingMask{});
  EXPECT_EQ(cli.clip, l.clip);
  EXPECT_EQ(cli.time, l.time);
  EXPECT_EQ(cli.rig.view.azimuth, l.rig.view.azimuth);
  EXPECT_EQ(cli.rig.camera.radius, l.rig.camera.radius);
  EXPECT_EQ(cli.rig.silhouette.outlines.size(), l.rig.silhouette.outlines.size());
  // Bad poses and anchors are one-line errors naming what exists.
  LayerRequest bad = request(0);
  bad.anchor = "tail";
  try {
    doc_->new_layer(bad);
    ADD_FAILURE() << "an unknown anchor was taken";
  } catch (const InputError& e) {
    EXPECT_NE(
        std::string(e.what()).find("no joint 'tail' (joints: root, body, head, ear_l, ear_r, arm_l, arm_r)"),
        std::string::npos)
        << e.what();
  }
  bad.anchor.clear();
  bad.clip = "walk";
  EXPECT_THROW(doc_->new_layer(bad), InputError);
  EXPECT_EQ(doc_->project().layers.size(), 1u);
  // On a still model a pose is refused.
  Document still = Document::open("demo-mesh", {.demo_mesh_resolution = 16}, RecordingMask{});
  LayerRequest posed_req = request(0);
  posed_req.clip = "turn_and_wave";
  EXPECT_THROW(still.new_layer(posed_req), InputError);
}

TEST_F(CharacterDocumentTest, AnchorIsUndoableSavedAndMovesTheRing) {
  LayerRequest r = request(0);
  r.clip = "turn_and_wave";  // authored at 0 s, the bunny facing +z
  const size_t i = doc_->new_layer(r);
  const std::string before = json();
  doc_->set_anchor(i, "head");
  EXPECT_EQ(doc_->project().layers[i].anchor, "head");
  EXPECT_EQ(doc_->undo_label(), "set anchor");
  const std::string after = json();
  EXPECT_NE(after, before);
  EXPECT_NE(after.find("\"anchor\": \"head\""), std::string::npos);
  doc_->undo();
  EXPECT_EQ(json(), before);
  doc_->redo();
  EXPECT_EQ(json(), after);
  EXPECT_THROW(doc_->set_anchor(i, "tail"), InputError);
  EXPECT_THROW(doc_->set_anchor(5, "head"), InputError);
  EXPECT_EQ(json(), after);
  // The document's character field is the project's (bindings, weights) at the timeline's time.
  const CharacterField ref = build_character_field(doc_->project(), doc_->model().character);
  ASSERT_NE(doc_->character_field(), nullptr);
  EXPECT_TRUE(doc_->character_field()->bindings() == ref.bindings());
  EXPECT_EQ(doc_->character_field()->bindings()[0].anchor, doc_->model().character.skeleton.find("head"));
  const OrbitParams cam = frame_model(doc_->model(), framing_options(160));
  for (double t : {0.0, 1.0, 2.0, 3.3}) {
    set_timeline_time(doc_->timeline(), doc_->model().character, t);
    const FieldView v(OrbitView{0.0, 10 * kDeg}, cam);
    const auto w = doc_->weights(v);
    const auto wr = ref.weights(v, pose_character(doc_->model().character, doc_->now()));
    ASSERT_EQ(w.size(), 1u);
    EXPECT_DOUBLE_EQ(w[0], wr[0]) << "at " << t << " s";
  }
  // The ring: at 0 s the head sees the camera where it is; at 2 s the bunny has turned half round, so a
  // camera in front (azimuth 0) is behind the head as it stood at 0 s (azimuth 180°), and one behind it
  // (180°) is in front (0°): the layer (authored at 0°) weighs 1 there.
  const FieldView front(OrbitView{0.0, 10 * kDeg}, cam), back(OrbitView{std::numbers::pi, 10 * kDeg}, cam);
  set_timeline_time(doc_->timeline(), doc_->model().character, 0.0);
  EXPECT_NEAR(doc_->layer_sees(i, front).azimuth, 0.0, 1e-9);
  set_timeline_time(doc_->timeline(), doc_->model().character, 2.0);
  EXPECT_NEAR(std::abs(wrap_angle(doc_->layer_sees(i, front).azimuth)), std::numbers::pi, 1e-6);
  EXPECT_NEAR(wrap_angle(doc_->layer_sees(i, back).azimuth), 0.0, 1e-6);
  EXPECT_NEAR(doc_->layer_sees(i, back).polar, 10 * kDeg, 1e-6);
  EXPECT_NEAR(doc_->weights(back)[0], 1.0, 1e-6);
  EXPECT_LT(doc_->weights(front)[0], 1e-6);
  EXPECT_THROW(doc_->layer_sees(3, front), InputError);
  // Saved, the project keeps pose and anchor (version 2) and reopens equal, the rig in place.
  const test::ScopedTempDir dir("character");
  const fs::path file = dir / "bun.anamorph.json";
  doc_->save(file);
  const Document back_doc = Document::open(file.string(), {.demo_mesh_resolution = 16}, RecordingMask{});
  EXPECT_EQ(project_to_json(back_doc.project()), json());
  EXPECT_EQ(back_doc.project().layers[0].anchor, "head");
  EXPECT_EQ(back_doc.project().layers[0].clip, "turn_and_wave");
  EXPECT_EQ(project_version_needed(back_doc.project()), 2);
  EXPECT_TRUE(back_doc.has_character());
}

TEST(CharacterDocument, AStateTheFieldRefusesIsRevertedWhole) {
  // VDG on a character takes one pose and anchor for all layers: a second layer at another time, or
  // another anchor, is refused and the document stays as it was.
  Model bun = load_studio_model("demo-character", {.demo_mesh_resolution = 16});
  const OrbitParams cam = frame_model(bun, framing_options(160));
  Project p = new_project("demo-character", fs::current_path() / "x.anamorph.json");
  p.blend = BlendMode::kVdg;
  Document d(std::move(bun), p, RecordingMask{});
  LayerRequest r;
  r.view = {0.0, 0.1};
  r.camera = cam;
  r.rig.mesh.max_area_px2 = 40;
  r.clip = "turn_and_wave";
  d.new_layer(r);
  r.view = {0.5, 0.1};
  d.new_layer(r);  // the same pose: fine
  const std::string before = project_to_json(d.project());
  const size_t steps = d.history_size();
  r.time = 1.0;
  EXPECT_THROW(d.new_layer(r), InputError);
  EXPECT_THROW(d.set_anchor(0, "head"), InputError);
  EXPECT_EQ(project_to_json(d.project()), before);
  EXPECT_EQ(d.history_size(), steps);
  ASSERT_NE(d.character_field(), nullptr);
  EXPECT_EQ(d.character_field()->field().layer_count(), 2u);
  EXPECT_EQ(d.field().layer_count(), 2u);
  d.undo();
  EXPECT_EQ(d.project().layers.size(), 1u);
  EXPECT_EQ(d.character_field()->field().layer_count(), 1u);
}

TEST_F(CharacterDocumentTest, RegionsAndFramingUseTheLayersPose) {
  set_timeline_time(doc_->timeline(), doc_->model().character, 1.5);
  LayerRequest r = request(30);
  r.clip = "turn_and_wave";
  r.time = 1.5;
  doc_->new_layer(r);
  set_timeline_time(doc_->timeline(), doc_->model().character, 0.0);  // elsewhere on the timeline now
  mask_.seen->meshes.clear();
  RegionRequest region;
  region.polygon = {{50, 40}, {110, 40}, {110, 120}, {50, 120}};
  doc_->set_region(0, region);
  // The mask was rendered again on the character posed at the layer's time, not the timeline's.
  const Model& bun = doc_->model();
  const TriMesh posed = pose_mesh(bun.meshes[0], bun.character, &bun.character.clips[0], 1.5);
  ASSERT_EQ(mask_.seen->meshes.size(), 1u);
  EXPECT_LT((mask_.seen->meshes[0].vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_EQ(doc_->project().layers[0].rig.silhouette.region.kind, "polygon");
  EXPECT_EQ(doc_->project().layers[0].clip, "turn_and_wave");
  EXPECT_EQ(doc_->project().layers[0].time, 1.5);
  // Frame region: the points of the character posed at 1.5 s inside the region, framed.
  const OrbitParams f = doc_->frame_layer_region(0, framing_options(160));
  EXPECT_TRUE(f.target.allFinite());
  EXPECT_GT(f.radius, 0.0);
  EXPECT_LT(f.radius, doc_->project().layers[0].rig.camera.radius);
  // A turn layer of the region (design §30): at the layer's pose with its anchor, its part taken from the
  // character posed there (the posed vertices in the region lie in its box, the bind-pose ones need not).
  doc_->set_anchor(0, "head");
  mask_.seen->meshes.clear();
  const size_t k = doc_->new_turn_layer(0, TurnRequest{});
  const ProjectLayer& t = doc_->project().layers.at(k);
  ASSERT_TRUE(t.turn.has_value());
  EXPECT_EQ(t.clip, "turn_and_wave");
  EXPECT_EQ(t.time, 1.5);
  EXPECT_EQ(t.anchor, "head");
  ASSERT_EQ(mask_.seen->meshes.size(), 1u);
  EXPECT_LT((mask_.seen->meshes[0].vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-4);
  const Camera cam = make_orbit_camera(t.rig.view, t.rig.camera);
  size_t inside = 0, in_region = 0;
  for (Eigen::Index i = 0; i < posed.vertices.rows(); ++i) {
    const Eigen::Vector3d y = posed.vertices.row(i).transpose().cast<double>();
    if (!region_contains(doc_->project().layers[0].rig.silhouette.region, cam.project(y))) continue;
    ++in_region;
    inside += turn_falloff(*t.turn, y) == 1.0;
  }
  EXPECT_GT(in_region, 0u);
  EXPECT_GT(inside, in_region / 2) << "the box is the posed part's";
  doc_->undo();
  EXPECT_EQ(doc_->project().layers.size(), 1u);
}

TEST_F(CharacterDocumentTest, ScenePosesTheCharacterAndBakeKeepsTheRig) {
  const OrbitParams cam = frame_model(doc_->model(), framing_options(160));
  const FieldView v(OrbitView{0.0, 0.1}, cam);
  set_timeline_time(doc_->timeline(), doc_->model().character, 1.0);
  const Model shown = doc_->scene(v);
  const Model& bun = doc_->model();
  const TriMesh posed = pose_mesh(bun.meshes[0], bun.character, &bun.character.clips[0], 1.0);
  ASSERT_EQ(shown.meshes.size(), 1u);
  EXPECT_LT((shown.meshes[0].vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_TRUE(shown.character.empty());
  Model baked;
  doc_->deformed(v, baked);  // no layers: the bind mesh as it is, with its rig
  EXPECT_EQ(baked.character.skeleton.joints.size(), 7u);
  EXPECT_EQ(baked.meshes[0].skin.joints.rows(), bun.meshes[0].vertices.rows());
  EXPECT_LT((baked.meshes[0].vertices - bun.meshes[0].vertices).cwiseAbs().maxCoeff(), 1e-5);
}

}  // namespace
}  // namespace anamorph::studio
