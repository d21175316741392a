// Bones, cages and cuts in the 2D rig: the weights' boundary conditions (bounded, partition of unity,
// exactly 1 on a bone's vertices and a cage's corners, linear along cage edges), the skinned map of a
// rotated bone, 2D forward kinematics, cuts that let two touching parts move independently, handle
// scripts and rig files.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "anamorph/core/error.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/rig_io.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        double* t_out = nullptr) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  if (t_out) *t_out = t;
  return (a + t * ab - p).norm();
}

std::vector<int> vertices_on(const Rig& rig, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  std::vector<int> out;
  for (Eigen::Index v = 0; v < rig.mesh.vertices.rows(); ++v)
    if (segment_distance(rig.mesh.vertices.row(v).transpose(), a, b) < 1e-6)
      out.push_back(static_cast<int>(v));
  return out;
}

Eigen::Matrix2d rot(double deg) {
  const double r = deg * std::numbers::pi / 180.0;
  Eigen::Matrix2d R;
  R << std::cos(r), -std::sin(r), std::sin(r), std::cos(r);
  return R;
}

// The bear with two point handles (head, an ear), a bone down the upper body and a cage on the belly.
Rig mixed_bear() {
  RigShapes shapes;
  RigBone bone;
  bone.from = {200, 150};
  bone.to = {200, 225};
  shapes.bones.push_back(bone);
  RigCage cage;
  cage.corners = {{150, 250}, {250, 250}, {250, 300}, {150, 300}};
  shapes.cages.push_back(cage);
  return build_rig(test::bear_mask(), {}, OrbitParams{}, {{200, 95}, {150, 62}}, {}, shapes);
}

}  // namespace

TEST(RigShapes, PointBoneAndCageWeightsAreBoundedPartitionOfUnityAndExactOnTheirHandles) {
  const Rig rig = mixed_bear();
  ASSERT_EQ(rig.handles.size(), 2u + 1u + 4u);
  ASSERT_EQ(rig.bones.size(), 1u);
  ASSERT_EQ(rig.cages.size(), 1u);
  EXPECT_EQ(rig.bones[0].handle, 2);
  EXPECT_EQ(rig.cages[0].handles, (std::vector<int>{3, 4, 5, 6}));
  const Eigen::MatrixXd& W = rig.weights;
  ASSERT_EQ(W.cols(), 7);
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_LE(W.maxCoeff(), 1.0);
  for (Eigen::Index v = 0; v < W.rows(); ++v) ASSERT_NEAR(W.row(v).sum(), 1.0, 1e-9) << "vertex " << v;
  // The bone: a constrained edge with vertices along it, every one of them at weight exactly 1.
  const std::vector<int> on_bone = vertices_on(rig, rig.bones[0].from, rig.bones[0].to);
  EXPECT_GE(on_bone.size(), 10u);  // 75 px at edges ≤ ~6.8 px
  for (int v : on_bone) {
    EXPECT_EQ(W(v, 2), 1.0) << "bone vertex " << v;
    EXPECT_EQ(W.row(v).sum(), 1.0);
  }
  // The cage: corners exactly 1, edge vertices the linear interpolation of their corners (and 0 for
  // every other handle).
  const RigCage& cage = rig.cages[0];
  for (size_t k = 0; k < 4; ++k)
    EXPECT_EQ(W(rig.handles[static_cast<size_t>(cage.handles[k])].vertex, cage.handles[k]), 1.0);
  size_t edge_vertices = 0;
  for (size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d a = cage.corners[k], b = cage.corners[(k + 1) % 4];
    for (int v : vertices_on(rig, a, b)) {
      double t = 0;
      segment_distance(rig.mesh.vertices.row(v).transpose(), a, b, &t);
      EXPECT_NEAR(W(v, cage.handles[k]), 1.0 - t, 1e-12) << "edge " << k << " vertex " << v;
      EXPECT_NEAR(W(v, cage.handles[(k + 1) % 4]), t, 1e-12) << "edge " << k << " vertex " << v;
      EXPECT_NEAR(W.row(v).sum(), 1.0, 1e-12);
      ++edge_vertices;
    }
  }
  EXPECT_GE(edge_vertices, 40u);
  // The point handles stay exact, and each handle dominates around itself (the bone near its middle,
  // the cage's corner near the corner).
  EXPECT_EQ(W(rig.handles[0].vertex, 0), 1.0);
  EXPECT_EQ(W(rig.handles[1].vertex, 1), 1.0);
  Eigen::Index nearest;
  (rig.mesh.vertices.rowwise() - Eigen::RowVector2d(203, 190)).rowwise().squaredNorm().minCoeff(&nearest);
  EXPECT_GT(W(nearest, 2), 0.6);
}

TEST(RigShapes, RotatedBoneRotatesItsPointsExactlyAboutItsFirstPoint) {
  Rig rig = mixed_bear();
  RigHandle& h = rig.handles[static_cast<size_t>(rig.bones[0].handle)];
  h.rotation = 30.0 * std::numbers::pi / 180.0;
  h.translation = {5, -3};
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  const Eigen::Matrix2d R = rot(30);
  const Eigen::Vector2d a = rig.bones[0].from;
  const std::vector<int> on_bone = vertices_on(rig, a, rig.bones[0].to);
  ASSERT_FALSE(on_bone.empty());
  for (int v : on_bone) {
    const Eigen::Vector2d x = rig.mesh.vertices.row(v).transpose();
    const Eigen::Vector2d want = R * (x - a) + a + Eigen::Vector2d(5, -3);
    EXPECT_LT((X.row(v).transpose() - want).norm(), 1e-9) << "bone vertex " << v;
  }
  // The warp maps points of the bone the same way (the piecewise-affine map through those vertices).
  const RigWarp warp(rig);
  for (double s : {0.1, 0.5, 0.9}) {
    const Eigen::Vector2d q = a + s * (rig.bones[0].to - a);
    EXPECT_LT((warp.map(q, nullptr) - (R * (q - a) + a + Eigen::Vector2d(5, -3))).norm(), 1e-9);
  }
}

TEST(RigShapes, ChildBoneFollowsItsParent) {
  RigShapes shapes;
  RigBone upper, lower;
  upper.from = {200, 150};
  upper.to = {200, 200};
  lower.from = {200, 206};
  lower.to = {200, 270};
  lower.parent = 0;
  shapes.bones = {upper, lower};
  Rig rig = build_rig(test::bear_mask(), {}, OrbitParams{}, {{200, 95}}, {}, shapes);
  ASSERT_EQ(rig.handles.size(), 3u);
  RigHandle& hp = rig.handles[static_cast<size_t>(rig.bones[0].handle)];
  RigHandle& hc = rig.handles[static_cast<size_t>(rig.bones[1].handle)];
  const std::vector<int> child = vertices_on(rig, lower.from, lower.to);
  ASSERT_GE(child.size(), 5u);
  // The parent alone turns: the child's vertices turn with it rigidly about the parent's first point.
  hp.rotation = 20.0 * std::numbers::pi / 180.0;
  hp.translation = {4, 2};
  Eigen::MatrixX2d X = deformed_vertices(rig);
  auto parent_map = [&](const Eigen::Vector2d& x) -> Eigen::Vector2d {
    return rot(20) * (x - upper.from) + upper.from + Eigen::Vector2d(4, 2);
  };
  for (int v : child)
    EXPECT_LT((X.row(v).transpose() - parent_map(rig.mesh.vertices.row(v).transpose())).norm(), 1e-9);
  // With its own turn as well: parent ∘ own, own about the child's first point.
  hc.rotation = -35.0 * std::numbers::pi / 180.0;
  X = deformed_vertices(rig);
  for (int v : child) {
    const Eigen::Vector2d x = rig.mesh.vertices.row(v).transpose();
    const Eigen::Vector2d want = parent_map(rot(-35) * (x - lower.from) + lower.from);
    EXPECT_LT((X.row(v).transpose() - want).norm(), 1e-9);
  }
  // The child's tip lies at parent(own(tip)): its world direction is turned by 20 − 35 degrees.
  const std::vector<HandlePose> poses = handle_poses(rig);
  const Eigen::Vector2d d = poses[2](lower.to) - poses[2](lower.from);
  EXPECT_NEAR(std::atan2(d.y(), d.x()) * 180.0 / std::numbers::pi, 90.0 - 15.0, 1e-9);
  // A parent must be an earlier bone.
  RigShapes bad = shapes;
  bad.bones[0].parent = 1;
  EXPECT_THROW(build_rig(test::bear_mask(), {}, OrbitParams{}, {}, {}, bad), InputError);
}

TEST(RigShapes, CageCornerBendsThePartSmoothly) {
  Rig rig = mixed_bear();
  const RigCage& cage = rig.cages[0];
  rig.handles[static_cast<size_t>(cage.handles[2])].translation = {12, 9};  // the bottom-right corner
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  // The corner moves by its move, the edges' vertices by the interpolation of their corners' moves.
  const int corner = rig.handles[static_cast<size_t>(cage.handles[2])].vertex;
  EXPECT_LT((X.row(corner) - rig.mesh.vertices.row(corner) - Eigen::RowVector2d(12, 9)).norm(), 1e-9);
  for (int v : vertices_on(rig, cage.corners[1], cage.corners[2])) {
    double t = 0;
    segment_distance(rig.mesh.vertices.row(v).transpose(), cage.corners[1], cage.corners[2], &t);
    EXPECT_LT((X.row(v) - rig.mesh.vertices.row(v) - t * Eigen::RowVector2d(12, 9)).norm(), 1e-9);
  }
  // Inside the cage the displacement is in between, and nothing folds.
  Eigen::Index mid;
  (rig.mesh.vertices.rowwise() - Eigen::RowVector2d(220, 285)).rowwise().squaredNorm().minCoeff(&mid);
  const double moved = (X.row(mid) - rig.mesh.vertices.row(mid)).norm();
  EXPECT_GT(moved, 1.0);
  EXPECT_LT(moved, 15.0);
  EXPECT_TRUE(folded_triangles(rig).empty());
}

TEST(RigShapes, HandlesThatTouchOrLieOutsideAreErrors) {
  RigShapes shapes;
  RigBone bone;
  bone.from = {200, 150};
  bone.to = {200, 280};
  shapes.bones.push_back(bone);
  RigCage cage;
  cage.corners = {{150, 250}, {250, 250}, {250, 300}, {150, 300}};
  shapes.cages.push_back(cage);
  // The bone crosses the cage's top edge: the vertex there would be on two handles.
  EXPECT_THROW(build_rig(test::bear_mask(), {}, OrbitParams{}, {}, {}, shapes), InputError);
  RigShapes outside;
  RigBone b2;
  b2.from = {20, 20};  // background
  b2.to = {200, 200};
  outside.bones.push_back(b2);
  try {
    build_rig(test::bear_mask(), {}, OrbitParams{}, {}, {}, outside);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bone 0"), std::string::npos) << e.what();
  }
  RigShapes small;
  RigCage c2;
  c2.corners = {{150, 250}, {250, 250}};
  small.cages.push_back(c2);
  EXPECT_THROW(build_rig(test::bear_mask(), {}, OrbitParams{}, {}, {}, small), InputError);
}

namespace {
// Two discs that touch: centres 130 px apart, radius 70 (they overlap in a lens 52 px high at x = 205).
Image touching_discs() {
  cv::Mat m(400, 400, CV_8U, cv::Scalar(0));
  cv::circle(m, {140, 200}, 70, cv::Scalar(255), cv::FILLED);
  cv::circle(m, {270, 200}, 70, cv::Scalar(255), cv::FILLED);
  return test::to_image(m);
}
}  // namespace

TEST(RigShapes, CutLetsTouchingPartsMoveIndependently) {
  const std::vector<Eigen::Vector2d> handles = {{140, 200}, {270, 200}};
  RigShapes shapes;
  shapes.cuts.push_back({{{205, 150}, {205, 250}}});  // across the neck, beyond the outline at both ends
  Rig cut = build_rig(touching_discs(), {}, OrbitParams{}, handles, {}, shapes);
  Rig whole = build_rig(touching_discs(), {}, OrbitParams{}, handles);
  EXPECT_GT(cut.mesh.vertices.rows(), whole.mesh.vertices.rows() - 50);  // (copies along the cut)
  for (Rig* r : {&cut, &whole}) r->handles[0].translation = {-25, 10};   // pull the left disc away
  const Eigen::MatrixX2d x_cut = deformed_vertices(cut), x_whole = deformed_vertices(whole);
  double right_cut = 0, right_whole = 0, left_cut = 1e9;
  for (Eigen::Index v = 0; v < cut.mesh.vertices.rows(); ++v) {
    const double d = (x_cut.row(v) - cut.mesh.vertices.row(v)).norm();
    if (cut.weights(v, 1) > 0.5 || cut.mesh.vertices(v, 0) > 205.0 + 1e-6) right_cut = std::max(right_cut, d);
    if (cut.mesh.vertices(v, 0) < 205.0 - 1e-6) left_cut = std::min(left_cut, d);
  }
  for (Eigen::Index v = 0; v < whole.mesh.vertices.rows(); ++v)
    if (whole.mesh.vertices(v, 0) > 205.0)
      right_whole = std::max(right_whole, (x_whole.row(v) - whole.mesh.vertices.row(v)).norm());
  EXPECT_LT(right_cut, 1e-9);   // the right disc stays put, the cut's right side included
  EXPECT_GT(left_cut, 26.9);    // the left disc moves as a whole (|(-25, 10)| = 26.93)
  EXPECT_GT(right_whole, 3.0);  // without the cut the left disc drags the right one's near side
  // The vertices on the cut come in pairs, one per side, that part.
  size_t split = 0;
  for (Eigen::Index v = 0; v < cut.mesh.vertices.rows(); ++v) {
    if (std::abs(cut.mesh.vertices(v, 0) - 205.0) > 1e-6) continue;
    for (Eigen::Index u = v + 1; u < cut.mesh.vertices.rows(); ++u)
      if (cut.mesh.vertices.row(u) == cut.mesh.vertices.row(v) && (x_cut.row(u) - x_cut.row(v)).norm() > 20)
        ++split;
  }
  EXPECT_GE(split, 8u);
  // The warp (what the 3D field samples) agrees: points of the right disc map to themselves.
  const RigWarp warp(cut);
  for (const Eigen::Vector2d& q :
       {Eigen::Vector2d(215, 200), Eigen::Vector2d(210, 190), Eigen::Vector2d(300, 230)})
    EXPECT_LT((warp.map(q, nullptr) - q).norm(), 1e-9) << q.transpose();
  EXPECT_LT((warp.map({190, 200}, nullptr) - Eigen::Vector2d(165, 210)).norm(), 1e-6);
}

TEST(RigShapes, RigFilesKeepBonesCagesAndCuts) {
  Rig rig = mixed_bear();
  rig.handles[2].rotation = 0.3;
  rig.cuts.push_back({{{100, 100}, {120, 120}}});  // (stored as given)
  const Rig back = rig_from_json(rig_to_json(rig), "rig");
  ASSERT_EQ(back.bones.size(), 1u);
  EXPECT_EQ(back.bones[0].from, rig.bones[0].from);
  EXPECT_EQ(back.bones[0].to, rig.bones[0].to);
  EXPECT_EQ(back.bones[0].handle, rig.bones[0].handle);
  EXPECT_EQ(back.bones[0].parent, -1);
  ASSERT_EQ(back.cages.size(), 1u);
  EXPECT_EQ(back.cages[0].corners, rig.cages[0].corners);
  EXPECT_EQ(back.cages[0].handles, rig.cages[0].handles);
  ASSERT_EQ(back.cuts.size(), 1u);
  EXPECT_EQ(back.cuts[0].points, rig.cuts[0].points);
  EXPECT_EQ(deformed_vertices(back), deformed_vertices(rig));
  // A file without them (an older one) has none.
  const Rig plain = build_rig(test::ellipse_mask(), {}, OrbitParams{}, {{200, 200}});
  const std::string text = rig_to_json(plain);
  EXPECT_EQ(text.find("\"bones\""), std::string::npos);
  const Rig plain_back = rig_from_json(text, "rig");
  EXPECT_TRUE(plain_back.bones.empty() && plain_back.cages.empty() && plain_back.cuts.empty());
  // A bad bone is a clear error.
  std::string broken = rig_to_json(rig);
  const size_t at = broken.find("\"parent\": -1");
  ASSERT_NE(at, std::string::npos);
  broken.replace(at, 12, "\"parent\": 3");
  EXPECT_THROW(rig_from_json(broken, "rig"), FormatError);
}

TEST(RigShapes, HandleScriptsPlaceAndMoveBonesCagesAndCuts) {
  const HandleScript s = parse_handle_script(R"({"handles": [
      {"at": [200, 95]},
      {"bone": [[200, 150], [200, 200]], "rotate_deg": 10},
      {"bone": [[200, 206], [200, 270]], "parent": 1, "rotate_deg": -20, "translate": [1, 2]},
      {"cage": [[150, 310], [175, 320], [160, 350]], "moves": [[0, 0], [5, 5], [0, 0]]},
      {"cut": [[120, 250], [150, 270]]}]})",
                                             400, 400);
  ASSERT_EQ(s.handles.size(), 1u);
  ASSERT_EQ(s.bones.size(), 2u);
  EXPECT_EQ(s.bones[1].parent, 0);  // the script's bone 0 (entry 1)
  EXPECT_EQ(s.bones[1].translate, Eigen::Vector2d(1, 2));
  ASSERT_EQ(s.cages.size(), 1u);
  EXPECT_EQ(s.cages[0].moves[1], Eigen::Vector2d(5, 5));
  ASSERT_EQ(s.cuts.size(), 1u);
  EXPECT_EQ(s.handle_count(), 1u + 2u + 3u);
  Rig rig = build_rig(test::bear_mask(), {}, OrbitParams{}, {});
  const ScriptResult r = apply_handle_script(rig, s);
  EXPECT_EQ(r.added.size(), 6u);
  EXPECT_TRUE(r.updated.empty());
  ASSERT_EQ(rig.bones.size(), 2u);
  EXPECT_EQ(rig.bones[1].parent, 0);
  EXPECT_NEAR(rig.handles[static_cast<size_t>(rig.bones[1].handle)].rotation, -20 * std::numbers::pi / 180,
              1e-15);
  EXPECT_EQ(rig.cuts.size(), 1u);
  // The same script again only updates (no new mesh).
  const Eigen::MatrixX2d before = rig.mesh.vertices;
  const HandleScript again = parse_handle_script(
      R"({"handles": [{"bone": [[200, 150], [200, 200]], "rotate_deg": 40}, {"cut": [[120, 250], [150, 270]]}]})",
      400, 400);
  const ScriptResult r2 = apply_handle_script(rig, again);
  EXPECT_TRUE(r2.added.empty());
  EXPECT_EQ(r2.updated, std::vector<int>{rig.bones[0].handle});
  EXPECT_EQ(rig.mesh.vertices, before);
  EXPECT_NEAR(rig.handles[static_cast<size_t>(rig.bones[0].handle)].rotation, 40 * std::numbers::pi / 180,
              1e-15);
  // Bad entries.
  for (const char* bad : {
           R"({"handles": [{"bone": [[1, 1]]}]})",
           R"({"handles": [{"bone": [[1, 1], [1.2, 1]]}]})",
           R"({"handles": [{"bone": [[1, 1], [9, 9]], "parent": 0}]})",
           R"({"handles": [{"at": [5, 5]}, {"bone": [[1, 1], [9, 9]], "parent": 0}]})",
           R"({"handles": [{"bone": [[1, 1], [9, 9]], "moves": []}]})",
           R"({"handles": [{"cage": [[1, 1], [9, 9]]}]})",
           R"({"handles": [{"cage": [[1, 1], [9, 9], [1, 9]], "moves": [[0, 0]]}]})",
           R"({"handles": [{"cut": [[1, 1]]}]})",
           R"({"handles": [{"cut": [[1, 1], [500, 1]]}]})",
           R"({"handles": [{"at": [1, 1], "cut": [[1, 1], [5, 1]]}]})",
       })
    EXPECT_THROW(parse_handle_script(bad, 400, 400), FormatError) << bad;
}
