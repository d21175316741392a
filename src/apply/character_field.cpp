// The field on a moving character (see anamorph/apply/character_field.h, docs/design.md §23).
#include "anamorph/apply/character_field.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <cstring>
#include <string>

#include "anamorph/anim/skinning.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/model/sh_rotation.h"
#include "anamorph/model/splat_skin.h"

namespace anamorph {

namespace {

constexpr double kSingularDet = 1e-12;
constexpr double kIdentityTolerance = 1e-9;

using Affine34d = Eigen::Matrix<double, 3, 4>;

int root_joint(const Skeleton& s) {
  for (size_t j = 0; j < s.joints.size(); ++j)
    if (s.joints[j].parent < 0) return static_cast<int>(j);
  return 0;
}

void check_time(const Character& c, const CharacterTime& t, const std::string& what) {
  if (t.clip >= static_cast<int>(c.clips.size()))
    throw InputError(what + ": clip " + std::to_string(t.clip) + " is out of range (the character has " +
                     std::to_string(c.clips.size()) + " clips)");
  if (!t.is_rest() && !std::isfinite(t.time)) throw InputError(what + ": the time is not finite");
}

std::string names_of_clips(const Character& c) {
  std::string s;
  for (const Clip& clip : c.clips) s += (s.empty() ? "" : ", ") + clip.name;
  return s.empty() ? "none" : s;
}

std::string names_of_joints(const Character& c) {
  std::string s;
  for (const Joint& j : c.skeleton.joints) s += (s.empty() ? "" : ", ") + j.name;
  return s.empty() ? "none" : s;
}

// Row-major 3×4 affine maps (12 floats) and 3×3 matrices (9 floats), unrolled for the hot loops.
[[gnu::always_inline]] inline void blend_row(const int* joints, const float* weights, const float* s12,
                                             float* m) {
  for (int e = 0; e < 12; ++e) m[e] = 0.f;
  for (int k = 0; k < 8; ++k) {
    const float w = weights[k];
    if (w == 0.f) continue;
    const float* s = s12 + 12 * static_cast<size_t>(joints[k]);
    for (int e = 0; e < 12; ++e) m[e] += w * s[e];
  }
}

[[gnu::always_inline]] inline void apply_affine(const float* m, float x, float y, float z, float* out) {
  out[0] = m[0] * x + m[1] * y + m[2] * z + m[3];
  out[1] = m[4] * x + m[5] * y + m[6] * z + m[7];
  out[2] = m[8] * x + m[9] * y + m[10] * z + m[11];
}

// c = a·b, a and b 3×3 row-major with row strides sa and sb (4 for the linear part of a 3×4).
[[gnu::always_inline]] inline void mul33(const float* a, int sa, const float* b, int sb, float* c) {
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q)
      c[3 * r + q] = a[sa * r] * b[q] + a[sa * r + 1] * b[sb + q] + a[sa * r + 2] * b[2 * sb + q];
}

// The unit normal cof(M)·n / |cof(M)·n| (M 3×3 row-major, stride sm; cof(M) = det(M)·M⁻ᵀ, its columns
// the cross products of M's columns); the zero vector stays zero.
[[gnu::always_inline]] inline void cofactor_normal(const float* m, int sm, const float* n, float* out) {
  const float a0 = m[0], a1 = m[sm], a2 = m[2 * sm];                                      // column 0
  const float b0 = m[1], b1 = m[sm + 1], b2 = m[2 * sm + 1];                              // column 1
  const float c0 = m[2], c1 = m[sm + 2], c2 = m[2 * sm + 2];                              // column 2
  const float bc0 = b1 * c2 - b2 * c1, bc1 = b2 * c0 - b0 * c2, bc2 = b0 * c1 - b1 * c0;  // b × c
  const float ca0 = c1 * a2 - c2 * a1, ca1 = c2 * a0 - c0 * a2, ca2 = c0 * a1 - c1 * a0;  // c × a
  const float ab0 = a1 * b2 - a2 * b1, ab1 = a2 * b0 - a0 * b2, ab2 = a0 * b1 - a1 * b0;  // a × b
  const float r0 = bc0 * n[0] + ca0 * n[1] + ab0 * n[2];
  const float r1 = bc1 * n[0] + ca1 * n[1] + ab1 * n[2];
  const float r2 = bc2 * n[0] + ca2 * n[1] + ab2 * n[2];
  const float len2 = r0 * r0 + r1 * r1 + r2 * r2;
  const float inv = len2 > 0.f ? 1.f / std::sqrt(len2) : 0.f;
  out[0] = len2 > 0.f ? r0 * inv : r0;
  out[1] = len2 > 0.f ? r1 * inv : r1;
  out[2] = len2 > 0.f ? r2 * inv : r2;
}

}  // namespace

CharacterPose pose_character(const Character& character, const CharacterTime& time) {
  check_time(character, time, "character pose");
  CharacterPose p;
  p.time = time;
  const Clip* clip = time.is_rest() ? nullptr : &character.clips[static_cast<size_t>(time.clip)];
  p.joint_world = pose_joints(character.skeleton, clip, time.is_rest() ? 0.0 : time.time);
  p.skinning = skinning_matrices(character.skeleton, p.joint_world);
  return p;
}

Affine34d blend_vertex_transform(const SkinWeights& skin, Eigen::Index v,
                                 const std::vector<Eigen::Matrix4d>& skinning) {
  Affine34d m = Affine34d::Zero();
  for (int k = 0; k < 8; ++k) {
    const double w = skin.weights(v, k);
    if (w == 0.0) continue;
    const int j = skin.joints(v, k);
    if (j < 0 || j >= static_cast<int>(skinning.size()))
      throw InputError("skin: vertex " + std::to_string(v) + " has joint index " + std::to_string(j) +
                       " out of range (" + std::to_string(skinning.size()) + " joints)");
    m += w * skinning[static_cast<size_t>(j)].topRows<3>();
  }
  return m;
}

int find_clip_or_throw(const Character& c, const std::string& name, const std::string& what) {
  if (name.empty()) return -1;
  if (c.empty()) throw InputError(what + ": the model has no skeleton, so no clips");
  const int i = c.find_clip(name);
  if (i < 0) throw InputError(what + ": no clip '" + name + "' (clips: " + names_of_clips(c) + ")");
  return i;
}

int find_joint_or_throw(const Character& c, const std::string& name, const std::string& what) {
  if (name.empty()) return -1;
  if (c.empty()) throw InputError(what + ": the model has no skeleton, so no joints");
  const int i = c.skeleton.find(name);
  if (i < 0) throw InputError(what + ": no joint '" + name + "' (joints: " + names_of_joints(c) + ")");
  return i;
}

CharacterField::CharacterField(const DeformationField& field, const Character& character,
                               std::vector<LayerBinding> bindings)
    : field_(field), character_(character), bindings_(std::move(bindings)) {
  if (bindings_.size() != field.layer_count())
    throw InputError("character field: " + std::to_string(bindings_.size()) + " bindings for " +
                     std::to_string(field.layer_count()) + " layers");
  if (character_.empty() && field.layer_count() > 0)
    for (const LayerBinding& b : bindings_)
      if (!b.authored.is_rest() || b.anchor >= 0)
        throw InputError(
            "character field: a layer is bound to a clip or a joint, but the model has no skeleton");
  for (size_t k = 0; k < bindings_.size(); ++k) {
    const std::string what = "layer " + std::to_string(k + 1) + " '" + field.layer(k).name + "'";
    check_time(character_, bindings_[k].authored, what);
    if (bindings_[k].anchor >= static_cast<int>(character_.skeleton.joints.size()))
      throw InputError(what + ": anchor joint " + std::to_string(bindings_[k].anchor) + " is out of range");
    if (k == 0 || !(bindings_[k] == bindings_[k - 1])) {
      Group g;
      g.first = k;
      g.binding = bindings_[k];
      g.anchor = anchor_joint(g.binding);
      if (!character_.empty()) g.authored = pose_character(character_, g.binding.authored);
      groups_.push_back(std::move(g));
    }
    ++groups_.back().count;
  }
  if (field.options().mode == BlendMode::kVdg && groups_.size() > 1)
    throw InputError(
        "VDG blend on a character: every layer must be authored at one pose with one anchor (use the "
        "composition blend)");
  for (Group& g : groups_) {
    g.field = DeformationField(field.options());
    g.field.set_vdg_identity_views(field.vdg_identity_views());
    for (size_t k = g.first; k < g.first + g.count; ++k) g.field.add_layer(field.layer(k));
  }
}

int CharacterField::anchor_joint(const LayerBinding& b) const {
  return b.anchor >= 0 ? b.anchor : root_joint(character_.skeleton);
}

FieldView CharacterField::group_view(const Group& g, const FieldView& v, const CharacterPose& now) const {
  if (character_.empty()) return v;
  const auto a = static_cast<size_t>(g.anchor);
  if (now.joint_world.size() != character_.skeleton.joints.size())
    throw InputError("character field: a pose of " + std::to_string(now.joint_world.size()) + " joints for " +
                     std::to_string(character_.skeleton.joints.size()));
  const Eigen::Matrix4d& then = g.authored.joint_world[a];
  const Eigen::Matrix4d& at = now.joint_world[a];
  if (then == at) return v;  // the anchor stands as it stood: the view as given, bit for bit
  // The camera in the anchor's frame now, placed where that frame was at the authoring pose.
  const Eigen::Matrix4d m = then * at.inverse();
  const Eigen::Matrix3d lin = m.topLeftCorner<3, 3>();
  FieldView out(v.view);
  const Eigen::Vector3d d = lin * orbit_direction(v.view);
  if (d.norm() > 0 && d.allFinite()) out.view = orbit_view_of(d);
  if (v.eye) out.eye = lin * *v.eye + m.topRightCorner<3, 1>();
  return out;
}

FieldView CharacterField::layer_view(size_t layer, const FieldView& v, const CharacterPose& now) const {
  if (layer >= bindings_.size()) throw InputError("character field: no layer " + std::to_string(layer));
  for (const Group& g : groups_)
    if (layer >= g.first && layer < g.first + g.count) return group_view(g, v, now);
  return v;
}

std::vector<double> CharacterField::weights(const FieldView& v, const CharacterPose& now) const {
  std::vector<double> w;
  for (const Group& g : groups_) {
    const std::vector<double> gw = g.field.weights(group_view(g, v, now));
    w.insert(w.end(), gw.begin(), gw.end());
  }
  return w;
}

bool CharacterField::is_identity(const FieldView& v, const CharacterPose& now) const {
  for (const Group& g : groups_)
    if (!g.field.is_identity(group_view(g, v, now))) return false;
  return true;
}

Eigen::Vector3d CharacterField::evaluate_point(const Eigen::Vector3d& p, const SkinWeights& skin,
                                               Eigen::Index vertex, const FieldView& v,
                                               const CharacterPose& now, Eigen::Matrix3d* jac) const {
  const bool skinned = !skin.empty();
  Eigen::Vector3d d = p;
  Eigen::Matrix3d j = Eigen::Matrix3d::Identity();
  for (const Group& g : groups_) {
    const FieldView vg = group_view(g, v, now);
    if (g.field.is_identity(vg)) continue;
    Affine34d s = Affine34d::Identity();
    if (skinned) s = blend_vertex_transform(skin, vertex, g.authored.skinning);
    const Eigen::Matrix3d l = s.leftCols<3>();
    if (!(std::abs(l.determinant()) >= kSingularDet)) continue;  // left alone (see the header)
    Eigen::Matrix3d jf;
    const Eigen::Vector3d f = g.field.evaluate_point(l * d + s.col(3), vg, &jf);
    const Eigen::Matrix3d li = l.inverse();
    d = li * (f - s.col(3));
    j = li * jf * l * j;
  }
  if (skinned) {
    const Affine34d s = blend_vertex_transform(skin, vertex, now.skinning);
    d = s.leftCols<3>() * d + s.col(3);
    j = s.leftCols<3>() * j;
  }
  if (jac) *jac = j;
  return d;
}

CharacterMeshDeformer::CharacterMeshDeformer(const CharacterField& field, const TriMesh& bind)
    : field_(field), bind_(bind) {
  const Eigen::Index nv = bind.vertices.rows();
  skinned_ = !bind.skin.empty();
  if (!skinned_) return;
  if (bind.skin.joints.rows() != nv || bind.skin.weights.rows() != nv)
    throw InputError("mesh '" + bind.name + "': skin weights for " + std::to_string(bind.skin.joints.rows()) +
                     " vertices, the mesh has " + std::to_string(nv));
  const auto joints = static_cast<int>(field.character().skeleton.joints.size());
  for (Eigen::Index v = 0; v < nv; ++v)
    for (int k = 0; k < 8; ++k)
      if (bind.skin.weights(v, k) != 0.f && (bind.skin.joints(v, k) < 0 || bind.skin.joints(v, k) >= joints))
        throw InputError("mesh '" + bind.name + "': vertex " + std::to_string(v) + " has joint index " +
                         std::to_string(bind.skin.joints(v, k)) + " out of range (" + std::to_string(joints) +
                         " joints)");
  const auto n = static_cast<size_t>(nv);
  for (const CharacterField::Group& g : field.groups()) {
    std::vector<float>& fw = forward_.emplace_back(12 * n);
    std::vector<float>& iv = inverse_.emplace_back(12 * n, 0.f);
    std::vector<float>& pb = posed_bind_.emplace_back(3 * n);
    std::atomic<bool> identity{true};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        Affine34d s = blend_vertex_transform(bind.skin, static_cast<Eigen::Index>(i), g.authored.skinning);
        // The bind pose itself, to far below float precision (a layer authored in the rest pose of a file
        // exported at rest): exactly the identity.
        if ((s - Affine34d::Identity()).cwiseAbs().maxCoeff() <= kIdentityTolerance)
          s = Affine34d::Identity();
        else
          identity.store(false, std::memory_order_relaxed);
        Eigen::Map<Eigen::Matrix<float, 3, 4, Eigen::RowMajor>>(fw.data() + 12 * i) = s.cast<float>();
        apply_affine(fw.data() + 12 * i, bind.vertices(static_cast<Eigen::Index>(i), 0),
                     bind.vertices(static_cast<Eigen::Index>(i), 1),
                     bind.vertices(static_cast<Eigen::Index>(i), 2), pb.data() + 3 * i);
        const Eigen::Matrix3d l = s.leftCols<3>();
        if (!(std::abs(l.determinant()) >= kSingularDet)) continue;  // zero: left alone
        Affine34d inv;
        inv.leftCols<3>() = l.inverse();
        inv.col(3) = -inv.leftCols<3>() * s.col(3);
        Eigen::Map<Eigen::Matrix<float, 3, 4, Eigen::RowMajor>>(iv.data() + 12 * i) = inv.cast<float>();
      }
    });
    identity_.push_back(identity.load() ? 1 : 0);
  }
}

void CharacterMeshDeformer::update(const FieldView& v, const CharacterPose& now, TriMesh& out,
                                   const MeshApplyOptions& o) const {
  run(v, now, out, o, true);
}

void CharacterMeshDeformer::update_bind(const FieldView& v, const CharacterPose& now, TriMesh& out,
                                        const MeshApplyOptions& o) const {
  run(v, now, out, o, false);
}

void CharacterMeshDeformer::run(const FieldView& v, const CharacterPose& now, TriMesh& out,
                                const MeshApplyOptions& o, bool posed_out) const {
  const TriMesh& in = bind_;
  const auto nv = in.vertices.rows();
  if (in.normals.rows() != 0 && in.normals.rows() != nv)
    throw InputError("mesh '" + in.name + "' has " + std::to_string(in.normals.rows()) + " normals for " +
                     std::to_string(nv) + " vertices");
  if (&in == &out) throw InputError("character mesh: output must be a different TriMesh than the input");
  const bool resized = out.vertices.rows() != nv || out.normals.rows() != in.normals.rows();
  if (resized || o.copy_static) {
    out.name = in.name;
    out.faces = in.faces;
    out.uvs = in.uvs;
    out.colors = in.colors;
    out.base_color_texture = in.base_color_texture;
    out.base_color_path = in.base_color_path;
    out.base_color_factor = in.base_color_factor;
    out.skin = posed_out ? SkinWeights{} : in.skin;
  }
  out.vertices.resize(nv, 3);
  out.normals.resize(in.normals.rows(), 3);
  if (nv == 0) return;
  const auto n = static_cast<size_t>(nv);
  const bool normals = in.normals.rows() == nv;
  const bool skin_now = skinned_ && posed_out;
  // The joints' skinning matrices at `now`, 3×4 row-major floats.
  std::vector<float> s12;
  if (skin_now) {
    if (now.skinning.size() != field_.character().skeleton.joints.size())
      throw InputError("character mesh: a pose of " + std::to_string(now.skinning.size()) + " joints for " +
                       std::to_string(field_.character().skeleton.joints.size()));
    s12.resize(now.skinning.size() * 12);
    for (size_t j = 0; j < now.skinning.size(); ++j)
      for (int e = 0; e < 12; ++e)
        s12[12 * j + static_cast<size_t>(e)] = static_cast<float>(now.skinning[j](e / 4, e % 4));
  }
  const int* joints = skinned_ ? in.skin.joints.data() : nullptr;
  const float* weights = skinned_ ? in.skin.weights.data() : nullptr;
  float* xo = out.vertices.data();
  float* no = normals ? out.normals.data() : nullptr;
  const float* bind_n = normals ? in.normals.data() : nullptr;
  // Vertex i's output from its corrected bind position (x, y, z) and the Jacobian j9 of the field part
  // (row-major, null = I): skinned at `now` (x = S(t)·D, n ∝ cof(A(t)·J)·n) or kept in bind space.
  auto finish = [&](size_t i, float x, float y, float z, const float* j9) {
    if (skin_now) {
      float m[12];
      blend_row(joints + 8 * i, weights + 8 * i, s12.data(), m);
      apply_affine(m, x, y, z, xo + 3 * i);
      if (!normals) return;
      if (j9) {
        float aj[9];
        mul33(m, 4, j9, 3, aj);
        cofactor_normal(aj, 3, bind_n + 3 * i, no + 3 * i);
      } else {
        cofactor_normal(m, 4, bind_n + 3 * i, no + 3 * i);
      }
    } else {
      xo[3 * i] = x;
      xo[3 * i + 1] = y;
      xo[3 * i + 2] = z;
      if (!normals) return;
      if (j9) {
        cofactor_normal(j9, 3, bind_n + 3 * i, no + 3 * i);
      } else {
        for (int c = 0; c < 3; ++c)
          no[3 * i + static_cast<size_t>(c)] = bind_n[3 * i + static_cast<size_t>(c)];
      }
    }
  };
  const auto& groups = field_.groups();
  std::vector<size_t> active;
  std::vector<FieldView> views;
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    FieldView vg = field_.group_view(groups[gi], v, now);
    if (groups[gi].field.is_identity(vg)) continue;
    active.push_back(gi);
    views.push_back(vg);
  }
  const float* bind_p = in.vertices.data();
  if (active.empty()) {  // only posed
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i)
        finish(i, bind_p[3 * i], bind_p[3 * i + 1], bind_p[3 * i + 2], nullptr);
    });
    return;
  }
  // D and its Jacobian between groups (only with several active groups).
  if (active.size() > 1) {
    d_.resize(3 * n);
    if (normals) jac_.resize(9 * n);
  }
  for (size_t ai = 0; ai < active.size(); ++ai) {
    const size_t gi = active[ai];
    const bool first = ai == 0, last = ai + 1 == active.size();
    // A group at the bind pose itself (S_g = I for every vertex) needs no conjugation.
    const bool conj = skinned_ && identity_[gi] == 0;
    const float* fw = conj ? forward_[gi].data() : nullptr;
    const float* iv = conj ? inverse_[gi].data() : nullptr;
    // The points the group's field sees: S_g·D (S_g·p, prepared, for the first).
    const float* src = first ? (conj ? posed_bind_[gi].data() : bind_p) : d_.data();
    if (!first && conj) {
      posed_.resize(3 * n);
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i)
          apply_affine(fw + 12 * i, d_[3 * i], d_[3 * i + 1], d_[3 * i + 2], posed_.data() + 3 * i);
      });
      src = posed_.data();
    }
    groups[gi].field.evaluate_blocks_soa(
        src, n, views[ai], normals,
        [&](size_t begin, size_t count, size_t stride, const float* p, const float* jf) {
          for (size_t a = 0; a < count; ++a) {
            const size_t i = begin + a;
            float dv[3] = {p[a], p[stride + a], p[2 * stride + a]};
            float j9[9];
            const float* jold = first ? nullptr : jac_.data() + 9 * i;
            bool left_alone = false;
            if (conj) {
              const float* inv = iv + 12 * i;
              left_alone = inv[0] == 0.f && inv[1] == 0.f && inv[2] == 0.f && inv[4] == 0.f &&
                           inv[5] == 0.f && inv[6] == 0.f && inv[8] == 0.f && inv[9] == 0.f && inv[10] == 0.f;
              if (left_alone) {  // singular S_g: this group leaves the vertex alone
                const float* prev = first ? bind_p : d_.data();
                for (int c = 0; c < 3; ++c) dv[c] = prev[3 * i + static_cast<size_t>(c)];
              } else {
                const float f[3] = {dv[0], dv[1], dv[2]};
                apply_affine(inv, f[0], f[1], f[2], dv);
              }
              if (normals && !left_alone) {  // J ← L⁻¹·J_f·L·J
                float df[9], t[9];
                for (int e = 0; e < 9; ++e) df[e] = jf[static_cast<size_t>(e) * stride + a];
                mul33(df, 3, fw + 12 * i, 4, t);  // J_f·L
                mul33(inv, 4, t, 3, j9);          // L⁻¹·J_f·L
                if (jold) {
                  mul33(j9, 3, jold, 3, t);
                  for (int e = 0; e < 9; ++e) j9[e] = t[e];
                }
              } else if (normals) {
                for (int e = 0; e < 9; ++e) j9[e] = jold ? jold[e] : (e % 4 == 0 ? 1.f : 0.f);
              }
            } else if (normals) {
              float df[9];
              for (int e = 0; e < 9; ++e) df[e] = jf[static_cast<size_t>(e) * stride + a];
              if (jold)
                mul33(df, 3, jold, 3, j9);
              else
                for (int e = 0; e < 9; ++e) j9[e] = df[e];
            }
            if (last) {
              finish(i, dv[0], dv[1], dv[2], normals ? j9 : nullptr);
            } else {
              for (int c = 0; c < 3; ++c) d_[3 * i + static_cast<size_t>(c)] = dv[c];
              if (normals)
                for (int e = 0; e < 9; ++e) jac_[9 * i + static_cast<size_t>(e)] = j9[e];
            }
          }
        });
  }
}

void deform_character_splats(const CharacterField& field, const FieldView& v, const CharacterPose& now,
                             const SplatCloud& in, const SkinWeights& skin, SplatCloud& out, bool posed) {
  const auto n = static_cast<Eigen::Index>(in.size());
  if (skin.joints.rows() != n || skin.weights.rows() != n)
    throw InputError("bound splats: skin weights for " + std::to_string(skin.joints.rows()) +
                     " splats, the cloud has " + std::to_string(n));
  const auto joints = static_cast<int>(field.character().skeleton.joints.size());
  for (Eigen::Index i = 0; i < n; ++i)
    for (int k = 0; k < 8; ++k)
      if (skin.weights(i, k) != 0.f && (skin.joints(i, k) < 0 || skin.joints(i, k) >= joints))
        throw InputError("bound splats: splat " + std::to_string(i) + " has joint index " +
                         std::to_string(skin.joints(i, k)) + " out of range (" + std::to_string(joints) +
                         " joints)");
  if (posed && now.skinning.size() != static_cast<size_t>(joints))
    throw InputError("bound splats: a pose of " + std::to_string(now.skinning.size()) + " joints for " +
                     std::to_string(joints));
  if (&in == &out) throw InputError("bound splats: output must be a different SplatCloud than the input");
  out = in;  // static attributes, extras; positions, scales, rotations, SH and normals replaced below
  std::vector<const CharacterField::Group*> active;
  std::vector<FieldView> views;
  for (const CharacterField::Group& g : field.groups()) {
    FieldView vg = field.group_view(g, v, now);
    if (g.field.is_identity(vg)) continue;
    active.push_back(&g);
    views.push_back(vg);
  }
  const Eigen::Index ksh = in.sh_rest.cols();
  const bool normals = in.normals.rows() == n;
  tbb::parallel_for(
      tbb::blocked_range<Eigen::Index>(0, n, 1024), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i < r.end(); ++i) {
          const Eigen::Vector3d p = in.positions.row(i).transpose().cast<double>();
          Eigen::Vector3d d = p;
          Eigen::Matrix3d j = Eigen::Matrix3d::Identity();
          for (size_t a = 0; a < active.size(); ++a) {
            const Affine34d s = blend_vertex_transform(skin, i, active[a]->authored.skinning);
            const Eigen::Matrix3d l = s.leftCols<3>();
            if (!(std::abs(l.determinant()) >= kSingularDet)) continue;  // left alone, as a mesh vertex
            Eigen::Matrix3d jf;
            const Eigen::Vector3d f = active[a]->field.evaluate_point(l * d + s.col(3), views[a], &jf);
            const Eigen::Matrix3d li = l.inverse();
            d = li * (f - s.col(3));
            j = li * jf * l * j;
          }
          if (posed) {
            const Affine34d s = blend_vertex_transform(skin, i, now.skinning);
            d = s.leftCols<3>() * d + s.col(3);
            j = s.leftCols<3>() * j;
          }
          // The identity map (the bind pose, no layer acting): every stored value kept (out = in already).
          if ((j - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= kIdentityTolerance &&
              (d - p).cwiseAbs().maxCoeff() <= kIdentityTolerance * (1.0 + p.cwiseAbs().maxCoeff()))
            continue;
          out.positions.row(i) = d.cast<float>().transpose();
          const Eigen::Matrix3d rot =
              in.unit_rotation(static_cast<size_t>(i)).toRotationMatrix().cast<double>();
          const Eigen::Vector3d sc = in.log_scales.row(i).transpose().cast<double>().array().exp();
          const Eigen::Matrix3d m = j * rot * sc.asDiagonal();  // Σ' = J Σ Jᵀ = m mᵀ
          Eigen::Vector3f ls;
          Eigen::Vector4f q;
          covariance_to_log_scale_rotation(m * m.transpose(), 1e-12, ls, q);
          out.log_scales.row(i) = ls.transpose();
          out.rotations.row(i) = q.transpose();
          if (ksh > 0) {
            const Eigen::Matrix3f qr = polar_rotation(j).cast<float>();
            if ((qr - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() > 1e-7f)
              rotate_sh_coefficients(qr, in.sh_degree, in.sh_rest.data() + i * ksh,
                                     out.sh_rest.data() + i * ksh);
          }
          if (normals) {
            const Eigen::Vector3d nin = in.normals.row(i).transpose().cast<double>();
            if (nin.squaredNorm() == 0) continue;
            Eigen::Matrix3d cof;
            cof.col(0) = j.col(1).cross(j.col(2));
            cof.col(1) = j.col(2).cross(j.col(0));
            cof.col(2) = j.col(0).cross(j.col(1));
            const Eigen::Vector3d nn = cof * nin;
            const double len = nn.norm();
            out.normals.row(i) = (len > 0 ? (nn / len).eval() : nn).cast<float>().transpose();
          }
        }
      });
  if (posed) set_splat_skin_weights(out, SkinWeights{});  // a still cloud: the weights no longer apply
}

void deform_character_model(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                            const Model& model, Model& out) {
  const CharacterPose pose = pose_character(field.character(), now);
  out.source_path = model.source_path;
  out.character = Character{};  // posed: a still model
  if (model.has_splats() && has_splat_skin(model.splats))
    deform_character_splats(field, v, pose, model.splats, splat_skin_weights(model.splats), out.splats, true);
  else if (model.has_splats())
    deform_splats(field.field(), v, model.splats, out.splats);
  else
    out.splats = SplatCloud{};
  out.meshes.resize(model.meshes.size());
  for (size_t i = 0; i < model.meshes.size(); ++i)
    CharacterMeshDeformer(field, model.meshes[i]).update(v, pose, out.meshes[i]);
}

Model deform_character_model(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                             const Model& model) {
  Model out;
  deform_character_model(field, v, now, model, out);
  return out;
}

Model deform_character_bind(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                            const Model& model) {
  const CharacterPose pose = pose_character(field.character(), now);
  Model out;
  out.source_path = model.source_path;
  out.character = model.character;
  if (model.has_splats() && has_splat_skin(model.splats))
    deform_character_splats(field, v, pose, model.splats, splat_skin_weights(model.splats), out.splats,
                            false);
  else if (model.has_splats())
    deform_splats(field.field(), v, model.splats, out.splats);
  out.meshes.resize(model.meshes.size());
  for (size_t i = 0; i < model.meshes.size(); ++i)
    CharacterMeshDeformer(field, model.meshes[i]).update_bind(v, pose, out.meshes[i]);
  return out;
}

}  // namespace anamorph
