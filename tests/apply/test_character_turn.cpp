// Turn layers on a moving character (docs/design.md §30): authored at a pose with an anchor joint, the
// layer turns the posed model at that pose exactly as a still turn layer turns the posed mesh; at
// another time the turned part rides on its joint (its pivot where the joint carried it) and faces the
// camera as the anchor sees it; the Jacobian of skinning ∘ field matches finite differences, and the
// float path the double reference.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <memory>

#include "anamorph/anim/skinning.h"
#include "anamorph/apply/character_field.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/turn_layer.h"
#include "character_test_scene.h"

namespace anamorph {
namespace {

using test::deg;
using test::seen_from;
using test::test_camera;
using test::test_character;
using test::test_mesh;

constexpr int kHead = 2;
const CharacterTime kAuthored{.clip = 0, .time = 1.3};  // the body turned 117°, the head nodding

// The head's bind → posed map at `t` (its skinning matrix: every point below is weighted to it alone).
Eigen::Matrix4d head_skinning(const Character& c, const CharacterTime& t) {
  return pose_character(c, t).skinning[kHead];
}

Eigen::Vector3d apply(const Eigen::Matrix4d& m, const Eigen::Vector3d& p) {
  return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>();
}

// A turn layer authored from `view` at the pose kAuthored: the top of the head, a box of half extent 0.07
// about bind (0, 0.62, 0) in the head's frame as posed there, pivot at bind (0, 0.55, 0), falloff 0.05,
// gains 1, no limits. Everything it moves (bind y ≥ 0.5) is weighted to the head alone.
FieldLayer head_turn(const Character& c, const OrbitView& view) {
  const Eigen::Matrix4d k = head_skinning(c, kAuthored);
  FieldLayer l;
  l.name = "head turn";
  l.view = view;
  l.camera = make_orbit_camera(view, test_camera());
  l.target = test_camera().target;
  l.warp = std::make_shared<AffineWarp>(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
  TurnLayer t;
  t.pivot = apply(k, {0, 0.55, 0});
  t.box_centre = apply(k, {0, 0.62, 0});
  t.box_frame = k.topLeftCorner<3, 3>().transpose();  // world → box: the head's axes as posed
  t.box_half = Eigen::Vector3d::Constant(0.07);
  t.falloff = 0.05;
  l.turn = t;
  return l;
}

// Points weighted to the head alone (bind space), as a skin for evaluate_point.
SkinWeights head_skin(Eigen::Index n) {
  SkinWeights s = test::empty_skin(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    s.joints(i, 0) = kHead;
    s.weights(i, 0) = 1.f;
  }
  return s;
}

TEST(CharacterTurn, AtTheAuthoringPoseItTurnsThePosedModelAsAStillTurnLayerTurnsThePosedMesh) {
  const Character c = test_character();
  const TriMesh bind = test_mesh(3000);
  const OrbitView key = deg(30, 10);
  DeformationField field;
  field.add_layer(head_turn(c, key));
  const CharacterField cf(field, c, {LayerBinding{.authored = kAuthored, .anchor = kHead}});
  const CharacterPose pose = pose_character(c, kAuthored);
  const TriMesh posed = pose_mesh(bind, c, &c.clips[0], kAuthored.time);
  for (const OrbitView& v : {key, deg(75, 25), deg(-40, -10)}) {
    SCOPED_TRACE("view " + std::to_string(rad_to_deg(v.azimuth)) + "," + std::to_string(rad_to_deg(v.polar)));
    TriMesh out;
    CharacterMeshDeformer(cf, bind).update(seen_from(v), pose, out);
    double moved = 0;
    for (Eigen::Index i = 0; i < bind.vertices.rows(); ++i) {
      const Eigen::Vector3d y = posed.vertices.row(i).transpose().cast<double>();
      const Eigen::Vector3d still = field.evaluate_point(y, seen_from(v), nullptr);
      const Eigen::Vector3d x = out.vertices.row(i).transpose().cast<double>();
      EXPECT_LT((x - still).norm(), 2e-5) << "vertex " << i;
      // The double reference on the character against the still layer on the posed point in double.
      const Eigen::Vector3d p = bind.vertices.row(i).transpose().cast<double>();
      const Eigen::Matrix<double, 3, 4> s = blend_vertex_transform(bind.skin, i, pose.skinning);
      const Eigen::Vector3d yd = s.leftCols<3>() * p + s.col(3);
      const Eigen::Vector3d xd = cf.evaluate_point(p, bind.skin, i, seen_from(v), pose, nullptr);
      EXPECT_LT((xd - field.evaluate_point(yd, seen_from(v), nullptr)).norm(), 1e-12) << "vertex " << i;
      moved = std::max(moved, (x - y).norm());
    }
    if (v.azimuth == key.azimuth && v.polar == key.polar)
      EXPECT_LT(moved, 2e-5) << "from its own view a turn layer turns nothing";
    else
      EXPECT_GT(moved, 0.03) << "away from its view the part turns";
  }
}

TEST(CharacterTurn, AtAnotherTimeThePartTurnsAboutWhereItsJointCarriedThePivotTowardTheCamera) {
  const Character c = test_character();
  const OrbitView key = deg(30, 10);
  DeformationField field;
  field.add_layer(head_turn(c, key));
  const CharacterField on_head(field, c, {LayerBinding{.authored = kAuthored, .anchor = kHead}});
  const CharacterField on_root(field, c, {LayerBinding{.authored = kAuthored, .anchor = 0}});
  const Eigen::Matrix4d k_then = head_skinning(c, kAuthored);
  const TurnLayer& turn = *field.layer(0).turn;
  // Bind points: the pivot, the box's centre and a point 0.03 from it along the part's direction d_k
  // (the layer's view direction, as posed at the authoring time), all on the head.
  const Eigen::Matrix4d k_inv = k_then.inverse();
  const Eigen::Vector3d d_k = orbit_direction(key);
  const Eigen::Vector3d p_pivot = apply(k_inv, turn.pivot), p_c = apply(k_inv, turn.box_centre),
                        p_d = apply(k_inv, turn.box_centre + 0.03 * d_k);
  const SkinWeights skin = head_skin(3);
  for (const double t : {0.4, 1.8}) {
    SCOPED_TRACE("t = " + std::to_string(t));
    const CharacterTime when{.clip = 0, .time = t};
    const CharacterPose now = pose_character(c, when);
    // The head's motion since the authoring time (rigid: the clip only rotates).
    const Eigen::Matrix4d a = now.skinning[kHead] * k_inv;
    for (const OrbitView& view : {deg(100, 15), deg(-60, 30)}) {
      const FieldView v = seen_from(view);
      const Eigen::Vector3d pivot = on_head.evaluate_point(p_pivot, skin, 0, v, now, nullptr);
      EXPECT_LT((pivot - apply(a, turn.pivot)).norm(), 1e-12) << "the pivot rides on the head";
      // With gains 1 and no limit, the part's direction is turned onto the camera's direction about the
      // layer's target, where the head carried the target: d = (eye − A·target) / |…|.
      const Eigen::Vector3d toward = (*v.eye - apply(a, test_camera().target)).normalized();
      const Eigen::Vector3d dir = (on_head.evaluate_point(p_d, skin, 2, v, now, nullptr) -
                                   on_head.evaluate_point(p_c, skin, 1, v, now, nullptr)) /
                                  0.03;
      EXPECT_LT((dir - toward).norm(), 1e-9) << "the part faces the camera as the head sees it";
      // Anchored to the root instead (which does not move), the drive angles come from the world's view:
      // the part, carried by the head, no longer faces the camera.
      const Eigen::Vector3d dir_root = (on_root.evaluate_point(p_d, skin, 2, v, now, nullptr) -
                                        on_root.evaluate_point(p_c, skin, 1, v, now, nullptr)) /
                                       0.03;
      EXPECT_GT((dir_root - toward).norm(), 0.1);
    }
  }
}

TEST(CharacterTurn, JacobianMatchesFiniteDifferencesAndTheLanePathTheReference) {
  const Character c = test_character();
  const TriMesh bind = test_mesh(160);
  DeformationField field;
  // A turn layer whose falloff shell crosses the blended neck (bind y in 0.25..0.45), then a bump layer.
  FieldLayer turn = head_turn(c, deg(20, 5));
  turn.turn->box_half = Eigen::Vector3d(0.12, 0.08, 0.12);
  turn.turn->falloff = 0.3;
  field.add_layer(turn);
  FieldLayer bump;
  bump.name = "bump";
  bump.view = deg(35, 0);
  bump.camera = make_orbit_camera(bump.view, test_camera());
  bump.target = test_camera().target;
  bump.warp = std::make_shared<BumpWarp>(Eigen::Vector2d(150, 110), 60.0, Eigen::Vector2d(14, -9));
  bump.basis.width_azimuth_deg = 25;
  bump.basis.width_polar_deg = 25;
  field.add_layer(bump);
  const CharacterField cf(field, c,
                          {LayerBinding{.authored = kAuthored, .anchor = kHead},
                           LayerBinding{.authored = {.clip = 0, .time = 0.4}, .anchor = 1}});
  const CharacterPose now = pose_character(c, {.clip = 0, .time = 0.9});
  const FieldView v = seen_from(deg(60, 8));
  TriMesh out;
  CharacterMeshDeformer(cf, bind).update(v, now, out);
  int shell = 0;
  for (Eigen::Index i = 0; i < bind.vertices.rows(); ++i) {
    test::expect_vertex_matches_reference(cf, bind, out, i, v, now);
    const float w = bind.skin.weights(i, 1);
    if (w > 0.f && w < 1.f) ++shell;
  }
  EXPECT_GT(shell, 10) << "the check needs blended vertices";
}

}  // namespace
}  // namespace anamorph
