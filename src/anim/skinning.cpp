// Linear blend skinning: glTF samplers, joint poses, skinning matrices, per-vertex blends.
#include "anamorph/anim/skinning.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

Eigen::Vector4d element(const ClipChannel& c, size_t key, int which) {
  // which: 0 in-tangent, 1 value, 2 out-tangent (cubic); plain samplers store the value only.
  const int n = c.components();
  const size_t stride = c.interpolation == ClipInterpolation::kCubicSpline ? 3 : 1;
  const size_t slot = stride == 3 ? static_cast<size_t>(which) : 0;
  const size_t at = (key * stride + slot) * static_cast<size_t>(n);
  Eigen::Vector4d v = Eigen::Vector4d::Zero();
  for (int k = 0; k < n; ++k) v[k] = c.values[at + static_cast<size_t>(k)];
  return v;
}

Eigen::Vector4d normalised(const Eigen::Vector4d& q) {
  const double len = q.norm();
  return len > 0.0 ? Eigen::Vector4d(q / len) : Eigen::Vector4d(0, 0, 0, 1);
}

// glTF 2.0 Appendix: slerp along the shorter arc, linear (renormalised) when nearly parallel.
Eigen::Vector4d slerp(const Eigen::Vector4d& a, Eigen::Vector4d b, double s) {
  double d = a.dot(b);
  if (d < 0.0) {
    b = -b;
    d = -d;
  }
  if (d > 0.9995) return normalised((1.0 - s) * a + s * b);
  const double theta0 = std::acos(std::min(d, 1.0));
  const double theta = theta0 * s;
  const double sin_theta = std::sin(theta), sin_theta0 = std::sin(theta0);
  const double sa = std::cos(theta) - d * sin_theta / sin_theta0;
  const double sb = sin_theta / sin_theta0;
  return normalised(sa * a + sb * b);
}

Eigen::Matrix4d trs(const Eigen::Vector3d& t, const Eigen::Quaterniond& r, const Eigen::Vector3d& s) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r.normalized().toRotationMatrix() * s.asDiagonal();
  m.topRightCorner<3, 1>() = t;
  return m;
}

}  // namespace

Eigen::Vector4d sample_channel(const ClipChannel& c, double t) {
  const size_t keys = c.times.size();
  const bool rotation = c.path == ClipPath::kRotation;
  if (keys == 0) return rotation ? Eigen::Vector4d(0, 0, 0, 1) : Eigen::Vector4d::Zero();
  const auto finish = [&](const Eigen::Vector4d& v) { return rotation ? normalised(v) : v; };
  if (keys == 1 || !(t > c.times.front())) return finish(element(c, 0, 1));
  if (t >= c.times.back()) return finish(element(c, keys - 1, 1));
  // The key interval [k, k+1] holding t.
  const size_t k1 =
      static_cast<size_t>(std::upper_bound(c.times.begin(), c.times.end(), t) - c.times.begin());
  const size_t k0 = k1 - 1;
  const double t0 = c.times[k0], t1 = c.times[k1];
  const double td = t1 - t0;
  const double s = (t - t0) / td;
  switch (c.interpolation) {
    case ClipInterpolation::kStep:
      return finish(element(c, k0, 1));
    case ClipInterpolation::kLinear: {
      const Eigen::Vector4d a = element(c, k0, 1), b = element(c, k1, 1);
      return rotation ? slerp(a, b, s) : Eigen::Vector4d((1.0 - s) * a + s * b);
    }
    case ClipInterpolation::kCubicSpline: {
      const double s2 = s * s, s3 = s2 * s;
      const Eigen::Vector4d v0 = element(c, k0, 1), b0 = element(c, k0, 2);
      const Eigen::Vector4d v1 = element(c, k1, 1), a1 = element(c, k1, 0);
      const Eigen::Vector4d p = (2 * s3 - 3 * s2 + 1) * v0 + td * (s3 - 2 * s2 + s) * b0 +
                                (-2 * s3 + 3 * s2) * v1 + td * (s3 - s2) * a1;
      return finish(p);
    }
  }
  return finish(element(c, k0, 1));
}

std::vector<Eigen::Matrix4d> pose_joints(const Skeleton& skeleton, const Clip* clip, double t) {
  const size_t n = skeleton.joints.size();
  std::vector<Eigen::Vector3d> tr(n), sc(n);
  std::vector<Eigen::Quaterniond> rot(n);
  for (size_t j = 0; j < n; ++j) {
    tr[j] = skeleton.joints[j].translation;
    rot[j] = skeleton.joints[j].rotation;
    sc[j] = skeleton.joints[j].scale;
  }
  if (clip != nullptr) {
    const double time = std::clamp(t, 0.0, clip->duration());
    for (const auto& c : clip->channels) {
      if (c.joint < 0 || static_cast<size_t>(c.joint) >= n)
        throw InputError("clip '" + clip->name + "': channel joint " + std::to_string(c.joint) +
                         " is out of range (" + std::to_string(n) + " joints)");
      const Eigen::Vector4d v = sample_channel(c, time);
      const auto j = static_cast<size_t>(c.joint);
      switch (c.path) {
        case ClipPath::kTranslation:
          tr[j] = v.head<3>();
          break;
        case ClipPath::kScale:
          sc[j] = v.head<3>();
          break;
        case ClipPath::kRotation:
          rot[j] = Eigen::Quaterniond(v[3], v[0], v[1], v[2]);
          break;
      }
    }
  }
  std::vector<Eigen::Matrix4d> world(n);
  for (size_t j = 0; j < n; ++j) {
    const Eigen::Matrix4d local = trs(tr[j], rot[j], sc[j]);
    const int p = skeleton.joints[j].parent;
    if (p >= static_cast<int>(j))
      throw InputError("joint '" + skeleton.joints[j].name + "': parent " + std::to_string(p) +
                       " does not come before it");
    world[j] = p < 0 ? local : Eigen::Matrix4d(world[static_cast<size_t>(p)] * local);
  }
  return world;
}

std::vector<Eigen::Matrix4d> skinning_matrices(const Skeleton& skeleton,
                                               const std::vector<Eigen::Matrix4d>& joint_world) {
  std::vector<Eigen::Matrix4d> s(joint_world.size());
  for (size_t j = 0; j < joint_world.size(); ++j)
    s[j] = j < skeleton.inverse_bind.size() ? Eigen::Matrix4d(joint_world[j] * skeleton.inverse_bind[j])
                                            : joint_world[j];
  return s;
}

void blend_transforms(const SkinWeights& skin, const std::vector<Eigen::Matrix4d>& skinning,
                      std::vector<float>& out12) {
  const Eigen::Index nv = skin.joints.rows();
  const auto nj = static_cast<int>(skinning.size());
  // The 3×4 rows of every S_j in float, row-major, once.
  std::vector<float> s12(skinning.size() * 12);
  for (size_t j = 0; j < skinning.size(); ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        s12[j * 12 + static_cast<size_t>(r * 4 + c)] = static_cast<float>(skinning[j](r, c));
  out12.assign(static_cast<size_t>(nv) * 12, 0.f);
  for (Eigen::Index v = 0; v < nv; ++v) {
    float* m = out12.data() + static_cast<size_t>(v) * 12;
    for (int k = 0; k < 8; ++k) {
      const float w = skin.weights(v, k);
      if (w == 0.f) continue;
      const int j = skin.joints(v, k);
      if (j < 0 || j >= nj)
        throw InputError("skin: vertex " + std::to_string(v) + " has joint index " + std::to_string(j) +
                         " out of range (" + std::to_string(nj) + " joints)");
      const float* s = s12.data() + static_cast<size_t>(j) * 12;
      for (int e = 0; e < 12; ++e) m[e] += w * s[e];
    }
  }
}

TriMesh pose_mesh(const TriMesh& bind, const Character& character, const Clip* clip, double t) {
  if (bind.skin.empty()) return bind;
  if (bind.skin.joints.rows() != bind.vertices.rows())
    throw InputError("mesh '" + bind.name + "': skin has " + std::to_string(bind.skin.joints.rows()) +
                     " rows for " + std::to_string(bind.vertices.rows()) + " vertices");
  const auto world = pose_joints(character.skeleton, clip, t);
  std::vector<float> m12;
  blend_transforms(bind.skin, skinning_matrices(character.skeleton, world), m12);
  TriMesh out = bind;
  const bool has_normals = bind.normals.rows() == bind.vertices.rows();
  for (Eigen::Index v = 0; v < bind.vertices.rows(); ++v) {
    const Eigen::Map<const Eigen::Matrix<float, 3, 4, Eigen::RowMajor>> m(m12.data() +
                                                                          static_cast<size_t>(v) * 12);
    const Eigen::Vector3f p = bind.vertices.row(v).transpose();
    out.vertices.row(v) = (m.leftCols<3>() * p + m.col(3)).transpose();
    if (has_normals) {
      // cof(A) = det(A)·A⁻ᵀ, by cross products of A's columns: defined for singular A too.
      const Eigen::Matrix3f a = m.leftCols<3>();
      Eigen::Matrix3f cof;
      cof.col(0) = a.col(1).cross(a.col(2));
      cof.col(1) = a.col(2).cross(a.col(0));
      cof.col(2) = a.col(0).cross(a.col(1));
      const Eigen::Vector3f n = cof * bind.normals.row(v).transpose();
      const float len = n.norm();
      const Eigen::Vector3f unit = len > 0.f ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
      out.normals.row(v) = unit.transpose();
    }
  }
  return out;
}

}  // namespace anamorph
