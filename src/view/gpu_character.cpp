// A character deformed and skinned on the GPU (see anamorph/view/gpu_character.h).
#include "anamorph/view/gpu_character.h"

#include <string>

#include "anamorph/core/error.h"
#include "anamorph/field/field_gpu_data.h"
#include "anamorph/render/gpu_field.h"

namespace anamorph {

namespace {

constexpr double kIdentityTolerance = 1e-9;  // as CharacterMeshDeformer: S_g = I to far below float

// Joints' skinning matrices as 3×4 row-major floats, 12 per joint.
std::vector<float> rows12(const std::vector<Eigen::Matrix4d>& skinning) {
  std::vector<float> out(12 * skinning.size());
  for (size_t j = 0; j < skinning.size(); ++j)
    for (int e = 0; e < 12; ++e)
      out[12 * j + static_cast<size_t>(e)] = static_cast<float>(skinning[j](e / 4, e % 4));
  return out;
}

}  // namespace

GpuCharacterDeformer::GpuCharacterDeformer(const CharacterField& field, const std::vector<TriMesh>& bind)
    : field_(field), bind_(bind) {
  const auto& groups = field.groups();
  if (groups.size() > static_cast<size_t>(kGpuCharacterMaxGroups))
    throw InputError(
        "GPU field: the character has " + std::to_string(groups.size()) +
        " layer groups (layers with one authoring pose and anchor); the GPU pass takes at most " +
        std::to_string(kGpuCharacterMaxGroups) + " (use --field cpu)");
  if (!field_gpu_supported(field.field()))
    throw InputError(
        "GPU field: the project has a layer whose 2D warp is not a rig warp, or a turn layer in the VDG "
        "blend mode; use the CPU field");
  gpu_ = std::make_unique<GpuField>();
  gpu_->set_field(pack_field_gpu(field.field()));
  for (const CharacterField::Group& g : groups) authored_.push_back(rows12(g.authored.skinning));
  const auto joints = static_cast<int>(field.character().skeleton.joints.size());
  for (const TriMesh& m : bind) {
    const Eigen::Index nv = m.vertices.rows();
    if (m.normals.rows() != 0 && m.normals.rows() != nv)
      throw InputError("mesh '" + m.name + "' has " + std::to_string(m.normals.rows()) + " normals for " +
                       std::to_string(nv) + " vertices");
    const bool skinned = !m.skin.empty();
    std::vector<char>& ident = identity_.emplace_back(groups.size(), 1);
    if (skinned) {
      if (m.skin.joints.rows() != nv || m.skin.weights.rows() != nv)
        throw InputError("mesh '" + m.name + "': skin weights for " + std::to_string(m.skin.joints.rows()) +
                         " vertices, the mesh has " + std::to_string(nv));
      for (Eigen::Index v = 0; v < nv; ++v)
        for (int k = 0; k < 8; ++k)
          if (m.skin.weights(v, k) != 0.f && (m.skin.joints(v, k) < 0 || m.skin.joints(v, k) >= joints))
            throw InputError("mesh '" + m.name + "': vertex " + std::to_string(v) + " has joint index " +
                             std::to_string(m.skin.joints(v, k)) + " out of range (" +
                             std::to_string(joints) + " joints)");
      for (size_t g = 0; g < groups.size(); ++g)
        for (Eigen::Index v = 0; v < nv && ident[g]; ++v)
          if ((blend_vertex_transform(m.skin, v, groups[g].authored.skinning) -
               Eigen::Matrix<double, 3, 4>::Identity())
                  .cwiseAbs()
                  .maxCoeff() > kIdentityTolerance)
            ident[g] = 0;
    }
    ids_.push_back(
        gpu_->add_character_mesh(m.vertices.data(), m.normals.rows() == nv ? m.normals.data() : nullptr,
                                 skinned ? m.skin.joints.data() : nullptr,
                                 skinned ? m.skin.weights.data() : nullptr, static_cast<size_t>(nv)));
  }
}

GpuCharacterDeformer::~GpuCharacterDeformer() = default;

void GpuCharacterDeformer::update(const FieldView& v, const CharacterPose& now, std::vector<TriMesh>& out) {
  const auto& groups = field_.groups();
  const size_t joints = field_.character().skeleton.joints.size();
  if (now.skinning.size() != joints)
    throw InputError("GPU character: a pose of " + std::to_string(now.skinning.size()) + " joints for " +
                     std::to_string(joints));
  // The acting layers of every group at its own view, in stacking order; group g takes [first, second).
  FieldGpuView all;
  std::vector<std::pair<int, int>> ranges;
  for (const CharacterField::Group& g : groups) {
    const int begin = static_cast<int>(all.layers.size());
    const FieldView vg = field_.group_view(g, v, now);
    if (!g.field.is_identity(vg)) {
      const FieldGpuView gv = field_gpu_view(g.field, vg);
      for (size_t k = 0; k < gv.layers.size(); ++k) {
        all.layers.push_back(static_cast<int>(g.first) + gv.layers[k]);
        all.weights.push_back(gv.weights[k]);
        // Two drive angles per acting layer (a turn layer's; zeros for a rig layer or none given).
        const bool angles = gv.turn.size() == 2 * gv.layers.size();
        all.turn.push_back(angles ? gv.turn[2 * k] : 0.f);
        all.turn.push_back(angles ? gv.turn[2 * k + 1] : 0.f);
      }
      all.vdg = gv.vdg;
    }
    ranges.emplace_back(begin, static_cast<int>(all.layers.size()));
  }
  if (all.layers.size() > static_cast<size_t>(kFieldGpuMaxActive))
    throw InputError("GPU field: " + std::to_string(all.layers.size()) +
                     " layers act at this view on the character; the GPU pass takes at most " +
                     std::to_string(kFieldGpuMaxActive) + " (use --field cpu)");
  gpu_->set_view(all);
  const std::vector<float> now12 = rows12(now.skinning);
  std::vector<const float*> authored;
  for (const std::vector<float>& a : authored_) authored.push_back(a.data());
  gpu_->set_character_pose(static_cast<int>(joints), now12.data(), authored);
  out.resize(bind_.size());
  MeshApplyOptions mo;
  mo.copy_static = false;  // faces, UVs, texture: copied when the output's sizes differ (the first frame)
  for (size_t i = 0; i < bind_.size(); ++i) {
    const TriMesh& in = bind_[i];
    prepare_mesh_output(in, out[i], mo, SkinCopy::kDrop);
    const bool normals = in.normals.rows() == in.vertices.rows() && in.vertices.rows() > 0;
    gpu_->deform_character(ids_[i], ranges, identity_[i], out[i].vertices.data(),
                           normals ? out[i].normals.data() : nullptr);
  }
}

}  // namespace anamorph
