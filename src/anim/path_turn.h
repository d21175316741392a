// Internal to anim: turning a camera path file's coordinates to Anamorph's Y-up frame (its up axis).
#pragma once

#include <Eigen/Core>

#include "anamorph/anim/camera_path.h"
#include "anamorph/model/up_axis.h"

namespace anamorph::anim_detail {

struct Turn {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();  // file frame → Y-up
  bool identity = true;

  explicit Turn(UpAxis up) : m(up_axis_rotation(up).cast<double>()), identity(up == UpAxis::kPlusY) {}
  Eigen::Vector3d point(const Eigen::Vector3d& p) const { return identity ? p : Eigen::Vector3d(m * p); }
  Eigen::Vector3d point_back(const Eigen::Vector3d& p) const {
    return identity ? p : Eigen::Vector3d(m.transpose() * p);
  }
  // A world → camera rotation of the file's frame, as one of the Y-up frame (p_cam = R mᵀ p_yup).
  Eigen::Matrix3d rotation(const Eigen::Matrix3d& r) const {
    return identity ? r : Eigen::Matrix3d(r * m.transpose());
  }
  Eigen::Matrix3d rotation_back(const Eigen::Matrix3d& r) const {
    return identity ? r : Eigen::Matrix3d(r * m);
  }
};

}  // namespace anamorph::anim_detail
