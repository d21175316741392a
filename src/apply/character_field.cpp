// The field on a moving character (see anamorph/apply/character_field.h, docs/design.md §21).
#include "anamorph/apply/character_field.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <string>

#include "anamorph/anim/skinning.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"

namespace anamorph {

namespace {

constexpr double kSingularDet = 1e-12;

using Affine34d = Eigen::Matrix<double, 3, 4>;
using Map34f = Eigen::Map<const Eigen::Matrix<float, 3, 4, Eigen::RowMajor>>;
using Map33f = Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>;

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

// cof(M) = det(M)·M⁻ᵀ by cross products of the columns (defined for singular M too).
Eigen::Matrix3f cofactor(const Eigen::Matrix3f& m) {
  Eigen::Matrix3f c;
  c.col(0) = m.col(1).cross(m.col(2));
  c.col(1) = m.col(2).cross(m.col(0));
  c.col(2) = m.col(0).cross(m.col(1));
  return c;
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
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        const Affine34d s =
            blend_vertex_transform(bind.skin, static_cast<Eigen::Index>(i), g.authored.skinning);
        Eigen::Map<Eigen::Matrix<float, 3, 4, Eigen::RowMajor>>(fw.data() + 12 * i) = s.cast<float>();
        const Eigen::Matrix3d l = s.leftCols<3>();
        if (!(std::abs(l.determinant()) >= kSingularDet)) continue;  // zero: left alone
        Affine34d inv;
        inv.leftCols<3>() = l.inverse();
        inv.col(3) = -inv.leftCols<3>() * s.col(3);
        Eigen::Map<Eigen::Matrix<float, 3, 4, Eigen::RowMajor>>(iv.data() + 12 * i) = inv.cast<float>();
      }
    });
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
  // D (bind space, corrected by the groups so far) and its Jacobian, row-major 3×3 per vertex.
  std::vector<float> d(in.vertices.data(), in.vertices.data() + 3 * n);
  std::vector<float> jac;
  std::vector<float> posed;  // S_g · D
  const auto& groups = field_.groups();
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const CharacterField::Group& g = groups[gi];
    const FieldView vg = field_.group_view(g, v, now);
    if (g.field.is_identity(vg)) continue;
    const bool first_jac = jac.empty();
    if (normals && first_jac) jac.resize(9 * n);
    const float* src = d.data();
    const float* fw = skinned_ ? forward_[gi].data() : nullptr;
    const float* iv = skinned_ ? inverse_[gi].data() : nullptr;
    if (skinned_) {
      posed.resize(3 * n);
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
          const Map34f s(fw + 12 * i);
          Eigen::Map<Eigen::Vector3f>(posed.data() + 3 * i) =
              s.leftCols<3>() * Eigen::Map<const Eigen::Vector3f>(d.data() + 3 * i) + s.col(3);
        }
      });
      src = posed.data();
    }
    g.field.evaluate_blocks_soa(
        src, n, vg, normals, [&](size_t begin, size_t count, size_t stride, const float* p, const float* jf) {
          for (size_t a = 0; a < count; ++a) {
            const size_t i = begin + a;
            const Eigen::Vector3f f(p[a], p[stride + a], p[2 * stride + a]);
            Eigen::Matrix3f df;
            if (normals)
              for (int e = 0; e < 9; ++e) df(e / 3, e % 3) = jf[static_cast<size_t>(e) * stride + a];
            Eigen::Map<Eigen::Vector3f> di(d.data() + 3 * i);
            Eigen::Map<Eigen::Matrix<float, 3, 3, Eigen::RowMajor>> ji(normals ? jac.data() + 9 * i
                                                                               : nullptr);
            if (skinned_) {
              const Map34f inv(iv + 12 * i);
              if (inv(0, 0) == 0.f && inv(1, 1) == 0.f && inv(2, 2) == 0.f && inv.leftCols<3>().isZero(0.f)) {
                if (normals && first_jac) ji.setIdentity();  // singular S_g: this group leaves it alone
                continue;
              }
              di = inv.leftCols<3>() * f + inv.col(3);
              if (normals) {
                const Map34f s(fw + 12 * i);
                const Eigen::Matrix3f c = inv.leftCols<3>() * df * s.leftCols<3>();
                if (first_jac)
                  ji = c;
                else
                  ji = (c * ji).eval();
              }
            } else {
              di = f;
              if (normals) {
                if (first_jac)
                  ji = df;
                else
                  ji = (df * ji).eval();
              }
            }
          }
        });
  }
  // Skinning at `now` (fused with the normals): x = S(t)·D, n' ∝ cof(A(t)·J)·n.
  const bool skin_now = skinned_ && posed_out;
  std::vector<float> s12;
  if (skin_now) {
    s12.resize(now.skinning.size() * 12);
    for (size_t j = 0; j < now.skinning.size(); ++j)
      Eigen::Map<Eigen::Matrix<float, 3, 4, Eigen::RowMajor>>(s12.data() + 12 * j) =
          now.skinning[j].topRows<3>().cast<float>();
  }
  const bool have_jac = !jac.empty();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      const Eigen::Vector3f di = Eigen::Map<const Eigen::Vector3f>(d.data() + 3 * i);
      Eigen::Matrix3f lin = Eigen::Matrix3f::Identity();
      if (skin_now) {
        Eigen::Matrix<float, 3, 4> m = Eigen::Matrix<float, 3, 4>::Zero();
        for (int k = 0; k < 8; ++k) {
          const float w = in.skin.weights(row, k);
          if (w == 0.f) continue;
          m += w * Map34f(s12.data() + 12 * static_cast<size_t>(in.skin.joints(row, k)));
        }
        out.vertices.row(row) = (m.leftCols<3>() * di + m.col(3)).transpose();
        lin = m.leftCols<3>();
      } else {
        out.vertices.row(row) = di.transpose();
      }
      if (!normals) continue;
      if (!skin_now && !have_jac) {
        out.normals.row(row) = in.normals.row(row);
        continue;
      }
      if (have_jac) lin = lin * Map33f(jac.data() + 9 * i);
      const Eigen::Vector3f nn = cofactor(lin) * in.normals.row(row).transpose();
      const float len = nn.norm();
      out.normals.row(row) = (len > 0.f ? Eigen::Vector3f(nn / len) : nn).transpose();
    }
  });
}

void deform_character_model(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                            const Model& model, Model& out) {
  const CharacterPose pose = pose_character(field.character(), now);
  out.source_path = model.source_path;
  out.character = Character{};  // posed: a still model
  if (model.has_splats())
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
  if (model.has_splats()) deform_splats(field.field(), v, model.splats, out.splats);
  out.meshes.resize(model.meshes.size());
  for (size_t i = 0; i < model.meshes.size(); ++i)
    CharacterMeshDeformer(field, model.meshes[i]).update_bind(v, pose, out.meshes[i]);
  return out;
}

}  // namespace anamorph
