// Deforming triangle meshes by a view-dependent field (see anamorph/apply/apply_mesh.h).
#include "anamorph/apply/apply_mesh.h"

#include <cstring>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

void prepare_mesh_output(const TriMesh& in, TriMesh& out, const MeshApplyOptions& o, SkinCopy skin) {
  const auto nv = in.vertices.rows();
  const bool resized = out.vertices.rows() != nv || out.normals.rows() != in.normals.rows();
  if (resized || o.copy_static) {
    out.name = in.name;
    out.faces = in.faces;
    out.uvs = in.uvs;
    out.colors = in.colors;
    out.base_color_texture = in.base_color_texture;
    out.base_color_path = in.base_color_path;
    out.base_color_factor = in.base_color_factor;
    out.skin = skin == SkinCopy::kKeep ? in.skin : SkinWeights{};
  }
  out.vertices.resize(nv, 3);
  out.normals.resize(in.normals.rows(), 3);
}

void deform_mesh(const DeformationField& field, const FieldView& v, const TriMesh& in, TriMesh& out,
                 const MeshApplyOptions& o) {
  const auto nv = in.vertices.rows();
  if (in.normals.rows() != 0 && in.normals.rows() != nv)
    throw InputError("deform_mesh: mesh '" + in.name + "' has " + std::to_string(in.normals.rows()) +
                     " normals for " + std::to_string(nv) + " vertices");
  if (&in == &out) throw InputError("deform_mesh: output must be a different TriMesh than the input");
  prepare_mesh_output(in, out, o);
  if (nv == 0) return;
  const bool normals = in.normals.rows() == nv;
  field.evaluate_blocks(
      in.vertices.data(), static_cast<size_t>(nv), v, normals,
      [&](size_t begin, size_t cnt, const float* p, const float* jac) {
        std::memcpy(out.vertices.data() + 3 * begin, p, cnt * 3 * sizeof(float));
        if (!normals) return;
        for (size_t a = 0; a < cnt; ++a) {
          const auto row = static_cast<Eigen::Index>(begin + a);
          const Eigen::Matrix3d J =
              Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(jac + 9 * a).cast<double>();
          // cof(J) = det(J)·J⁻ᵀ, by cross products of the columns (no division).
          Eigen::Matrix3d cof;
          cof.col(0) = J.col(1).cross(J.col(2));
          cof.col(1) = J.col(2).cross(J.col(0));
          cof.col(2) = J.col(0).cross(J.col(1));
          const Eigen::Vector3d n = cof * in.normals.row(row).transpose().cast<double>();
          const double len = n.norm();
          out.normals.row(row) = (len > 0 ? (n / len).eval() : n).cast<float>().transpose();
        }
      });
}

TriMesh deform_mesh(const DeformationField& field, const FieldView& v, const TriMesh& in) {
  TriMesh out;
  deform_mesh(field, v, in, out);
  return out;
}

}  // namespace anamorph
