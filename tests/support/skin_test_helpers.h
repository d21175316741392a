// Set-up shared by the skinning and character tests: a translation matrix, and skin weights of a given
// size with every slot empty (joint 0, weight 0), to be filled in.
#pragma once

#include <Eigen/Core>

#include "anamorph/model/skeleton.h"

namespace anamorph::test {

inline Eigen::Matrix4d translation(const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRightCorner<3, 1>() = t;
  return m;
}

inline SkinWeights empty_skin(Eigen::Index vertices) {
  SkinWeights s;
  s.joints = Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(vertices, 8);
  s.weights = Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(vertices, 8);
  return s;
}

}  // namespace anamorph::test
