// The rigged demo bunny (anamorph/model/demo_character.h).
#include "anamorph/model/demo_character.h"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

namespace anamorph {

namespace {

enum JointId { kRoot, kBody, kHead, kEarL, kEarR, kArmL, kArmR, kJoints };

struct Bone {
  Eigen::Vector3d head = Eigen::Vector3d::Zero(), tail = Eigen::Vector3d::Zero();  // segment, model space
};

double segment_distance(const Eigen::Vector3d& p, const Bone& b) {
  const Eigen::Vector3d d = b.tail - b.head;
  const double len2 = d.squaredNorm();
  const double s = len2 > 0 ? std::clamp((p - b.head).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (p - (b.head + s * d)).norm();
}

// The part's vertices with the lowest and highest y (the ends of a long part).
void extremes(const TriMesh& m, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  Eigen::Index a = 0, b = 0;
  m.vertices.col(1).minCoeff(&a);
  m.vertices.col(1).maxCoeff(&b);
  *lo = m.vertices.row(a).transpose().cast<double>();
  *hi = m.vertices.row(b).transpose().cast<double>();
}

Eigen::Vector3d center(const TriMesh& m) {
  return (0.5 * (m.vertices.colwise().minCoeff() + m.vertices.colwise().maxCoeff()))
      .transpose()
      .cast<double>();
}

JointId home_joint(const std::string& part) {
  if (part == "head" || part == "muzzle" || part == "nose" || part == "left_eye" || part == "right_eye")
    return kHead;
  if (part == "left_ear" || part == "left_inner_ear") return kEarL;
  if (part == "right_ear" || part == "right_inner_ear") return kEarR;
  if (part == "left_arm") return kArmL;
  if (part == "right_arm") return kArmR;
  return kBody;  // body, belly, legs, feet, tail
}

std::vector<double> quat(double angle, const Eigen::Vector3d& axis) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, axis.normalized()));
  return {q.x(), q.y(), q.z(), q.w()};
}

constexpr double kDeg = std::numbers::pi / 180.0;

Clip turn_and_wave() {
  Clip clip;
  clip.name = "turn_and_wave";
  // One full turn about +y in 4 s, a key every quarter turn (slerp takes each quarter the short way).
  ClipChannel turn{.joint = kRoot,
                   .path = ClipPath::kRotation,
                   .interpolation = ClipInterpolation::kLinear,
                   .times = {0, 1, 2, 3, 4},
                   .values = {}};
  for (int k = 0; k <= 4; ++k) {
    const auto q = quat(90.0 * k * kDeg, Eigen::Vector3d::UnitY());
    turn.values.insert(turn.values.end(), q.begin(), q.end());
  }
  // The right arm (−x side) rises about the forward axis, waves three times and comes down; zero
  // tangents: each key eased in and out.
  ClipChannel wave{.joint = kArmR,
                   .path = ClipPath::kRotation,
                   .interpolation = ClipInterpolation::kCubicSpline,
                   .times = {0.0, 0.5, 0.9, 1.3, 1.7, 2.1, 2.5, 2.9, 3.4, 4.0},
                   .values = {}};
  const double raise[] = {0, 120, 95, 140, 95, 140, 95, 140, 120, 0};
  for (double a : raise) {
    const auto q = quat(-a * kDeg, Eigen::Vector3d::UnitZ());
    wave.values.insert(wave.values.end(), {0, 0, 0, 0});  // in-tangent
    wave.values.insert(wave.values.end(), q.begin(), q.end());
    wave.values.insert(wave.values.end(), {0, 0, 0, 0});  // out-tangent
  }
  clip.channels = {turn, wave};
  // Ear flicks, the two ears in opposition, sideways about the forward axis.
  for (const auto& [joint, sign] : {std::pair{kEarL, 1.0}, std::pair{kEarR, -1.0}}) {
    ClipChannel ear{.joint = joint,
                    .path = ClipPath::kRotation,
                    .interpolation = ClipInterpolation::kLinear,
                    .times = {0, 1, 2, 3, 4},
                    .values = {}};
    for (double a : {0.0, 15.0, 0.0, -15.0, 0.0}) {
      const auto q = quat(sign * a * kDeg, Eigen::Vector3d::UnitZ());
      ear.values.insert(ear.values.end(), q.begin(), q.end());
    }
    clip.channels.push_back(std::move(ear));
  }
  return clip;
}

}  // namespace

Model make_demo_character(const DemoOptions& options) {
  const std::vector<TriMesh> parts = make_demo_parts(options);
  const auto part = [&](const char* name) -> const TriMesh& {
    for (const TriMesh& p : parts)
      if (p.name == name) return p;
    return parts.front();  // every name below is a part of the demo (tests/model check them)
  };
  // Joints and bones from the parts' geometry.
  std::array<Eigen::Vector3d, kJoints> at;
  std::array<Bone, kJoints> bone;
  double floor = 0.0;
  for (const TriMesh& p : parts) floor = std::min(floor, static_cast<double>(p.vertices.col(1).minCoeff()));
  at[kRoot] = {0, floor, 0};
  const Eigen::Vector3d body = center(part("body")), head = center(part("head"));
  const double head_half =
      0.5 * (part("head").vertices.col(1).maxCoeff() - part("head").vertices.col(1).minCoeff());
  at[kBody] = {0, body.y(), body.z()};
  at[kHead] = {0, head.y() - 0.6 * head_half, head.z()};
  bone[kBody] = {at[kBody], at[kHead]};
  bone[kHead] = {at[kHead], {0, head.y() + head_half, head.z()}};
  for (const auto& [id, name] : {std::pair{kEarL, "left_ear"}, std::pair{kEarR, "right_ear"}}) {
    Eigen::Vector3d lo, hi;
    extremes(part(name), &lo, &hi);
    at[id] = lo + 0.1 * (hi - lo);
    bone[id] = {at[id], hi};
  }
  for (const auto& [id, name] : {std::pair{kArmL, "left_arm"}, std::pair{kArmR, "right_arm"}}) {
    Eigen::Vector3d lo, hi;
    extremes(part(name), &lo, &hi);  // the shoulder is the upper end
    at[id] = hi + 0.15 * (lo - hi);
    bone[id] = {at[id], lo};
  }
  const std::array<int, kJoints> parent = {-1, kRoot, kBody, kHead, kHead, kBody, kBody};
  const std::array<const char*, kJoints> names = {"root", "body", "head", "ear_l", "ear_r", "arm_l", "arm_r"};

  Model model;
  Skeleton& sk = model.character.skeleton;
  for (int j = 0; j < kJoints; ++j) {
    Joint joint;
    joint.name = names[static_cast<size_t>(j)];
    joint.parent = parent[static_cast<size_t>(j)];
    joint.translation =
        joint.parent < 0
            ? at[static_cast<size_t>(j)]
            : Eigen::Vector3d(at[static_cast<size_t>(j)] - at[static_cast<size_t>(joint.parent)]);
    sk.joints.push_back(joint);
    Eigen::Matrix4d ib = Eigen::Matrix4d::Identity();
    ib.topRightCorner<3, 1>() = -at[static_cast<size_t>(j)];
    sk.inverse_bind.push_back(ib);
  }
  model.character.clips.push_back(turn_and_wave());

  // The merged mesh (as make_demo_mesh) with its weights.
  TriMesh mesh = make_demo_mesh(options);
  mesh.name = "bun";
  const Eigen::Index nv = mesh.vertices.rows();
  mesh.skin.joints = Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(nv, 8);
  mesh.skin.weights = Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(nv, 8);
  Eigen::Index v = 0;
  for (const TriMesh& p : parts) {
    const JointId home = home_joint(p.name);
    const int up = parent[static_cast<size_t>(home)];
    for (Eigen::Index i = 0; i < p.vertices.rows(); ++i, ++v) {
      const Eigen::Vector3d x = mesh.vertices.row(v).transpose().cast<double>();
      mesh.skin.joints(v, 0) = home;
      if (up <= kRoot) {  // the body: rigid (the root carries no weights)
        mesh.skin.weights(v, 0) = 1.f;
        continue;
      }
      const double a = std::pow(segment_distance(x, bone[static_cast<size_t>(home)]) + 0.02, -4.0);
      const double b = std::pow(segment_distance(x, bone[static_cast<size_t>(up)]) + 0.02, -4.0);
      // The larger weight first, the smaller as 1 − it: exact in float, so the sum is exactly 1.
      const bool home_first = a >= b;
      const auto big = static_cast<float>(std::max(a, b) / (a + b));
      mesh.skin.joints(v, 0) = home_first ? home : up;
      mesh.skin.joints(v, 1) = home_first ? up : home;
      mesh.skin.weights(v, 0) = big;
      mesh.skin.weights(v, 1) = 1.f - big;
    }
  }
  model.meshes.push_back(std::move(mesh));
  return model;
}

}  // namespace anamorph
