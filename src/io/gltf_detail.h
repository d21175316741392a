// Internal to anamorph::io: what the glTF writers (mesh_io.cpp, shot_gltf.cpp) and reader share.
#pragma once

#include <cmath>
#include <filesystem>
#include <vector>

#include "anamorph/model/mesh.h"

namespace anamorph::io_detail {

// What every mesh writer checks before it writes (mesh_io.cpp): at least one mesh, each with
// triangles, finite vertices, face indices in range, per-vertex attributes of the vertex count and a
// consistent texture. InputError naming the file and the mesh.
void check_meshes_for_writing(const std::filesystem::path& path, const std::vector<TriMesh>& meshes);

// glTF stores vertex colours (COLOR_0) and the base-colour factor in linear RGB; TriMesh colours are
// display (sRGB) values, as OBJ's, PLY's and OFF's are and as the renderer draws them. Converted on
// the way in and out with these (alpha is linear in both).
inline float srgb_to_linear(float c) {
  const double x = c;
  return static_cast<float>(x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4));
}

inline float linear_to_srgb(float c) {
  const double x = c;
  return static_cast<float>(x <= 0.0031308 ? x * 12.92 : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055);
}

// glTF requires unit NORMALs (the Khronos validator allows |n| within 0.00674 of 1). A normal further
// off is renormalised; a zero or non-finite one (a degenerate or unreferenced vertex, a file's zero
// normal) becomes the vertex's area-weighted face normal from `positions` and mesh.faces, or +Z where
// that is zero too. Normals already unit length are kept bit for bit. Returns the number replaced.
constexpr double kGltfNormalSlack = 1e-3;

inline size_t make_unit_normals(Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>& normals,
                                const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>& positions,
                                const TriMesh& mesh) {
  size_t fixed = 0;
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> face_normals;
  for (Eigen::Index v = 0; v < normals.rows(); ++v) {
    const Eigen::Vector3d n = normals.row(v).transpose().cast<double>();
    const double len = n.norm();
    if (std::isfinite(len) && std::abs(len - 1.0) <= kGltfNormalSlack) continue;
    ++fixed;
    if (std::isfinite(len) && len > 1e-12) {
      normals.row(v) = (n / len).cast<float>().transpose();
      continue;
    }
    if (face_normals.rows() == 0) {
      TriMesh shape;
      shape.vertices = positions;
      shape.faces = mesh.faces;
      face_normals = compute_vertex_normals(shape);
    }
    const Eigen::Vector3d f = face_normals.row(v).transpose().cast<double>();
    const double flen = f.norm();
    normals.row(v) = flen > 1e-12 && std::isfinite(flen) ? (f / flen).cast<float>().transpose()
                                                         : Eigen::RowVector3f(0.f, 0.f, 1.f);
  }
  return fixed;
}

}  // namespace anamorph::io_detail
