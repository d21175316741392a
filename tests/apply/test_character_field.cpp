// The field on a moving character (anamorph/apply/character_field.h, docs/design.md §23): an edit
// authored at a pose lands on the posed model as on a still one; an anchored layer's weight follows its
// joint, not the world; the Jacobian of skinning ∘ field against finite differences; the float path
// against the double reference; a model without a character takes the old path bit for bit.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "anamorph/anim/skinning.h"
#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/view_basis.h"
#include "character_test_scene.h"
#include "skin_test_helpers.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

constexpr double kPi = std::numbers::pi;

using test::deg;
using test::seen_from;
using test::test_camera;
using test::test_character;
using test::test_mesh;

// A layer authored from `view` of test_camera(): a bump that drags the upper half of the image.
FieldLayer bump_layer(const OrbitView& view, const char* name = "bump") {
  FieldLayer l;
  l.name = name;
  l.view = view;
  l.camera = make_orbit_camera(view, test_camera());
  l.target = test_camera().target;
  l.warp = std::make_shared<BumpWarp>(Eigen::Vector2d(150, 110), 60.0, Eigen::Vector2d(14, -9));
  l.basis.width_azimuth_deg = 15;
  l.basis.width_polar_deg = 15;
  return l;
}

TEST(CharacterField, AtTheAuthoringPoseTheEditLandsOnThePosedModelAsOnAStillOne) {
  const Character c = test_character();
  const TriMesh bind = test_mesh();
  const CharacterTime t0{.clip = 0, .time = 1.3};  // the body turned 117°, the head nodding
  const OrbitView v = deg(30, 10);
  DeformationField field;
  field.add_layer(bump_layer(v));
  const CharacterField cf(field, c, {LayerBinding{.authored = t0, .anchor = 2}});
  const CharacterPose pose = pose_character(c, t0);
  TriMesh out;
  CharacterMeshDeformer(cf, bind).update(seen_from(v), pose, out);
  // The still model the layer was rigged on: the character posed at t0.
  const TriMesh posed = pose_mesh(bind, c, &c.clips[0], t0.time);
  const Camera cam = field.layer(0).camera;
  const auto& warp = *field.layer(0).warp;
  double moved = 0;
  for (Eigen::Index i = 0; i < bind.vertices.rows(); ++i) {
    const Eigen::Vector3d y = posed.vertices.row(i).transpose().cast<double>();
    const Eigen::Vector3d still = field.evaluate_point(y, seen_from(v), nullptr);
    const Eigen::Vector3d x = out.vertices.row(i).transpose().cast<double>();
    EXPECT_LT((x - still).norm(), 2e-5) << "vertex " << i;
    // Alignment: the posed, deformed vertex projects where the 2D edit sends the posed one.
    const Eigen::Vector2d target = warp.map(cam.project(y), nullptr);
    EXPECT_LT((cam.project(x) - target).norm(), 2e-3) << "vertex " << i;
    moved = std::max(moved, (x - y).norm());
  }
  EXPECT_GT(moved, 0.05);  // the edit does move the character
}

TEST(CharacterField, AnAnchoredLayersWeightFollowsItsJointNotTheWorld) {
  const Character c = test_character();
  const OrbitView front = deg(0, 0);
  DeformationField field;
  field.add_layer(bump_layer(front, "on the body"));
  field.add_layer(bump_layer(front, "in the world"));
  // Authored in the rest pose, one anchored to the body, one to the root (which does not move).
  const CharacterField cf(field, c, {LayerBinding{.authored = {}, .anchor = 1}, LayerBinding{}});
  EXPECT_EQ(cf.group_count(), 2u);
  const CharacterPose rest = pose_character(c, {});
  const std::vector<double> w0 = cf.weights(seen_from(front), rest);
  EXPECT_DOUBLE_EQ(w0[0], 1.0);
  EXPECT_DOUBLE_EQ(w0[1], 1.0);
  // t = 1: the body has turned 90° about +y, so its front (+z) faces +x, seen from azimuth 90°.
  const CharacterPose turned = pose_character(c, {.clip = 0, .time = 1.0});
  const std::vector<double> w_side = cf.weights(seen_from(deg(90, 0)), turned);
  EXPECT_NEAR(w_side[0], 1.0, 1e-9);  // the camera sees the body from its front
  EXPECT_LT(w_side[1], 1e-6);         // the world-anchored one is 90° off its view
  const std::vector<double> w_front = cf.weights(seen_from(front), turned);
  EXPECT_LT(w_front[0], 1e-6);  // from the world's front, the body is seen from its side
  EXPECT_DOUBLE_EQ(w_front[1], 1.0);
  // The bind-space correction the body layer makes is the same at both: the edit turned with the body.
  DeformationField body;
  body.add_layer(bump_layer(front));
  const CharacterField bf(body, c, {LayerBinding{.authored = {}, .anchor = 1}});
  const TriMesh bind = test_mesh();
  const CharacterMeshDeformer d(bf, bind);
  TriMesh at_rest, at_turn;
  d.update_bind(seen_from(front), rest, at_rest);
  d.update_bind(seen_from(deg(90, 0)), turned, at_turn);
  EXPECT_LT((at_rest.vertices - at_turn.vertices).cwiseAbs().maxCoeff(), 1e-5f);
  EXPECT_GT((at_rest.vertices - bind.vertices).cwiseAbs().maxCoeff(), 0.05f);
  // And posed at t = 1 it is the rest edit turned with the body.
  TriMesh posed;
  d.update(seen_from(deg(90, 0)), turned, posed);
  TriMesh corrected = bind;
  corrected.vertices = at_rest.vertices;
  const TriMesh expected = pose_mesh(corrected, c, &c.clips[0], 1.0);
  EXPECT_LT((posed.vertices - expected.vertices).cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(CharacterField, JacobianOfSkinningAfterTheFieldMatchesFiniteDifferences) {
  const Character c = test_character();
  const TriMesh bind = test_mesh(80);
  DeformationField field;
  field.add_layer(bump_layer(deg(20, 5), "first"));
  field.add_layer(bump_layer(deg(35, 0), "second"));
  const CharacterField cf(field, c,
                          {LayerBinding{.authored = {.clip = 0, .time = 0.4}, .anchor = 2},
                           LayerBinding{.authored = {.clip = 0, .time = 1.5}, .anchor = 1}});
  const CharacterPose now = pose_character(c, {.clip = 0, .time = 0.9});
  const FieldView v = seen_from(deg(60, 8));
  const std::vector<double> w = cf.weights(v, now);
  ASSERT_GT(w[0] + w[1], 0.05) << "the check needs a view where the layers act";
  TriMesh out;
  CharacterMeshDeformer(cf, bind).update(v, now, out);
  for (Eigen::Index i = 0; i < bind.vertices.rows(); ++i) {
    // The float path against the double reference: Jacobian, positions and cof(J)·n.
    test::expect_vertex_matches_reference(cf, bind, out, i, v, now);
  }
}

TEST(CharacterField, WithNoLayerActingTheMeshIsOnlySkinned) {
  const Character c = test_character();
  const TriMesh bind = test_mesh(50);
  DeformationField field;
  field.add_layer(bump_layer(deg(0, 0)));
  const CharacterField cf(field, c, {LayerBinding{}});
  const CharacterPose now = pose_character(c, {.clip = 0, .time = 0.7});
  TriMesh out;
  CharacterMeshDeformer(cf, bind).update(seen_from(deg(180, 0)), now, out);  // behind: B ≈ 0
  const TriMesh posed = pose_mesh(bind, c, &c.clips[0], 0.7);
  EXPECT_LT((out.vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-6f);
  EXPECT_LT((out.normals - posed.normals).cwiseAbs().maxCoeff(), 1e-5f);
}

// A mesh without skin weights on a character (a prop): not posed, deformed as the plain field deforms it.
TEST(CharacterField, AnUnskinnedMeshOnACharacterIsDeformedAsByThePlainField) {
  TriMesh m = test_mesh(300);
  m.skin = SkinWeights{};
  Model model;
  model.meshes.push_back(m);
  DeformationField field;
  field.add_layer(bump_layer(deg(10, 0)));
  const FieldView v = seen_from(deg(15, 5));
  const TriMesh old = deform_mesh(field, v, m);
  // An unskinned mesh on a character field with every layer at rest and on the root: the same field.
  const CharacterField cf(field, test_character(), {LayerBinding{}});
  TriMesh via_character;
  CharacterMeshDeformer(cf, m).update(v, pose_character(cf.character(), {}), via_character);
  EXPECT_EQ(0, std::memcmp(old.vertices.data(), via_character.vertices.data(),
                           sizeof(float) * static_cast<size_t>(old.vertices.size())));
  EXPECT_LT((old.normals - via_character.normals).cwiseAbs().maxCoeff(), 1e-6f);
}

// Random skins: up to 8 influences in any of the slots, joints repeated; with `empty`, every 37th vertex
// has no weight at all (S = 0: left alone by each conjugation, posed onto the origin).
TriMesh random_skin_mesh(size_t n, bool empty, unsigned seed) {
  TriMesh m = test_mesh(n);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.05f, 1.f);
  std::uniform_int_distribution<int> joint(0, 2), slot(0, 7), count(1, 8);
  m.skin = test::empty_skin(m.vertices.rows());
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i) {
    if (empty && i % 37 == 5) continue;
    for (int k = count(rng); k > 0; --k) {
      const int s = slot(rng);
      m.skin.joints(i, s) = joint(rng);
      m.skin.weights(i, s) = u(rng);
    }
    m.skin.weights.row(i) /= m.skin.weights.row(i).sum();
  }
  return m;
}

// cof(J)·n normalised (zero stays zero), by the columns' cross products: defined for singular J too.
Eigen::Vector3d cofactor_normal(const Eigen::Matrix3d& j, const Eigen::Vector3d& n) {
  Eigen::Matrix3d cof;
  cof.col(0) = j.col(1).cross(j.col(2));
  cof.col(1) = j.col(2).cross(j.col(0));
  cof.col(2) = j.col(0).cross(j.col(1));
  const Eigen::Vector3d r = cof * n;
  return r.norm() > 0 ? Eigen::Vector3d(r.normalized()) : r;
}

// The 8-lane path (blend, conjugation, Jacobian products, normals) against the double reference
// evaluate_point vertex by vertex, on random skins; a count that is not a multiple of 8, small blocks;
// three groups (two posed and anchored, one at rest: no conjugation where every S_g = I); the posed,
// the bind-space and the only-posed outputs.
TEST(CharacterField, TheLanePathMatchesTheScalarReferenceOnRandomSkins) {
  const Character c = test_character();
  FieldOptions small_blocks;
  small_blocks.block_size = 64;
  DeformationField field(small_blocks);
  field.add_layer(bump_layer(deg(20, 5), "first"));
  field.add_layer(bump_layer(deg(110, 5), "second"));
  field.add_layer(bump_layer(deg(50, 5), "third"));
  const CharacterField cf(field, c,
                          {LayerBinding{.authored = {.clip = 0, .time = 0.4}, .anchor = 2},
                           LayerBinding{.authored = {.clip = 0, .time = 1.5}, .anchor = 1}, LayerBinding{}});
  ASSERT_EQ(cf.group_count(), 3u);
  const CharacterPose now = pose_character(c, {.clip = 0, .time = 0.9});
  const FieldView v = seen_from(deg(60, 8));
  for (const double w : cf.weights(v, now)) ASSERT_GT(w, 0.5) << "the check needs every layer acting";
  for (const bool empty : {false, true}) {
    SCOPED_TRACE(empty ? "with weightless vertices" : "every vertex weighted");
    const TriMesh bind = random_skin_mesh(203, empty, empty ? 17 : 13);
    const CharacterMeshDeformer d(cf, bind);
    TriMesh posed, in_bind, only_posed;
    d.update(v, now, posed);
    d.update_bind(v, now, in_bind);
    d.update(seen_from(deg(200, 0)), now, only_posed);  // behind every layer
    ASSERT_TRUE(cf.is_identity(seen_from(deg(200, 0)), now));
    const TriMesh skinned = pose_mesh(bind, c, &c.clips[0], 0.9);
    double worst_x = 0, worst_n = 0, worst_d = 0;
    for (Eigen::Index i = 0; i < bind.vertices.rows(); ++i) {
      const Eigen::Vector3d p = bind.vertices.row(i).transpose().cast<double>();
      const Eigen::Vector3d n = bind.normals.row(i).transpose().cast<double>();
      Eigen::Matrix3d j;
      const Eigen::Vector3d x = cf.evaluate_point(p, bind.skin, i, v, now, &j);
      worst_x = std::max(worst_x, (posed.vertices.row(i).transpose().cast<double>() - x).norm());
      worst_n =
          std::max(worst_n, (posed.normals.row(i).transpose().cast<double>() - cofactor_normal(j, n)).norm());
      // D_n = S(t)⁻¹·x where S(t) is invertible; a weightless vertex is left where it was.
      const Eigen::Matrix<double, 3, 4> s = blend_vertex_transform(bind.skin, i, now.skinning);
      const Eigen::Vector3d dn = in_bind.vertices.row(i).transpose().cast<double>();
      if (bind.skin.weights.row(i).sum() == 0.f) {
        EXPECT_EQ(dn, p) << "vertex " << i;
        EXPECT_EQ(posed.vertices.row(i).norm(), 0.f) << "vertex " << i;
      } else {
        worst_d = std::max(worst_d, (s.leftCols<3>() * dn + s.col(3) - x).norm());
      }
      EXPECT_LT((only_posed.vertices.row(i) - skinned.vertices.row(i)).norm(), 1e-6f) << "vertex " << i;
      EXPECT_LT((only_posed.normals.row(i) - skinned.normals.row(i)).norm(), 1e-5f) << "vertex " << i;
    }
    EXPECT_LT(worst_x, 2e-5);
    EXPECT_LT(worst_n, 2e-4);
    EXPECT_LT(worst_d, 2e-5);
    EXPECT_GT((posed.vertices - skinned.vertices).cwiseAbs().maxCoeff(), 1e-3f) << "the layers must move it";
  }
}

TEST(CharacterField, RejectsBadBindingsAndNamesWhatExists) {
  const Character c = test_character();
  DeformationField field;
  field.add_layer(bump_layer(deg(0, 0)));
  EXPECT_THROW(CharacterField(field, c, {}), InputError);
  EXPECT_THROW(CharacterField(field, c, {LayerBinding{.authored = {.clip = 5, .time = 0}, .anchor = -1}}),
               InputError);
  EXPECT_THROW(CharacterField(field, c, {LayerBinding{.authored = {.clip = 0, .time = NAN}, .anchor = -1}}),
               InputError);
  EXPECT_THROW(CharacterField(field, c, {LayerBinding{.authored = {}, .anchor = 9}}), InputError);
  EXPECT_THROW(CharacterField(field, Character{}, {LayerBinding{.authored = {}, .anchor = 0}}), InputError);
  try {
    find_clip_or_throw(c, "walk", "--clip");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("clips: turn, still"), std::string::npos) << e.what();
  }
  try {
    find_joint_or_throw(c, "tail", "--anchor");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("joints: root, body, head"), std::string::npos) << e.what();
  }
  EXPECT_EQ(find_joint_or_throw(c, "head", "--anchor"), 2);
  EXPECT_EQ(find_clip_or_throw(c, "", "--clip"), -1);
  // VDG needs one binding for every layer.
  FieldOptions vdg;
  vdg.mode = BlendMode::kVdg;
  DeformationField two(vdg);
  two.add_layer(bump_layer(deg(0, 0)));
  two.add_layer(bump_layer(deg(90, 0)));
  EXPECT_THROW(CharacterField(two, c, {LayerBinding{}, LayerBinding{.authored = {}, .anchor = 2}}),
               InputError);
  EXPECT_NO_THROW(CharacterField(
      two, c, {LayerBinding{.authored = {}, .anchor = 2}, LayerBinding{.authored = {}, .anchor = 2}}));
}

}  // namespace
}  // namespace anamorph
