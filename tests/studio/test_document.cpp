// The studio's document model: every command's undo restores the exact project, redo re-applies,
// the dirty flag follows saves, handles re-solve weights, the document's field equals build_field.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>

#include "anamorph/core/error.h"
#include "anamorph/rig/rig_warp.h"
#include "anamorph/studio/document.h"
#include "scoped_temp_dir.h"

namespace anamorph::studio {
namespace {

namespace fs = std::filesystem;

// CPU stand-in for the GL mask renderer: an ellipse filling the middle of the image.
Image ellipse_mask(const Model&, const Camera& c, const std::optional<Eigen::Vector2f>&) {
  Image m(c.width, c.height, 1);
  const double cx = c.width / 2.0, cy = c.height / 2.0, rx = 0.35 * c.width, ry = 0.42 * c.height;
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      const double dx = (x + 0.5 - cx) / rx, dy = (y + 0.5 - cy) / ry;
      *m.pixel(x, y) = dx * dx + dy * dy <= 1.0 ? 255 : 0;
    }
  return m;
}

class DocumentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    doc_ = std::make_unique<Document>(Document::open("demo", {.demo_splats = 3000}, ellipse_mask));
  }
  LayerRequest request(double az_deg, double polar_deg) const {
    LayerRequest r;
    r.view = {deg_to_rad(az_deg), deg_to_rad(polar_deg)};
    r.camera = frame_model(doc_->model(), framing_options(160));
    r.rig.mesh.max_area_px2 = 40;
    return r;
  }
  // A document with two layers, each with two handles, one of them moved.
  void make_two_layers() {
    for (int k = 0; k < 2; ++k) {
      const size_t l = doc_->new_layer(request(k * 30.0, 10.0));
      doc_->add_handle(l, {80, 50});
      doc_->add_handle(l, {80, 120});
      doc_->execute(make_move_handle(l, 0, {6.0 + k, -4.0}, 0.1));
    }
  }
  std::string json() const { return project_to_json(doc_->project()); }
  // Applies a command, checks that undo restores the JSON exactly and redo re-applies it.
  void check_undo_redo(std::unique_ptr<Command> c) {
    const std::string before = json();
    const size_t n = doc_->history_size();
    doc_->execute(std::move(c));
    const std::string after = json();
    EXPECT_NE(before, after);
    doc_->undo();
    EXPECT_EQ(json(), before);
    doc_->redo();
    EXPECT_EQ(json(), after);
    EXPECT_EQ(doc_->history_size(), n + 1);
  }
  std::unique_ptr<Document> doc_;
};

TEST_F(DocumentTest, EveryCommandUndoesExactlyAndRedoes) {
  make_two_layers();
  check_undo_redo(make_rename_layer(0, "ears"));
  check_undo_redo(make_set_layer_enabled(1, false));
  check_undo_redo(make_set_basis(0, {BasisKind::kSeparable, 25.0, 8.0}));
  LayerDepth d;
  d.use_range = true, d.near = 1.0, d.far = 4.0, d.falloff = 0.1;
  check_undo_redo(make_set_depth(1, d));
  check_undo_redo(make_move_layer(0, 1));
  check_undo_redo(make_duplicate_layer(0));
  check_undo_redo(make_remove_layer(2));
  check_undo_redo(make_move_handle(0, 1, {-3.0, 2.5}, -0.2));
  check_undo_redo(make_add_handle(0, rig_with_handle(doc_->project().layers[0].rig, {60, 80})));
  check_undo_redo(make_remove_handle(1, 0));
  check_undo_redo(make_add_layer(0, build_layer(doc_->seed_layer(request(-60, 0)))));
  check_undo_redo(make_replace_layers({doc_->project().layers[1]}));
  // Undo everything back to the empty project, then redo it all.
  const std::string full = json();
  while (doc_->can_undo()) doc_->undo();
  EXPECT_TRUE(doc_->project().layers.empty());
  while (doc_->can_redo()) doc_->redo();
  EXPECT_EQ(json(), full);
}

TEST_F(DocumentTest, BadEditsThrowAndChangeNothing) {
  make_two_layers();
  const std::string before = json();
  const size_t n = doc_->history_size();
  EXPECT_THROW(doc_->execute(make_set_basis(0, {BasisKind::kSeparable, 0.0, 15.0})), InputError);
  LayerDepth d;
  d.use_range = true, d.near = 3, d.far = 1;
  EXPECT_THROW(doc_->execute(make_set_depth(0, d)), InputError);
  EXPECT_THROW(doc_->execute(make_rename_layer(7, "x")), InputError);
  EXPECT_THROW(doc_->execute(make_move_handle(0, 9, {1, 1}, 0)), InputError);
  EXPECT_THROW(doc_->execute(make_move_handle(0, 0, {NAN, 1}, 0)), InputError);
  EXPECT_THROW(doc_->execute(make_remove_handle(0, 5)), InputError);
  EXPECT_THROW(doc_->add_handle(0, {80, 50}), InputError);   // already a handle there
  EXPECT_THROW(doc_->add_handle(0, {500, 50}), InputError);  // outside the image
  EXPECT_EQ(json(), before);
  EXPECT_EQ(doc_->history_size(), n);
}

TEST_F(DocumentTest, DragsAndSlidersMergeIntoOneStep) {
  make_two_layers();
  const std::string before = json();
  const size_t n = doc_->history_size();
  for (int i = 1; i <= 10; ++i) doc_->execute(make_move_handle(1, 1, {i * 1.0, -i * 0.5}, 0.01 * i), true);
  EXPECT_EQ(doc_->history_size(), n + 1);
  EXPECT_DOUBLE_EQ(doc_->project().layers[1].rig.handles[1].translation.x(), 10.0);
  for (int i = 1; i <= 5; ++i)
    doc_->execute(make_set_basis(1, {BasisKind::kSeparable, 15.0 + i, 15.0}), true);
  EXPECT_EQ(doc_->history_size(), n + 2);
  // Another handle does not merge into the drag of the first.
  doc_->execute(make_move_handle(1, 0, {1, 1}, 0), true);
  EXPECT_EQ(doc_->history_size(), n + 3);
  doc_->undo();
  doc_->undo();
  EXPECT_DOUBLE_EQ(doc_->project().layers[1].basis.width_azimuth_deg, 15.0);
  doc_->undo();
  EXPECT_EQ(json(), before);
}

TEST_F(DocumentTest, DirtyFlagFollowsSavesUndoAndMerges) {
  EXPECT_FALSE(doc_->dirty());
  EXPECT_THROW(doc_->save(), InputError);  // untitled
  const size_t l = doc_->new_layer(request(0, 0));
  EXPECT_TRUE(doc_->dirty());
  const test::ScopedTempDir dir("document");
  const fs::path file = dir / "dirty.anamorph.json";
  doc_->save(file);
  EXPECT_FALSE(doc_->dirty());
  doc_->add_handle(l, {80, 80});
  EXPECT_TRUE(doc_->dirty());
  doc_->undo();
  EXPECT_FALSE(doc_->dirty());  // back at the saved state
  doc_->redo();
  EXPECT_TRUE(doc_->dirty());
  doc_->save();
  doc_->execute(make_move_handle(l, 0, {2, 0}, 0));
  doc_->save();
  EXPECT_FALSE(doc_->dirty());
  doc_->execute(make_move_handle(l, 0, {3, 0}, 0), true);  // merged into the saved step
  EXPECT_TRUE(doc_->dirty());
  doc_->undo();
  doc_->execute(make_rename_layer(l, "x"));  // the saved state is now unreachable
  EXPECT_TRUE(doc_->dirty());
}

// A handle added to a posed rig starts where the pose carries its point (it does not pull it back).
TEST_F(DocumentTest, NewHandleOnAPosedRigKeepsThePose) {
  const size_t l = doc_->new_layer(request(0, 0));
  const size_t h0 = doc_->add_handle(l, {80, 40});
  doc_->execute(make_move_handle(l, h0, {5, 3}, 0.2));  // one handle: a rigid motion of the whole rig
  const Rig before = doc_->project().layers[l].rig;
  const RigWarp phi(before);
  const size_t h1 = doc_->add_handle(l, {70, 125});
  const Rig& rig = doc_->project().layers[l].rig;
  const RigHandle& h = rig.handles[h1];
  EXPECT_NEAR(h.rotation, 0.2, 1e-9);
  EXPECT_LT((h.rest + h.translation - phi.map(h.rest, nullptr)).norm(), 1e-9);
  // Still the same rigid motion everywhere: the deformed mesh is φ of the rest mesh.
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  for (Eigen::Index v = 0; v < X.rows(); v += 17)
    EXPECT_LT((X.row(v).transpose() - phi.map(rig.mesh.vertices.row(v).transpose(), nullptr)).norm(), 1e-6);
  // On an unposed rig a new handle starts at identity.
  const size_t l2 = doc_->new_layer(request(0, 0));
  doc_->add_handle(l2, {80, 40});
  const size_t k = doc_->add_handle(l2, {70, 125});
  EXPECT_EQ(doc_->project().layers[l2].rig.handles[k].translation, Eigen::Vector2d::Zero());
}

TEST_F(DocumentTest, AddingHandlesResolvesWeights) {
  const size_t l = doc_->new_layer(request(0, 0));
  EXPECT_EQ(doc_->project().layers[l].rig.weights.cols(), 0);
  const size_t h0 = doc_->add_handle(l, {80, 40});
  doc_->execute(make_move_handle(l, h0, {5, 3}, 0.2));
  const size_t h1 = doc_->add_handle(l, {70, 125});
  const size_t h2 = doc_->add_handle(l, {100, 90});
  const Rig& rig = doc_->project().layers[l].rig;
  ASSERT_EQ(rig.handles.size(), 3u);
  ASSERT_EQ(rig.weights.cols(), 3);
  ASSERT_EQ(rig.weights.rows(), rig.mesh.vertices.rows());
  for (size_t h : {h0, h1, h2}) {
    EXPECT_NEAR(rig.weights(rig.handles[h].vertex, static_cast<long>(h)), 1.0, 1e-6);
    EXPECT_LT((rig.mesh.vertices.row(rig.handles[h].vertex).transpose() - rig.handles[h].rest).norm(), 1e-9);
  }
  EXPECT_EQ(rig.handles[h0].translation, Eigen::Vector2d(5, 3));  // the old transform is kept
  EXPECT_DOUBLE_EQ(rig.handles[h0].rotation, 0.2);
  for (long v = 0; v < rig.weights.rows(); ++v) {
    EXPECT_NEAR(rig.weights.row(v).sum(), 1.0, 1e-6);
    EXPECT_GE(rig.weights.row(v).minCoeff(), -1e-9);
  }
  ASSERT_TRUE(doc_->selection().handle);
  EXPECT_EQ(*doc_->selection().handle, h2);
  // Removing one re-solves the others: still a partition of unity.
  doc_->execute(make_remove_handle(l, h1));
  const Rig& r2 = doc_->project().layers[l].rig;
  ASSERT_EQ(r2.weights.cols(), 2);
  for (long v = 0; v < r2.weights.rows(); ++v) EXPECT_NEAR(r2.weights.row(v).sum(), 1.0, 1e-6);
}

// The document's incrementally updated field against a field built from scratch.
void expect_same_field(const Document& doc, const char* when) {
  const DeformationField ref = build_field(doc.project());
  ASSERT_EQ(ref.layer_count(), doc.field().layer_count()) << when;
  const SplatCloud& s = doc.model().splats;
  RowPoints3f p(s.size(), 3);
  for (long i = 0; i < p.rows(); ++i) p.row(i) = s.positions.row(i);
  for (double az : {-40.0, 0.0, 12.0, 30.0}) {
    const OrbitView v{deg_to_rad(az), deg_to_rad(8.0)};
    RowPoints3f a, b;
    ref.evaluate(p, v, a);
    doc.field().evaluate(p, v, b);
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6f) << when << " at azimuth " << az;
    const auto wa = ref.weights(v), wb = doc.field().weights(v);
    for (size_t k = 0; k < wa.size(); ++k) EXPECT_DOUBLE_EQ(wa[k], wb[k]) << when;
  }
}

TEST_F(DocumentTest, FieldEqualsBuildFieldOfItsProject) {
  make_two_layers();
  expect_same_field(*doc_, "two layers");
  // The field actually deforms at the first layer's view.
  const SplatCloud& s = doc_->model().splats;
  RowPoints3f p(s.size(), 3), q;
  for (long i = 0; i < p.rows(); ++i) p.row(i) = s.positions.row(i);
  doc_->field().evaluate(p, {0.0, deg_to_rad(10.0)}, q);
  EXPECT_GT((p - q).cwiseAbs().maxCoeff(), 1e-3f);
  doc_->execute(make_move_handle(0, 1, {-8, 5}, 0.3), true);
  expect_same_field(*doc_, "after a handle move");
  doc_->execute(make_set_basis(1, {BasisKind::kGeodesic, 40.0, 15.0}));
  expect_same_field(*doc_, "after a basis change");
  doc_->execute(make_set_layer_enabled(0, false));
  expect_same_field(*doc_, "after disabling");
  doc_->execute(make_move_layer(1, 0));
  expect_same_field(*doc_, "after reordering");
  doc_->add_handle(0, {60, 90});
  expect_same_field(*doc_, "after adding a handle");
  doc_->undo();
  doc_->undo();
  expect_same_field(*doc_, "after undo");
  Model m;
  doc_->deformed({0.0, 0.2}, m);
  EXPECT_EQ(m.splats.size(), s.size());
}

TEST_F(DocumentTest, SavedProjectReopensEqual) {
  make_two_layers();
  const test::ScopedTempDir dir("document");
  const fs::path file = dir / "roundtrip.anamorph.json";
  doc_->save(file);
  const Document back = Document::open(file.string(), {.demo_splats = 3000}, ellipse_mask);
  EXPECT_EQ(project_to_json(back.project()), json());
  EXPECT_EQ(back.path(), fs::absolute(file));
  EXPECT_FALSE(back.dirty());
  EXPECT_TRUE(is_project_file(file));
  EXPECT_FALSE(is_project_file("bun.ply"));
  EXPECT_THROW(Document::open((dir / "missing.anamorph.json").string()), IoError);
}

TEST_F(DocumentTest, UpAxisOfAModelOpenedOnItsOwnIsKeptInItsProject) {
  const Document plain = Document::open("demo", {.demo_splats = 500});
  const Document turned = Document::open("demo", {.demo_splats = 500, .up = UpAxis::kMinusY});
  EXPECT_EQ(turned.project().up, UpAxis::kMinusY);
  const Eigen::Matrix3f r = up_axis_rotation(UpAxis::kMinusY);
  for (Eigen::Index i = 0; i < 500; i += 37)
    EXPECT_EQ(turned.model().splats.positions.row(i).transpose(),
              r * plain.model().splats.positions.row(i).transpose());
  // Saved and opened again, the project turns the model the same way (whatever the open options say).
  const test::ScopedTempDir dir("document");
  const fs::path file = dir / "up.anamorph.json";
  save_project(file, turned.project());
  const Document back = Document::open(file.string(), {.demo_splats = 500});
  EXPECT_EQ(back.project().up, UpAxis::kMinusY);
  EXPECT_EQ(back.model().splats.positions, turned.model().splats.positions);
}

// The up axis can be changed after opening (a Y-down scene opened without --up), undoably, before
// the first layer; the model turns exactly as opening it with that axis would, and back on undo.
TEST_F(DocumentTest, UpAxisChangesBeforeTheFirstLayerAndUndoes) {
  Document doc = Document::open("demo", {.demo_splats = 500});
  const Document turned = Document::open("demo", {.demo_splats = 500, .up = UpAxis::kMinusY});
  const Model rest = doc.model();
  const uint64_t rev = doc.model_revision();
  doc.execute(make_set_up_axis(UpAxis::kMinusY));
  EXPECT_EQ(doc.project().up, UpAxis::kMinusY);
  EXPECT_GT(doc.model_revision(), rev);
  EXPECT_TRUE(doc.dirty());
  EXPECT_EQ(doc.model().splats.positions, turned.model().splats.positions);
  EXPECT_EQ(doc.model().splats.rotations, turned.model().splats.rotations);
  EXPECT_EQ(doc.model().splats.sh_rest, turned.model().splats.sh_rest);
  EXPECT_EQ(doc.undo_label(), "set up axis -y");
  doc.undo();  // −y is a half turn: undone bit for bit
  EXPECT_EQ(doc.project().up, UpAxis::kPlusY);
  EXPECT_EQ(doc.model().splats.positions, rest.splats.positions);
  EXPECT_EQ(doc.model().splats.sh_rest, rest.splats.sh_rest);
  doc.redo();
  EXPECT_EQ(doc.model().splats.positions, turned.model().splats.positions);
  // +z from −y: the same as opening with +z (to float rounding of the quarter turn).
  const Document zup = Document::open("demo", {.demo_splats = 500, .up = UpAxis::kPlusZ});
  doc.execute(make_set_up_axis(UpAxis::kPlusZ));
  EXPECT_LT((doc.model().splats.positions - zup.model().splats.positions).cwiseAbs().maxCoeff(), 1e-5f);
  EXPECT_THROW(doc.execute(make_set_up_axis(UpAxis::kPlusZ)), InputError);  // already
  // With a layer the axis is fixed: the command throws and nothing changes.
  make_two_layers();
  const std::string before = json();
  const Model m = doc_->model();
  EXPECT_THROW(doc_->execute(make_set_up_axis(UpAxis::kMinusY)), InputError);
  EXPECT_EQ(json(), before);
  EXPECT_EQ(doc_->model().splats.positions, m.splats.positions);
}

TEST_F(DocumentTest, NewLayerNeedsAMaskRendererAndASilhouette) {
  Document bare = Document::open("demo", {.demo_splats = 500});
  EXPECT_THROW(bare.new_layer(request(0, 0)), InputError);
  bare.set_mask_renderer([](const Model&, const Camera& c, const std::optional<Eigen::Vector2f>&) {
    return Image(c.width, c.height, 1);  // covers nothing
  });
  EXPECT_THROW(bare.new_layer(request(0, 0)), InputError);
  EXPECT_FALSE(bare.dirty());
}

TEST(PreviewModel, KeepsEveryKthSplatGrownBySqrtK) {
  const Model full = load_studio_model("demo", {.demo_splats = 10000});
  const Model prev = preview_model(full, 2500);
  ASSERT_EQ(prev.splats.size(), 2500u);
  EXPECT_EQ(prev.splats.sh_degree, full.splats.sh_degree);
  for (long i : {0L, 1L, 1234L, 2499L}) {
    EXPECT_EQ(prev.splats.positions.row(i), full.splats.positions.row(4 * i));
    EXPECT_EQ(prev.splats.sh_rest.row(i), full.splats.sh_rest.row(4 * i));
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(std::exp(prev.splats.log_scales(i, a)), 2.0 * std::exp(full.splats.log_scales(4 * i, a)),
                  1e-5);
  }
  EXPECT_EQ(preview_model(full, 20000).splats.size(), 10000u);  // small enough already
  EXPECT_EQ(preview_model(full, 3000).splats.size(), 2500u);    // k = 4
  EXPECT_THROW(preview_model(full, 0), InputError);
}

TEST_F(DocumentTest, BonesCagesAndCutsAreUndoableStepsAndRemovable) {
  const size_t l = doc_->new_layer(request(0, 0));
  doc_->add_handle(l, {70, 125});
  RigShapes s;
  RigBone bone;
  bone.from = {100, 80};
  bone.to = {100, 110};
  s.bones.push_back(bone);
  doc_->add_shapes(l, s);
  const Rig& rig = doc_->project().layers[l].rig;
  ASSERT_EQ(rig.bones.size(), 1u);
  ASSERT_EQ(rig.handles.size(), 2u);
  EXPECT_EQ(doc_->undo_label(), "add bone");
  // Dragging its tip turns it so that it points there: 90 degrees from straight down to the right.
  const size_t bh = static_cast<size_t>(rig.bones[0].handle);
  const double theta = bone_rotation_towards(rig, 0, {130, 80});
  EXPECT_NEAR(theta, -std::numbers::pi / 2, 1e-12);
  doc_->execute(make_move_handle(l, bh, {0, 0}, theta));
  const std::vector<HandlePose> poses = handle_poses(doc_->project().layers[l].rig);
  EXPECT_LT((poses[bh](bone.to) - Eigen::Vector2d(130, 80)).norm(), 1e-9);
  // Removing the bone's handle removes the bone; undo brings both back.
  doc_->execute(make_remove_handle(l, bh));
  EXPECT_TRUE(doc_->project().layers[l].rig.bones.empty());
  EXPECT_EQ(doc_->project().layers[l].rig.handles.size(), 1u);
  doc_->undo();
  EXPECT_EQ(doc_->project().layers[l].rig.bones.size(), 1u);
  doc_->undo();  // the turn
  doc_->undo();  // the bone
  EXPECT_TRUE(doc_->project().layers[l].rig.bones.empty());
  EXPECT_EQ(doc_->project().layers[l].rig.handles.size(), 1u);
}

}  // namespace
}  // namespace anamorph::studio

namespace anamorph::studio {

// "Lasso" and "pick part": a layer restricted to a region of its view in one undoable step; the
// field is then the identity outside the region; a bad region changes nothing.
TEST_F(DocumentTest, SetRegionIsOneUndoableStep) {
  const size_t l = doc_->new_layer(request(0.0, 10.0));
  doc_->add_handle(l, {80, 50});
  doc_->execute(make_move_handle(l, 0, {6.0, -4.0}, 0.1));
  const std::string before = json();
  RegionRequest lasso;
  lasso.polygon = {{30, 20}, {130, 20}, {130, 90}, {30, 90}};
  lasso.source = "lasso";
  doc_->set_region(l, lasso);
  const std::string after = json();
  EXPECT_NE(after, before);
  const Rig& rig = doc_->project().layers[l].rig;
  ASSERT_EQ(rig.silhouette.region.kind, "polygon");
  EXPECT_EQ(rig.handles[0].translation, Eigen::Vector2d(6.0, -4.0));  // the pose is kept
  EXPECT_EQ(doc_->undo_label(), "set region");
  const RigWarp warp(rig);
  for (const Eigen::Vector2d& q :
       {Eigen::Vector2d(80, 130), Eigen::Vector2d(10, 10), Eigen::Vector2d(150, 60)})
    EXPECT_EQ(warp.map(q, nullptr), q);
  EXPECT_NE(warp.map({80, 50}, nullptr), Eigen::Vector2d(80, 50));
  doc_->undo();
  EXPECT_EQ(json(), before);
  doc_->redo();
  EXPECT_EQ(json(), after);
  // Pick the part under a pixel, then lift the region again.
  RegionRequest pick;
  pick.pick = Eigen::Vector2d(80, 80);
  pick.source = "pick";
  doc_->set_region(l, pick);
  EXPECT_EQ(doc_->project().layers[l].rig.silhouette.region.kind, "pick");
  doc_->set_region(l, RegionRequest{});
  EXPECT_TRUE(doc_->project().layers[l].rig.silhouette.region.empty());
  // A lasso that leaves the handle out is refused, and nothing changes.
  const std::string now = json();
  RegionRequest away;
  away.polygon = {{90, 100}, {150, 100}, {150, 150}, {90, 150}};
  away.source = "lasso";
  EXPECT_THROW(doc_->set_region(l, away), InputError);
  EXPECT_EQ(json(), now);
}

}  // namespace anamorph::studio

namespace anamorph::studio {
namespace {

// Two clusters of splats (centres (∓0.6, 0, 0), a cube of side 0.4 each) and a CPU mask renderer that
// covers a disc of 4 px around every projected centre in the depth range.
Model two_clusters() {
  Model m;
  const int per = 9 * 9 * 9;
  m.splats.resize(2 * per, 0);
  Eigen::Index k = 0;
  for (int c = 0; c < 2; ++c)
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j)
        for (int l = 0; l < 9; ++l, ++k) {
          m.splats.positions.row(k) << (c ? 0.6f : -0.6f) + 0.05f * (i - 4), 0.05f * (j - 4), 0.05f * (l - 4);
          m.splats.log_scales.row(k).setConstant(std::log(0.03f));
          m.splats.rotations.row(k) << 1, 0, 0, 0;
          m.splats.opacity_logits[k] = 3.f;
          m.splats.sh_dc.row(k).setZero();
        }
  return m;
}

Image centre_discs(const Model& m, const Camera& c, const std::optional<Eigen::Vector2f>& range) {
  Image out(c.width, c.height, 1);
  for (Eigen::Index i = 0; i < m.splats.positions.rows(); ++i) {
    const Eigen::Vector3d p = c.to_camera(m.splats.positions.row(i).transpose().cast<double>());
    if (p.z() <= 0 || (range && (p.z() < range->x() || p.z() > range->y()))) continue;
    const Eigen::Vector2d q = c.project_camera(p);
    for (int y = std::max(0, int(q.y()) - 4); y <= std::min(c.height - 1, int(q.y()) + 4); ++y)
      for (int x = std::max(0, int(q.x()) - 4); x <= std::min(c.width - 1, int(q.x()) + 4); ++x)
        if ((Eigen::Vector2d(x + 0.5, y + 0.5) - q).norm() <= 4) *out.pixel(x, y) = 255;
  }
  return out;
}

// "Frame region": the silhouette frames both clusters, a region around one frames that one (target at
// its centre, a smaller radius), and a depth range that holds nothing is refused.
TEST(FrameLayerRegion, FramesTheRegionsPartOrTheSilhouette) {
  Document doc(two_clusters(), Project{}, centre_discs);
  LayerRequest r;
  r.view = {0.0, 0.0};
  r.camera = frame_model(doc.model(), framing_options(200));
  const size_t l = doc.new_layer(r);
  const FramingOptions o = framing_options(300);
  const OrbitParams all = doc.frame_layer_region(l, o);
  EXPECT_LT(all.target.norm(), 1e-3);
  EXPECT_EQ(all.width, 300);
  // The left cluster (x < 0 projects to the left half).
  RegionRequest lasso;
  lasso.polygon = {{5, 5}, {99, 5}, {99, 195}, {5, 195}};
  lasso.source = "lasso";
  doc.set_region(l, lasso);
  const OrbitParams left = doc.frame_layer_region(l, o);
  EXPECT_LT((left.target - Eigen::Vector3d(-0.6, 0, 0)).norm(), 1e-3) << left.target.transpose();
  EXPECT_LT(left.radius, 0.5 * all.radius);
  // Nothing in the layer's depth range: a clear error.
  LayerDepth d;
  d.use_range = true, d.near = 0.1, d.far = 0.2;
  doc.execute(make_set_depth(l, d));
  EXPECT_THROW(doc.frame_layer_region(l, o), InputError);
  EXPECT_THROW(doc.frame_layer_region(5, o), InputError);
}

TEST_F(DocumentTest, TurnLayerFromTheRegionIsOneUndoableStep) {
  const size_t l = doc_->new_layer(request(0.0, 10.0));
  TurnRequest t;
  t.limit_azimuth_deg = {-50, 50};
  EXPECT_THROW(doc_->new_turn_layer(l, t), InputError);  // no region yet
  RegionRequest lasso;                                   // the top of the view: the ears
  lasso.polygon = {{30, 5}, {130, 5}, {130, 45}, {30, 45}};
  lasso.source = "lasso";
  doc_->set_region(l, lasso);
  const std::string before = json();
  const size_t k = doc_->new_turn_layer(l, t);
  ASSERT_EQ(k, 1u);
  ASSERT_TRUE(doc_->project().layers[k].turn.has_value());
  EXPECT_EQ(doc_->project().layers[k].rig.view.polar, doc_->project().layers[l].rig.view.polar);
  ASSERT_TRUE(doc_->field().layer(k).turn.has_value());
  EXPECT_EQ(doc_->field().layer(k).turn->max_azimuth, deg_to_rad(50.0));
  // The document's field is the project's: the ears turn from the side, the feet do not.
  const DeformationField built = build_field(doc_->project());
  Project below_turn = doc_->project();  // the rig layer alone: the feet must be where it puts them
  below_turn.layers.resize(k);
  const DeformationField below = build_field(below_turn);
  const FieldView side(OrbitView{deg_to_rad(40), deg_to_rad(10)});
  const SplatCloud& s = doc_->model().splats;
  size_t moved = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const Eigen::Vector3d p = s.positions.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
    const Eigen::Vector3d a = doc_->field().evaluate_point(p, side, nullptr);
    EXPECT_EQ(a, built.evaluate_point(p, side, nullptr));
    moved += (a - p).norm() > 1e-3;
    if (p.y() < -0.4) {
      EXPECT_EQ(a, below.evaluate_point(p, side, nullptr));
    }
  }
  EXPECT_GT(moved, 20u);
  doc_->undo();
  EXPECT_EQ(json(), before);
  EXPECT_EQ(doc_->field().layer_count(), 1u);
}

}  // namespace
}  // namespace anamorph::studio

namespace anamorph::studio {

// Mirror handle: the partner sits at the reflected rest position with the reflected transform, one
// undoable step; a drag of either moves the other mirrored (one command, one undo step). Mirror layer:
// the mirror image added on top, undoable. A region with a depth range: rig and depth in one step.
TEST_F(DocumentTest, MirrorHandleMirrorLayerAndRegionWithDepth) {
  const size_t l = doc_->new_layer(request(0.0, 10.0));
  doc_->add_handle(l, {60, 50});
  doc_->add_handle(l, {80, 120});
  doc_->execute(make_move_handle(l, 0, {-6.0, 3.0}, 0.2));
  const std::string before = json();
  const std::array<Eigen::Vector2d, 2> line{Eigen::Vector2d(80, 0), Eigen::Vector2d(80, 160)};  // x = 80
  const size_t b = doc_->mirror_handle(l, 0, line);
  const Rig& rig = doc_->project().layers[l].rig;
  ASSERT_EQ(rig.handles.size(), 3u);
  EXPECT_NEAR(rig.handles[b].rest.x(), 100.0, 0.5);
  EXPECT_NEAR(rig.handles[b].rest.y(), 50.0, 0.5);
  EXPECT_NEAR(rig.handles[b].translation.x(), 6.0, 1e-12);
  EXPECT_NEAR(rig.handles[b].translation.y(), 3.0, 1e-12);
  EXPECT_NEAR(rig.handles[b].rotation, -0.2, 1e-12);
  EXPECT_EQ(doc_->undo_label(), "mirror handle");
  ASSERT_TRUE(doc_->mirror_partner(l, 0).has_value());
  EXPECT_EQ(doc_->mirror_partner(l, 0)->handle, b);
  EXPECT_EQ(doc_->mirror_partner(l, b)->handle, 0u);
  EXPECT_FALSE(doc_->mirror_partner(l, 1).has_value());
  // A drag (two merged moves) of the partner moves handle 0 mirrored.
  const size_t steps = doc_->history_size();
  doc_->execute(make_move_handle(l, b, {10.0, 1.0}, 0.0, doc_->mirror_partner(l, b)));
  doc_->execute(make_move_handle(l, b, {12.0, -2.0}, 0.1, doc_->mirror_partner(l, b)), true);
  EXPECT_EQ(doc_->history_size(), steps + 1);
  EXPECT_NEAR(doc_->project().layers[l].rig.handles[0].translation.x(), -12.0, 1e-12);
  EXPECT_NEAR(doc_->project().layers[l].rig.handles[0].translation.y(), -2.0, 1e-12);
  EXPECT_NEAR(doc_->project().layers[l].rig.handles[0].rotation, -0.1, 1e-12);
  // The field is the project's (the document's sync of the pose).
  const DeformationField built = build_field(doc_->project());
  const FieldView v({0.0, deg_to_rad(10.0)}, doc_->project().layers[l].rig.camera);
  const Eigen::Vector3d q(0.1, 0.6, 0.2);
  EXPECT_EQ(doc_->field().evaluate_point(q, v, nullptr), built.evaluate_point(q, v, nullptr));
  doc_->undo();
  EXPECT_NEAR(doc_->project().layers[l].rig.handles[0].translation.x(), -6.0, 1e-12);
  doc_->undo();
  EXPECT_EQ(json(), before);
  EXPECT_FALSE(doc_->mirror_partner(l, 0).has_value());  // the partner is gone with the undo
  doc_->redo();
  EXPECT_TRUE(doc_->mirror_partner(l, 0).has_value());
  EXPECT_THROW(doc_->mirror_handle(l, 0, {Eigen::Vector2d(1, 1), Eigen::Vector2d(1, 1)}), InputError);
  EXPECT_THROW(doc_->mirror_handle(l, 7, line), InputError);
  // Mirror layer through x = 0: on top, named "(mirror)", one undoable step.
  const std::string with_handles = json();
  const size_t m = doc_->add_mirror_layer(l, make_mirror_plane({1, 0, 0, 0}));
  EXPECT_EQ(m, 1u);
  EXPECT_EQ(doc_->project().layers[m].name, doc_->project().layers[l].name + " (mirror)");
  EXPECT_EQ(project_to_json(doc_->project()), [&] {
    Project p = doc_->project();
    p.layers.pop_back();
    p.layers.push_back(mirror_layer(p.layers[l], make_mirror_plane({1, 0, 0, 0})));
    return project_to_json(p);
  }());
  doc_->undo();
  EXPECT_EQ(json(), with_handles);
  // A picked region with a depth range: both in one step.
  LayerDepth d = doc_->project().layers[l].depth;
  d.use_range = true, d.near = 1.0, d.far = 9.0;
  RegionRequest pick;
  pick.pick = Eigen::Vector2d(80, 80);
  pick.source = "pick";
  doc_->set_region(l, pick, d);
  EXPECT_TRUE(doc_->project().layers[l].depth.use_range);
  EXPECT_EQ(doc_->project().layers[l].depth.far, 9.0);
  EXPECT_EQ(doc_->project().layers[l].rig.silhouette.region.kind, "pick");
  EXPECT_EQ(doc_->undo_label(), "set region and depth range");
  doc_->undo();
  EXPECT_EQ(json(), with_handles);
}

}  // namespace anamorph::studio
