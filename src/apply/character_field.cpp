// The field on a moving character (see anamorph/apply/character_field.h, docs/design.md §23).
#include "anamorph/apply/character_field.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "anamorph/anim/skinning.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/model/sh_rotation.h"
#include "anamorph/model/splat_skin.h"
#include "apply/character_lanes.h"
#include "core/simd_lanes.h"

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

namespace {

using detail::kInverseRecord;
using detail::kJointRecord;
using detail::kLanes;
using detail::LaneFrame;
using detail::run_lanes;
using detail::to_records;

}  // namespace

CharacterMeshDeformer::CharacterMeshDeformer(const CharacterField& field, const TriMesh& bind)
    : field_(field), bind_(bind) {
  const Eigen::Index nv = bind.vertices.rows();
  const auto n = static_cast<size_t>(nv);
  const size_t n8 = (n + kLanes - 1) / kLanes * kLanes;
  if (bind.normals.rows() == nv && nv > 0) to_records(bind.normals.data(), n, 3, bind_normals_);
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
  // Each vertex's non-zero influences in their stored order; 8 vertices share as many slots as the most
  // influenced of them needs (the others' extra slots weigh 0 on joint 0).
  influence_start_.assign(n8 / kLanes + 1, 0);
  for (size_t q = 0; q < n8 / kLanes; ++q) {
    uint32_t most = 0;
    for (size_t a = 0; a < kLanes && q * kLanes + a < n; ++a) {
      uint32_t count = 0;
      for (int k = 0; k < 8; ++k)
        count += bind.skin.weights(static_cast<Eigen::Index>(q * kLanes + a), k) != 0.f;
      most = std::max(most, count);
    }
    influence_start_[q + 1] = influence_start_[q] + most;
  }
  influence_w_.assign(kLanes * influence_start_.back(), 0.f);
  influence_j_.assign(kLanes * influence_start_.back(), 0);
  for (size_t i = 0; i < n; ++i) {
    uint32_t s = influence_start_[i / kLanes];
    for (int k = 0; k < 8; ++k) {
      const auto r = static_cast<Eigen::Index>(i);
      if (bind.skin.weights(r, k) == 0.f) continue;
      influence_w_[kLanes * s + i % kLanes] = bind.skin.weights(r, k);
      influence_j_[kLanes * s + i % kLanes] = bind.skin.joints(r, k);
      ++s;
    }
  }
  for (const CharacterField::Group& g : field.groups()) {
    std::vector<float>& fw = forward_.emplace_back(12 * n8, 0.f);
    std::vector<float>& iv = inverse_.emplace_back(kInverseRecord * n8, 0.f);
    std::vector<float>& pb = posed_bind_.emplace_back(3 * n);
    std::atomic<bool> identity{true};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        Affine34d s = blend_vertex_transform(bind.skin, row, g.authored.skinning);
        // The bind pose itself, to far below float precision (a layer authored in the rest pose of a file
        // exported at rest): exactly the identity.
        if ((s - Affine34d::Identity()).cwiseAbs().maxCoeff() <= kIdentityTolerance)
          s = Affine34d::Identity();
        else
          identity.store(false, std::memory_order_relaxed);
        const Eigen::Matrix<float, 3, 4> sf = s.cast<float>();
        const size_t at = (i / kLanes) * kLanes, lane = i % kLanes;
        for (int e = 0; e < 12; ++e) fw[12 * at + kLanes * static_cast<size_t>(e) + lane] = sf(e / 4, e % 4);
        const Eigen::Vector3f p = bind.vertices.row(row).transpose();
        Eigen::Map<Eigen::Vector3f>(pb.data() + 3 * i) = sf.leftCols<3>() * p + sf.col(3);
        float* inv = iv.data() + kInverseRecord * at + lane;
        const Eigen::Matrix3d l = s.leftCols<3>();
        if (!(std::abs(l.determinant()) >= kSingularDet)) {  // left alone
          inv[kLanes * 12] = 1.f;
          continue;
        }
        Affine34d si;
        si.leftCols<3>() = l.inverse();
        si.col(3) = -si.leftCols<3>() * s.col(3);
        for (int e = 0; e < 12; ++e)
          inv[kLanes * static_cast<size_t>(e)] = static_cast<float>(si(e / 4, e % 4));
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
  prepare_mesh_output(in, out, o, posed_out ? SkinCopy::kDrop : SkinCopy::kKeep);
  if (nv == 0) return;
  const auto n = static_cast<size_t>(nv);
  const bool normals = in.normals.rows() == nv;
  const bool skin_now = skinned_ && posed_out;
  LaneFrame base;
  // The joints' skinning matrices at `now`, 16-float records (a few KB; local, so that updates of a mesh
  // with one active group may run concurrently as before).
  std::vector<float> joints16;
  if (skin_now) {
    if (now.skinning.size() != field_.character().skeleton.joints.size())
      throw InputError("character mesh: a pose of " + std::to_string(now.skinning.size()) + " joints for " +
                       std::to_string(field_.character().skeleton.joints.size()));
    joints16.assign(now.skinning.size() * kJointRecord, 0.f);
    for (size_t j = 0; j < now.skinning.size(); ++j)
      for (int e = 0; e < 12; ++e)
        joints16[kJointRecord * j + static_cast<size_t>(e)] =
            static_cast<float>(now.skinning[j](e / 4, e % 4));
    base.joints16 = joints16.data();
    base.influence_start = influence_start_.data();
    base.influence_w = influence_w_.data();
    base.influence_j = influence_j_.data();
  }
  base.bind_normals = normals ? bind_normals_.data() : nullptr;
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
  if (active.empty()) {  // only posed: the bind points through the same kernel in 512-point blocks
    LaneFrame f = base;
    f.out_points = out.vertices.data();
    f.out_normals = normals ? out.normals.data() : nullptr;
    constexpr size_t kBlock = 512;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, (n + kBlock - 1) / kBlock),
                      [&](const tbb::blocked_range<size_t>& r) {
                        alignas(32) float soa[3 * kBlock];
                        for (size_t blk = r.begin(); blk < r.end(); ++blk) {
                          const size_t begin = blk * kBlock, cnt = std::min(kBlock, n - begin);
                          const size_t n8 = (cnt + kLanes - 1) / kLanes * kLanes;
                          for (size_t a = 0; a < n8; ++a)
                            for (size_t c = 0; c < 3; ++c)
                              soa[c * kBlock + a] = a < cnt ? bind_p[3 * (begin + a) + c] : 0.f;
                          run_lanes(f, begin, cnt, kBlock, soa, nullptr);
                        }
                      });
    return;
  }
  // D (rows, what the next group's field reads) and its Jacobian (8-lane records) between groups.
  const size_t n8 = (n + kLanes - 1) / kLanes * kLanes;
  if (active.size() > 1) {
    d_.resize(3 * n);
    if (normals) jac_.resize(9 * n8);
  }
  for (size_t ai = 0; ai < active.size(); ++ai) {
    const size_t gi = active[ai];
    const bool first = ai == 0, last = ai + 1 == active.size();
    // A group at the bind pose itself (S_g = I for every vertex) needs no conjugation.
    const bool conj = skinned_ && identity_[gi] == 0;
    // The points the group's field sees: S_g·D (S_g·p, prepared, for the first).
    const float* src = first ? (conj ? posed_bind_[gi].data() : bind_p) : d_.data();
    if (!first && conj) {
      posed_.resize(3 * n);
      const float* fw = forward_[gi].data();
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
          const size_t at = (i / kLanes) * kLanes, lane = i % kLanes;
          const float* m = fw + 12 * at + lane;  // S_g, element e at m[8·e]
          const float* d = d_.data() + 3 * i;
          float* pz = posed_.data() + 3 * i;
          for (size_t r3 = 0; r3 < 3; ++r3)
            pz[r3] = m[kLanes * (4 * r3)] * d[0] + m[kLanes * (4 * r3 + 1)] * d[1] +
                     m[kLanes * (4 * r3 + 2)] * d[2] + m[kLanes * (4 * r3 + 3)];
        }
      });
      src = posed_.data();
    }
    LaneFrame f = base;
    if (!last) {
      f.joints16 = nullptr;
      f.bind_normals = nullptr;
    }
    f.inverse = conj ? inverse_[gi].data() : nullptr;
    f.forward = conj ? forward_[gi].data() : nullptr;
    f.prev_rows = first ? bind_p : d_.data();
    f.jac_in = first || !normals ? nullptr : jac_.data();
    f.field_jacobians = normals;
    f.last = last;
    f.out_points = out.vertices.data();
    f.out_normals = normals ? out.normals.data() : nullptr;
    f.next_rows = last ? nullptr : d_.data();
    f.jac_out = last || !normals ? nullptr : jac_.data();
    groups[gi].field.evaluate_blocks_soa(src, n, views[ai], normals,
                                         [&](size_t begin, size_t count, size_t stride, const float* p,
                                             const float* jf) { run_lanes(f, begin, count, stride, p, jf); });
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
