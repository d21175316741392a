// Skinned characters as plain data: a joint hierarchy with its inverse bind matrices, the animation
// clips that move it (glTF 2.0 samplers, kept as stored), and per-vertex skin weights. No evaluation
// here: posing and skinning are in anamorph/anim/skinning.h.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <string_view>
#include <vector>

namespace anamorph {

// One joint: its rest pose relative to its parent as translation, rotation, scale (a glTF node's TRS).
struct Joint {
  std::string name;
  int parent = -1;  // index into Skeleton::joints, always smaller than this joint's; −1 = a root
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
};

struct Skeleton {
  std::vector<Joint> joints;                  // parents come before their children
  std::vector<Eigen::Matrix4d> inverse_bind;  // one per joint: model space → joint space at bind time

  int find(std::string_view name) const;  // index of the first joint with that name, −1 if none
  bool empty() const { return joints.empty(); }
};

enum class ClipPath { kTranslation, kRotation, kScale };
enum class ClipInterpolation { kLinear, kStep, kCubicSpline };

// One animated property of one joint. `values` holds 3 (translation, scale) or 4 (rotation, x y z w)
// numbers per key; for kCubicSpline each key holds three such elements: in-tangent, value, out-tangent.
struct ClipChannel {
  int joint = 0;  // index into Skeleton::joints
  ClipPath path = ClipPath::kTranslation;
  ClipInterpolation interpolation = ClipInterpolation::kLinear;
  std::vector<double> times;   // seconds, strictly increasing
  std::vector<double> values;  // #times × (1 or 3) × (3 or 4)

  int components() const { return path == ClipPath::kRotation ? 4 : 3; }
};

struct Clip {
  std::string name;
  std::vector<ClipChannel> channels;
  double duration() const;  // the last key time over all channels (0 for a clip without keys), seconds
};

struct Character {
  Skeleton skeleton;
  std::vector<Clip> clips;

  bool empty() const { return skeleton.empty(); }
  int find_clip(std::string_view name) const;  // index into clips, −1 if none
};

// Per vertex, up to 8 influences (glTF JOINTS_0/1 and WEIGHTS_0/1). 0 rows = the mesh is not skinned.
struct SkinWeights {
  Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor> joints;     // #V × 8, into Skeleton::joints
  Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor> weights;  // #V × 8, ≥ 0, rows sum to 1

  bool empty() const { return joints.rows() == 0; }
};

}  // namespace anamorph
