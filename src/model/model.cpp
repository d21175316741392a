// Model-level queries.
#include "anamorph/model/model.h"

namespace anamorph {

void Bounds::extend(const Eigen::Vector3f& p) {
  if (!valid) {
    min = max = p;
    valid = true;
    return;
  }
  min = min.cwiseMin(p);
  max = max.cwiseMax(p);
}

bool Model::has_meshes() const {
  for (const auto& m : meshes)
    if (!m.empty()) return true;
  return false;
}

Bounds Model::bounds() const {
  Bounds b;
  for (Eigen::Index i = 0; i < splats.positions.rows(); ++i) {
    const Eigen::Vector3f p = splats.positions.row(i);
    if (p.allFinite()) b.extend(p);
  }
  for (const auto& m : meshes)
    for (Eigen::Index i = 0; i < m.vertices.rows(); ++i) {
      const Eigen::Vector3f p = m.vertices.row(i);
      if (p.allFinite()) b.extend(p);
    }
  return b;
}

}  // namespace anamorph
