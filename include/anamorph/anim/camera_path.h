// The time axis of a shot: a camera path gives the camera at time t (docs/design.md, "Time: camera paths
// and shots"). A later clip (a skinned character's pose at time t) samples the same axis; the two meet
// only where a frame is produced (project/shot.h).
//
// Conventions: times in seconds from the shot's start; positions in world units of Anamorph's Y-up
// frame (the readers turn a file's coordinates with its up axis, anim/camera_path_io.h); rotations
// world → camera in the OpenCV camera axes of core/camera.h (x right, y down, z forward).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"

namespace anamorph {

// Where the camera is and where it looks at one time.
struct CameraPose {
  Eigen::Vector3d eye = Eigen::Vector3d::Zero();           // camera centre, world
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // world → camera (OpenCV axes)
  double fov_y = 0.8726646259971648;                       // vertical field of view, radians (50°)
  std::optional<Eigen::Vector3d> target;  // the look-at point, world, where the format has one
  // The orbit view about `target`, exactly, when the pose is an orbit camera's (a view key): the
  // field is then evaluated at this view bit for bit as `render -p` does.
  std::optional<OrbitView> orbit_view;
};

// The pose of a look-at camera: at `eye`, looking at `target`, its image's up along `up` (world, need
// not be unit or orthogonal to the view). Where the view is parallel to `up` the camera's right is the
// orbit camera's at that pole. Throws InputError for eye == target or non-finite input.
CameraPose look_at_pose(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
                        double fov_y);

// The pose of the orbit camera make_orbit_camera(v, params) builds: camera_at(orbit_pose(v, p), W, H)
// equals make_orbit_camera(v, p) bit for bit (for p.width = W, p.height = H). Throws as that does.
CameraPose orbit_pose(const OrbitView& v, const OrbitParams& params);

// The camera of a pose for a width × height image (square pixels, principal point at the centre).
// Throws InputError for a bad size or field of view.
Camera camera_at(const CameraPose& pose, int width, int height);

struct CameraKey {
  double t = 0.0;  // seconds
  CameraPose pose;
};

enum class PathInterpolation {
  kSmooth,  // eye and target: C1 cubic in time with centripetal Catmull–Rom tangents; fov linear
  kLinear,  // eye, target, fov linear; rotation slerped (paths sampled once per frame)
  kStep,    // each key holds until the next
};

struct CameraPath {
  std::vector<CameraKey> keys;  // times strictly increasing, ≥ 1 key
  PathInterpolation interpolation = PathInterpolation::kSmooth;
  // kSmooth: the tangents' scale (SuperSplat's `smoothness`; 1 = Catmull–Rom, 0 = eases in and out of
  // every key).
  double smoothness = 1.0;
  double fps = 24.0;                // frames per second, > 0
  std::optional<int> frames;        // frame count; default: frames 0 … ⌊t_last · fps⌋
  std::optional<int> render_width;  // the path's own image size, px, where the format has one
  std::optional<int> render_height;
  std::string source;  // the file it was read from (for messages)

  // The pose at time t (clamped to the keys' span). At a key's time: that key's pose exactly. With
  // kSmooth, where a key lacks a target the rotation is slerped between the two keys instead.
  CameraPose pose_at(double t) const;
  int frame_count() const;
  double frame_time(int frame) const { return frame / fps; }  // seconds
  double duration() const { return frame_count() / fps; }     // seconds
};

// Checks a path: ≥ 1 key, times finite and strictly increasing, every pose finite with a rotation
// (det 1 and orthonormal within 1e-3), fov in (0, π), fps > 0, frames ≥ 1. Throws InputError naming
// path.source and the key.
void validate_camera_path(const CameraPath& path);

}  // namespace anamorph
