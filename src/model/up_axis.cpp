// Turning models between their file's up axis and Anamorph's Y-up frame (see anamorph/model/up_axis.h).
#include "anamorph/model/up_axis.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/model/sh_rotation.h"

namespace anamorph {

UpAxis parse_up_axis(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (t == "+y" || t == "y") return UpAxis::kPlusY;
  if (t == "-y") return UpAxis::kMinusY;
  if (t == "+z" || t == "z") return UpAxis::kPlusZ;
  throw InputError("up axis must be +y, -y or +z, got '" + text + "'");
}

std::string up_axis_name(UpAxis up) {
  switch (up) {
    case UpAxis::kMinusY:
      return "-y";
    case UpAxis::kPlusZ:
      return "+z";
    default:
      return "+y";
  }
}

Eigen::Matrix3f up_axis_rotation(UpAxis up) {
  Eigen::Matrix3f r = Eigen::Matrix3f::Identity();
  if (up == UpAxis::kMinusY) r.diagonal() << 1.f, -1.f, -1.f;  // half turn about X: (x, y, z) → (x, −y, −z)
  if (up == UpAxis::kPlusZ) r << 1.f, 0.f, 0.f, 0.f, 0.f, 1.f, 0.f, -1.f, 0.f;  // (x, y, z) → (x, z, −y)
  return r;
}

namespace {

// Per-coefficient signs of the SH basis under a rotation that only flips axes (R diagonal ±1):
// Y_k(Rᵀd) = s_k·Y_k(d) for every d (each basis polynomial has one parity per axis).
std::vector<float> sh_signs(const Eigen::Matrix3f& r, int degree) {
  const int n = sh_coeff_count(degree);
  const Eigen::Vector3f d = Eigen::Vector3f(0.31f, 0.52f, 0.79f).normalized();
  std::vector<float> a(n), b(n), s(n);
  eval_sh_basis(degree, d, a.data());
  eval_sh_basis(degree, r.transpose() * d, b.data());
  for (int k = 0; k < n; ++k) s[k] = b[k] / a[k] < 0 ? -1.f : 1.f;
  return s;
}

// A skeleton turned with its (bind-space) mesh: every joint's model transform becomes R·G_j, so the
// roots' rest TRS and their animated translation/rotation (values and cubic tangents, both linear in
// them) are turned, and IB_j becomes IB_j·Rᵀ; S_j = R·G_j·IB_j·Rᵀ poses R·v as R·(posed v).
void rotate_character(Character& c, const Eigen::Matrix3d& r, const Eigen::Quaterniond& qr) {
  Skeleton& sk = c.skeleton;
  Eigen::Matrix4d back = Eigen::Matrix4d::Identity();
  back.topLeftCorner<3, 3>() = r.transpose();
  for (Eigen::Matrix4d& ib : sk.inverse_bind) ib = ib * back;
  for (Joint& j : sk.joints)
    if (j.parent < 0) {
      j.translation = r * j.translation;
      j.rotation = qr * j.rotation;
    }
  for (Clip& clip : c.clips)
    for (ClipChannel& ch : clip.channels) {
      if (ch.joint < 0 || static_cast<size_t>(ch.joint) >= sk.joints.size() ||
          sk.joints[static_cast<size_t>(ch.joint)].parent >= 0 || ch.path == ClipPath::kScale)
        continue;
      const size_t n = static_cast<size_t>(ch.components());
      for (size_t k = 0; k + n <= ch.values.size(); k += n) {
        double* v = ch.values.data() + k;
        if (ch.path == ClipPath::kTranslation) {
          const Eigen::Vector3d t = r * Eigen::Vector3d(v[0], v[1], v[2]);
          v[0] = t.x(), v[1] = t.y(), v[2] = t.z();
        } else {
          const Eigen::Quaterniond q = qr * Eigen::Quaterniond(v[3], v[0], v[1], v[2]);
          v[0] = q.x(), v[1] = q.y(), v[2] = q.z(), v[3] = q.w();
        }
      }
    }
}

// Rotates by r, whose quaternion is qr (given, so that the way back uses exactly its conjugate).
void rotate(Model& m, const Eigen::Matrix3f& r, const Eigen::Quaternionf& qr) {
  const bool flips_only = r.isDiagonal();
  SplatCloud& s = m.splats;
  const Eigen::Index n = s.positions.rows();
  std::vector<float> signs;
  if (flips_only && s.sh_rest.cols() > 0) signs = sh_signs(r, s.sh_degree);
  std::vector<float> tmp(static_cast<size_t>(s.sh_rest.cols()));
  for (Eigen::Index i = 0; i < n; ++i) {
    s.positions.row(i) = (r * s.positions.row(i).transpose()).transpose();
    if (s.rotations.rows() == n) {
      const Eigen::Quaternionf q(s.rotations(i, 0), s.rotations(i, 1), s.rotations(i, 2), s.rotations(i, 3));
      const Eigen::Quaternionf p = qr * q;
      s.rotations.row(i) << p.w(), p.x(), p.y(), p.z();
    }
    if (s.normals.rows() == n) s.normals.row(i) = (r * s.normals.row(i).transpose()).transpose();
    if (s.sh_rest.cols() > 0 && s.sh_rest.rows() == n) {
      float* c = s.sh_rest.data() + i * s.sh_rest.cols();
      if (flips_only) {
        for (Eigen::Index k = 0; k < s.sh_rest.cols(); ++k) c[k] *= signs[static_cast<size_t>(k / 3 + 1)];
      } else {
        rotate_sh_coefficients(r, s.sh_degree, c, tmp.data());
        std::copy(tmp.begin(), tmp.end(), c);
      }
    }
  }
  for (TriMesh& t : m.meshes) {
    for (Eigen::Index i = 0; i < t.vertices.rows(); ++i)
      t.vertices.row(i) = (r * t.vertices.row(i).transpose()).transpose();
    for (Eigen::Index i = 0; i < t.normals.rows(); ++i)
      t.normals.row(i) = (r * t.normals.row(i).transpose()).transpose();
  }
  rotate_character(m.character, r.cast<double>(), qr.cast<double>());
}

}  // namespace

void to_y_up(Model& m, UpAxis up) {
  if (up != UpAxis::kPlusY) rotate(m, up_axis_rotation(up), Eigen::Quaternionf(up_axis_rotation(up)));
}

void from_y_up(Model& m, UpAxis up) {
  if (up != UpAxis::kPlusY)
    rotate(m, up_axis_rotation(up).transpose(), Eigen::Quaternionf(up_axis_rotation(up)).conjugate());
}

}  // namespace anamorph
