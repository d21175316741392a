// Key edits of the studio's shot.
#include "anamorph/studio/shot_edit.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/field/field_view.h"

namespace anamorph::studio {

namespace {

void check_time(double t, const char* what) {
  if (!std::isfinite(t) || t < 0)
    throw InputError(std::string(what) + ": the time must be ≥ 0 s, got " + std::to_string(t));
}

void check_key(const CameraPath& path, size_t key, const char* what) {
  if (key >= path.keys.size())
    throw InputError(std::string(what) + ": no key " + std::to_string(key) + " (the shot has " +
                     std::to_string(path.keys.size()) + ")");
}

size_t insert_sorted(CameraPath& p, CameraKey k) {
  const auto at = std::lower_bound(p.keys.begin(), p.keys.end(), k.t,
                                   [](const CameraKey& a, double t) { return a.t < t; });
  const auto inserted = p.keys.insert(at, std::move(k));
  return static_cast<size_t>(inserted - p.keys.begin());
}

}  // namespace

std::optional<size_t> key_at(const CameraPath& path, double t) {
  for (size_t i = 0; i < path.keys.size(); ++i)
    if (std::abs(path.keys[i].t - t) < kShotKeyEpsilon) return i;
  return std::nullopt;
}

CameraPath with_key(const CameraPath& path, double t, const CameraPose& pose, size_t* index) {
  check_time(t, "add key");
  CameraPath p = path;
  size_t i;
  if (const auto same = key_at(p, t)) {
    i = *same;
    p.keys[i].pose = pose;
  } else {
    i = insert_sorted(p, CameraKey{t, pose});
  }
  if (index) *index = i;
  return p;
}

CameraPath with_key_moved(const CameraPath& path, size_t key, double t, size_t* index) {
  check_key(path, key, "move key");
  check_time(t, "move key");
  const auto other = key_at(path, t);
  if (other && *other != key)
    throw InputError("move key: key " + std::to_string(*other) + " is already at " + std::to_string(t) +
                     " s");
  CameraPath p = path;
  CameraKey k = p.keys[key];
  k.t = t;
  p.keys.erase(p.keys.begin() + static_cast<long>(key));
  const size_t i = insert_sorted(p, std::move(k));
  if (index) *index = i;
  return p;
}

CameraPath without_key(const CameraPath& path, size_t key) {
  check_key(path, key, "delete key");
  CameraPath p = path;
  p.keys.erase(p.keys.begin() + static_cast<long>(key));
  return p;
}

double shot_end(const CameraPath& path) { return path.keys.empty() ? 0.0 : path.keys.back().t; }

PoseOrbit orbit_of_pose(const CameraPose& pose, double fallback_distance) {
  PoseOrbit o;
  if (pose.orbit_view && pose.target) {
    o.view = *pose.orbit_view;
    o.target = *pose.target;
    o.radius = (pose.eye - *pose.target).norm();
    return o;
  }
  // The camera looks along its z axis (OpenCV): row 2 of world → camera.
  const Eigen::Vector3d forward = pose.rotation.row(2).transpose();
  o.target = pose.target && (*pose.target - pose.eye).norm() > 0
                 ? *pose.target
                 : Eigen::Vector3d(pose.eye + fallback_distance * forward);
  const Eigen::Vector3d d = pose.eye - o.target;
  o.radius = d.norm();
  o.view = orbit_view_of(d);
  return o;
}

}  // namespace anamorph::studio
