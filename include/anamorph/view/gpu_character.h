// A skinned character's meshes deformed by the field and skinned on the GPU in one pass: the GPU form of
// CharacterMeshDeformer (anamorph/apply/character_field.h, docs/design.md §23) through
// GpuField::deform_character (render/shaders/field.glsl's ANAMORPH_FIELD_CHARACTER entry).
//
// The field's layers are packed once; per frame the CPU computes each layer group's view (the camera as
// its anchor joint sees it, CharacterField::group_view), the acting layers and their weights, and the
// joints' skinning matrices now; the shader blends each vertex's skinning transform at every group's
// authoring pose and at the current time, conjugates each group's field by the former and poses by the
// latter. The posed vertices and cofactor normals are read back (as the GPU mesh path does) for the
// renderer. Positions equal the CPU's float path to float rounding (tests/view/test_gpu_character.cpp).
//
// Refused (InputError, one line, naming the limit): a layer whose 2D warp has no GPU form (not a rig or
// grid warp), more than kGpuCharacterMaxGroups layer groups, more than kFieldGpuMaxActive layers acting
// at one view, more joints than a texture row holds. Splats are not handled here. Needs the renderer's
// GL 4.5 context current.
#pragma once

#include <memory>
#include <vector>

#include "anamorph/apply/character_field.h"
#include "anamorph/model/mesh.h"

namespace anamorph {

class GpuField;

class GpuCharacterDeformer {
 public:
  // field and bind must outlive this object.
  GpuCharacterDeformer(const CharacterField& field, const std::vector<TriMesh>& bind);
  ~GpuCharacterDeformer();
  GpuCharacterDeformer(const GpuCharacterDeformer&) = delete;
  GpuCharacterDeformer& operator=(const GpuCharacterDeformer&) = delete;

  // Every mesh posed at `now` and deformed as seen from v into out (resized to the meshes): vertices and
  // normals as CharacterMeshDeformer::update gives them; faces, UVs, colours, texture copied when the
  // output's sizes differ.
  void update(const FieldView& v, const CharacterPose& now, std::vector<TriMesh>& out);

 private:
  const CharacterField& field_;
  const std::vector<TriMesh>& bind_;
  std::unique_ptr<GpuField> gpu_;
  std::vector<size_t> ids_;                   // per mesh: its GpuField character mesh
  std::vector<std::vector<char>> identity_;   // per mesh, per group: S_g = I on the mesh (no conjugation)
  std::vector<std::vector<float>> authored_;  // per group: its joints' skinning matrices, 12 floats each
};

}  // namespace anamorph
