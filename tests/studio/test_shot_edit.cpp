// The Shot panel's document side: key edits of the camera path (sorted, distinct times), the orbit
// that stands where a pose stands, and undo/redo of shot edits through the document's history.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/studio/document.h"
#include "anamorph/studio/shot_edit.h"

namespace anamorph::studio {
namespace {

CameraPose pose_at_view(double az_deg, double polar_deg, double radius = 3.0) {
  OrbitParams p;
  p.target = Eigen::Vector3d(0.1, 0.2, -0.3);
  p.radius = radius;
  return orbit_pose({deg_to_rad(az_deg), deg_to_rad(polar_deg)}, p);
}

std::string times(const CameraPath& p) {
  std::string s;
  for (const CameraKey& k : p.keys) s += (s.empty() ? "" : " ") + std::to_string(k.t).substr(0, 4);
  return s;
}

TEST(ShotEdit, KeysStaySortedWithDistinctTimes) {
  CameraPath p;
  size_t i = 99;
  p = with_key(p, 2.0, pose_at_view(40, 0), &i);
  EXPECT_EQ(i, 0u);
  p = with_key(p, 0.0, pose_at_view(0, 0), &i);
  EXPECT_EQ(i, 0u);
  p = with_key(p, 1.0, pose_at_view(20, 0), &i);
  EXPECT_EQ(i, 1u);
  EXPECT_EQ(times(p), "0.00 1.00 2.00");
  // A key at the same time replaces that key's pose.
  p = with_key(p, 1.0 + 1e-9, pose_at_view(25, 5), &i);
  EXPECT_EQ(i, 1u);
  ASSERT_EQ(p.keys.size(), 3u);
  EXPECT_EQ(p.keys[1].pose.orbit_view->azimuth, deg_to_rad(25.0));
  EXPECT_EQ(key_at(p, 2.0), std::optional<size_t>(2));
  EXPECT_FALSE(key_at(p, 1.5));
  EXPECT_EQ(shot_end(p), 2.0);
  EXPECT_EQ(shot_end(CameraPath{}), 0.0);
  // Moving re-sorts; onto another key's time or out of range is refused.
  p = with_key_moved(p, 0, 3.0, &i);
  EXPECT_EQ(i, 2u);
  EXPECT_EQ(times(p), "1.00 2.00 3.00");
  EXPECT_EQ(p.keys[2].pose.orbit_view->azimuth, 0.0);
  EXPECT_THROW(with_key_moved(p, 0, 2.0), InputError);
  EXPECT_NO_THROW(with_key_moved(p, 0, 1.0));  // onto its own time
  EXPECT_THROW(with_key_moved(p, 5, 1.0), InputError);
  EXPECT_THROW(with_key_moved(p, 0, -1.0), InputError);
  EXPECT_THROW(with_key(p, NAN, pose_at_view(0, 0)), InputError);
  p = without_key(p, 1);
  EXPECT_EQ(times(p), "1.00 3.00");
  EXPECT_THROW(without_key(p, 2), InputError);
  validate_camera_path(p);  // what the studio makes is a valid path
}

TEST(ShotEdit, OrbitOfAPoseStandsWhereItStands) {
  // An orbit camera's pose: its own view, target and radius exactly.
  const CameraPose o = pose_at_view(30, 12, 2.5);
  const PoseOrbit a = orbit_of_pose(o, 1.0);
  EXPECT_EQ(a.view.azimuth, deg_to_rad(30.0));
  EXPECT_EQ(a.view.polar, deg_to_rad(12.0));
  EXPECT_EQ(a.target, Eigen::Vector3d(0.1, 0.2, -0.3));
  EXPECT_NEAR(a.radius, 2.5, 1e-12);
  // A look-at pose (Y up, no roll): the orbit camera about its target is the same camera.
  const Eigen::Vector3d eye(1.5, 0.7, 2.0), target(0.2, 0.1, 0.0);
  const CameraPose l = look_at_pose(eye, target, Eigen::Vector3d::UnitY(), deg_to_rad(40.0));
  const PoseOrbit b = orbit_of_pose(l, 1.0);
  OrbitParams params;
  params.target = b.target;
  params.radius = b.radius;
  params.fov_y = l.fov_y;
  const Camera c = make_orbit_camera(b.view, params), want = camera_at(l, 400, 400);
  EXPECT_LT((c.eye() - want.eye()).norm(), 1e-9);
  EXPECT_LT((c.R - want.R).cwiseAbs().maxCoeff(), 1e-9);
  // No target (a nerfstudio frame): the point `fallback` ahead.
  CameraPose n = l;
  n.target.reset();
  const PoseOrbit d = orbit_of_pose(n, 0.5);
  EXPECT_NEAR(d.radius, 0.5, 1e-12);
  EXPECT_LT((d.target - (eye + 0.5 * (target - eye).normalized())).norm(), 1e-9);
}

TEST(ShotEdit, DocumentUndoesShotEditsWithoutTouchingTheField) {
  Document doc = Document::open("demo", {.demo_splats = 500});
  EXPECT_TRUE(doc.shot().keys.empty());
  const uint64_t field = doc.field_revision(), shot = doc.shot_revision();
  doc.execute(make_set_shot(with_key(doc.shot(), 0.0, pose_at_view(0, 0)), "add key"));
  doc.execute(make_set_shot(with_key(doc.shot(), 2.0, pose_at_view(60, 10)), "add key"));
  EXPECT_EQ(doc.shot().keys.size(), 2u);
  EXPECT_EQ(doc.field_revision(), field);  // the field is not re-evaluated for a shot edit
  EXPECT_EQ(doc.shot_revision(), shot + 2);
  EXPECT_TRUE(doc.dirty());
  EXPECT_EQ(doc.undo_label(), "add key");
  // A drag of a key's time: one undo step.
  doc.execute(make_set_shot(with_key_moved(doc.shot(), 1, 2.5), "move key", true));
  doc.execute(make_set_shot(with_key_moved(doc.shot(), 1, 3.0), "move key", true), true);
  doc.execute(make_set_shot(with_key_moved(doc.shot(), 1, 3.5), "move key", true), true);
  EXPECT_EQ(doc.shot().keys[1].t, 3.5);
  EXPECT_EQ(doc.history_size(), 3u);
  doc.undo();
  EXPECT_EQ(doc.shot().keys[1].t, 2.0);
  doc.undo();
  EXPECT_EQ(doc.shot().keys.size(), 1u);
  doc.redo();
  doc.redo();
  EXPECT_EQ(doc.shot().keys[1].t, 3.5);
  EXPECT_EQ(doc.shot().keys[1].pose.orbit_view->azimuth, deg_to_rad(60.0));
  doc.undo();
  doc.undo();
  doc.undo();
  EXPECT_TRUE(doc.shot().keys.empty());
  EXPECT_FALSE(doc.dirty());
  EXPECT_EQ(doc.field_revision(), field);
  // Layer edits and shot edits share the history.
  CameraPath p = doc.shot();
  p.interpolation = PathInterpolation::kStep;
  doc.execute(make_set_shot(p, "set interpolation"));
  EXPECT_EQ(doc.shot().interpolation, PathInterpolation::kStep);
  doc.undo();
  EXPECT_EQ(doc.shot().interpolation, PathInterpolation::kSmooth);
}

}  // namespace
}  // namespace anamorph::studio
