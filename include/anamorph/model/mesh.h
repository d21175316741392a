// Triangle meshes with the attributes an artist's file carries: UVs, vertex colours and a base-colour
// texture per mesh (one material per TriMesh; a file with several materials gives several TriMeshes).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "anamorph/core/image.h"
#include "anamorph/model/skeleton.h"

namespace anamorph {

struct TriMesh {
  std::string name;
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> vertices;  // #V × 3, world units
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> faces;       // #F × 3, counter-clockwise
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> normals;   // #V × 3 or 0 rows
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> uvs;       // #V × 2 or 0 rows (v up, as OBJ)
  Eigen::Matrix<float, Eigen::Dynamic, 4, Eigen::RowMajor> colors;    // #V × 4 RGBA in [0,1], or 0 rows
  Image base_color_texture;     // RGBA, empty when the material has none
  std::string base_color_path;  // where the texture came from / is written to (relative), may be ""
  Eigen::Vector4f base_color_factor = Eigen::Vector4f::Ones();  // material colour, multiplies texture
  // Skin weights into the Model's Character::skeleton (0 rows = not skinned); `vertices` and `normals`
  // are then in bind space (anim/skinning.h poses them).
  SkinWeights skin;

  bool empty() const { return vertices.rows() == 0; }
};

// Per-vertex area-weighted normals (unit length; zero for isolated vertices).
Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> compute_vertex_normals(const TriMesh& mesh);

}  // namespace anamorph
