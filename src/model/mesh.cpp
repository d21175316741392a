// Mesh utilities.
#include "anamorph/model/mesh.h"

#include <Eigen/Geometry>

namespace anamorph {

Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> compute_vertex_normals(const TriMesh& m) {
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> n =
      Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>::Zero(m.vertices.rows(), 3);
  for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
    const int a = m.faces(f, 0), b = m.faces(f, 1), c = m.faces(f, 2);
    const Eigen::Vector3f pa = m.vertices.row(a), pb = m.vertices.row(b), pc = m.vertices.row(c);
    const Eigen::Vector3f fn = (pb - pa).cross(pc - pa);  // length = 2·area: area weighting
    n.row(a) += fn.transpose();
    n.row(b) += fn.transpose();
    n.row(c) += fn.transpose();
  }
  for (Eigen::Index v = 0; v < n.rows(); ++v) {
    const float len = n.row(v).norm();
    if (len > 0.f) n.row(v) /= len;
  }
  return n;
}

}  // namespace anamorph
