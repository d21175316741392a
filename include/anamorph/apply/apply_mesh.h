// Applying a view-dependent deformation field to triangle meshes: vertices through f_v, normals by
// the cofactor matrix cof(J) = det(J)·J⁻ᵀ, normalised (the direction of J⁻ᵀn where det J > 0, and
// consistent with the deformed faces' winding where the map folds over).
#pragma once

#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/mesh.h"

namespace anamorph {

struct MeshApplyOptions {
  // Faces, UVs, colours, texture and material are copied only when true or when the output's vertex
  // count differs (a studio can set it false after the first frame: the texture is not copied again).
  bool copy_static = true;
};

// Whether prepare_mesh_output copies the input's skin weights (a mesh posed by its skin is a still mesh).
enum class SkinCopy { kKeep, kDrop };

// The part of a deformed mesh that does not move: name, faces, UVs, colours, texture and material (and
// the skin weights unless kDrop) copied from `input` when the options ask or the output's vertex or
// normal count differs; the output's vertices and normals sized as the input's (contents left to the
// caller). Shared by deform_mesh and the character deformer.
void prepare_mesh_output(const TriMesh& input, TriMesh& output, const MeshApplyOptions& options,
                         SkinCopy skin = SkinCopy::kKeep);

// Deforms `input` into `output` (buffers reused). A mesh without normals gets none (compute them with
// compute_vertex_normals if needed).
void deform_mesh(const DeformationField& field, const FieldView& v, const TriMesh& input, TriMesh& output,
                 const MeshApplyOptions& options = {});
TriMesh deform_mesh(const DeformationField& field, const FieldView& v, const TriMesh& input);

}  // namespace anamorph
