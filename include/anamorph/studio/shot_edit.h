// The Shot panel's edits of the document's camera path (GL-free): each returns the edited copy, which
// the studio hands to make_set_shot (one undo step). Keys stay sorted by time, with distinct times.
#pragma once

#include <cstddef>
#include <optional>

#include "anamorph/anim/camera_path.h"
#include "anamorph/core/camera.h"

namespace anamorph::studio {

// Keys closer in time than this are one key (a new key there replaces it).
inline constexpr double kShotKeyEpsilon = 1e-6;

// The path with a key at time t (≥ 0, finite) holding `pose`, inserted in time order; a key already
// within kShotKeyEpsilon of t is replaced. *index (when given) receives the key's index. Throws
// InputError for a bad time.
CameraPath with_key(const CameraPath& path, double t, const CameraPose& pose, size_t* index = nullptr);
// The path with key `key` moved to time t (≥ 0, finite), re-sorted; *index receives its new index.
// Throws InputError for no such key, a bad time, or another key at t.
CameraPath with_key_moved(const CameraPath& path, size_t key, double t, size_t* index = nullptr);
// The path without key `key`. Throws InputError for no such key.
CameraPath without_key(const CameraPath& path, size_t key);
// The time of the path's last key (0 without keys): the end of its scrubber.
double shot_end(const CameraPath& path);
// The key at time t (within kShotKeyEpsilon), if any.
std::optional<size_t> key_at(const CameraPath& path, double t);

// The orbit (view about a target, radius) that stands where `pose` stands and looks where it looks:
// the pose's exact orbit view and target when it has them (a key made from an orbit camera), else the
// view from its target (else from the point `fallback_distance` ahead of it) towards its eye. The
// studio keeps its free orbit on a shot's camera this way, so that leaving the shot to orbit by hand
// starts from where the shot stood. Roll is not kept (an orbit camera has none).
struct PoseOrbit {
  OrbitView view;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  double radius = 1.0;
};
PoseOrbit orbit_of_pose(const CameraPose& pose, double fallback_distance);

}  // namespace anamorph::studio
