// The small character the character-field tests share (test_character_field.cpp, test_character_turn.cpp):
// a three-joint skeleton with a turning, nodding clip and a ball of points skinned to it.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <numbers>
#include <random>
#include <vector>

#include "anamorph/apply/character_field.h"
#include "anamorph/core/camera.h"
#include "anamorph/field/field_view.h"
#include "anamorph/model/model.h"
#include "anamorph/model/skeleton.h"
#include "skin_test_helpers.h"
#include "test_helpers.h"

namespace anamorph::test {

// root (origin) → body (origin) → head (0, 0.4, 0). Clip "turn": the body turns +180° about +y in 2 s
// (90° at t = 1), the head nods 20° about +x by t = 2. Clip "still": nothing moves.
inline Character test_character() {
  Character c;
  c.skeleton.joints = {Joint{.name = "root"}, Joint{.name = "body", .parent = 0},
                       Joint{.name = "head", .parent = 1, .translation = {0, 0.4, 0}}};
  c.skeleton.inverse_bind = {Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity(),
                             translation({0, -0.4, 0})};
  auto yaw = [](double deg) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(deg * std::numbers::pi / 180, Eigen::Vector3d::UnitY()));
    return std::vector<double>{q.x(), q.y(), q.z(), q.w()};
  };
  std::vector<double> turn;
  for (double d : {0.0, 90.0, 180.0}) {
    const auto q = yaw(d);
    turn.insert(turn.end(), q.begin(), q.end());
  }
  const Eigen::Quaterniond nod(Eigen::AngleAxisd(20 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()));
  c.clips.push_back(
      Clip{.name = "turn",
           .channels = {
               ClipChannel{.joint = 1, .path = ClipPath::kRotation, .times = {0.0, 1.0, 2.0}, .values = turn},
               ClipChannel{.joint = 2,
                           .path = ClipPath::kRotation,
                           .times = {0.0, 1.0, 2.0},
                           .values = {0, 0, 0, 1, 0, 0, 0, 1, nod.x(), nod.y(), nod.z(), nod.w()}}}});
  c.clips.push_back(Clip{.name = "still", .channels = {}});
  return c;
}

// Points in a ball of radius 0.5 about (0, 0.25, 0): above y = 0.45 on the head, below 0.25 on the body,
// blended between; random unit normals. Faces are not needed by the field.
inline TriMesh test_mesh(size_t n = 600) {
  TriMesh m;
  const auto pts = random_ball(n, 0.5, 7);
  m.vertices.resize(static_cast<Eigen::Index>(n), 3);
  m.normals.resize(static_cast<Eigen::Index>(n), 3);
  m.skin = empty_skin(static_cast<Eigen::Index>(n));
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    const Eigen::Vector3d p = pts[i] + Eigen::Vector3d(0, 0.25, 0);
    m.vertices.row(r) = p.cast<float>().transpose();
    m.normals.row(r) = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized().cast<float>().transpose();
    const float head = static_cast<float>(std::clamp((p.y() - 0.25) / 0.2, 0.0, 1.0));
    m.skin.joints(r, 0) = 1;
    m.skin.joints(r, 1) = 2;
    m.skin.weights(r, 0) = 1.f - head;
    m.skin.weights(r, 1) = head;
  }
  return m;
}

inline OrbitParams test_camera() {
  return {.target = {0, 0.25, 0}, .radius = 3.0, .width = 300, .height = 300};
}

inline FieldView seen_from(const OrbitView& v) { return FieldView(v, test_camera()); }

inline OrbitView deg(double az, double polar) {
  return {wrap_angle(az * std::numbers::pi / 180), polar * std::numbers::pi / 180};
}

// Vertex i of `out` (CharacterMeshDeformer's float path at view v and pose now) against the double
// reference CharacterField::evaluate_point: its Jacobian against finite differences, the position, and
// the normal as cof(J)·n.
inline void expect_vertex_matches_reference(const CharacterField& cf, const TriMesh& bind, const TriMesh& out,
                                            Eigen::Index i, const FieldView& v, const CharacterPose& now) {
  const Eigen::Vector3d p = bind.vertices.row(i).transpose().cast<double>();
  Eigen::Matrix3d j;
  const Eigen::Vector3d x = cf.evaluate_point(p, bind.skin, i, v, now, &j);
  const Eigen::Matrix3d fd = fd_jacobian(
      [&](const Eigen::Vector3d& q) { return cf.evaluate_point(q, bind.skin, i, v, now, nullptr); }, p, 1e-6);
  EXPECT_LT(rel_err(j, fd), 1e-5) << "vertex " << i;
  EXPECT_LT((out.vertices.row(i).transpose().cast<double>() - x).norm(), 2e-5) << "vertex " << i;
  const Eigen::Matrix3d cof = j.determinant() * j.inverse().transpose();
  const Eigen::Vector3d n = (cof * bind.normals.row(i).transpose().cast<double>()).normalized();
  EXPECT_LT((out.normals.row(i).transpose().cast<double>() - n).norm(), 2e-4) << "vertex " << i;
}

}  // namespace anamorph::test
