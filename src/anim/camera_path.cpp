// Camera poses and their interpolation along a path (see anamorph/anim/camera_path.h).
#include "anamorph/anim/camera_path.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Rotation world → camera from the camera's forward (+z) and a world up, OpenCV axes.
Eigen::Matrix3d look_rotation(const Eigen::Vector3d& forward, const Eigen::Vector3d& up) {
  const Eigen::Vector3d f = forward.normalized();
  Eigen::Vector3d right = f.cross(up);
  if (right.norm() < 1e-9 * std::max(1.0, up.norm())) {
    // Looking along up: the orbit camera's right at that pole (azimuth 0 about Y, else any
    // perpendicular of f).
    right = Eigen::Vector3d(1, 0, 0) - f.x() * f;
    if (right.norm() < 1e-6) right = Eigen::Vector3d(0, 0, 1) - f.z() * f;
  }
  right.normalize();
  const Eigen::Vector3d down = f.cross(right);
  Eigen::Matrix3d r;
  r.row(0) = right;
  r.row(1) = down.normalized();
  r.row(2) = f;
  return r;
}

// A key's up direction (world): the camera's −y.
Eigen::Vector3d pose_up(const CameraPose& p) { return -p.rotation.row(1).transpose(); }

// Index i of the segment [t_i, t_{i+1}] holding t (t strictly inside the keys' span).
size_t segment_of(const std::vector<CameraKey>& keys, double t) {
  const auto it =
      std::upper_bound(keys.begin(), keys.end(), t, [](double x, const CameraKey& k) { return x < k.t; });
  return static_cast<size_t>(it - keys.begin()) - 1;
}

// The centripetal Catmull–Rom tangent at point i, per second: the spline through the points with
// knots spaced by |ΔP|^½ has derivative m (per knot unit) there; m · Δknot / Δt over the key's
// neighbours turns it into time. End keys take their chord's velocity.
Eigen::Vector3d smooth_tangent(const std::vector<Eigen::Vector3d>& p, const std::vector<double>& t,
                               size_t i) {
  const size_t n = p.size();
  if (n < 2) return Eigen::Vector3d::Zero();
  if (i == 0) return (p[1] - p[0]) / (t[1] - t[0]);
  if (i == n - 1) return (p[n - 1] - p[n - 2]) / (t[n - 1] - t[n - 2]);
  constexpr double kTiny = 1e-12;
  const double d0 = std::max(std::sqrt((p[i] - p[i - 1]).norm()), kTiny);
  const double d1 = std::max(std::sqrt((p[i + 1] - p[i]).norm()), kTiny);
  const Eigen::Vector3d m =
      (p[i] - p[i - 1]) / d0 - (p[i + 1] - p[i - 1]) / (d0 + d1) + (p[i + 1] - p[i]) / d1;
  return m * (d0 + d1) / (t[i + 1] - t[i - 1]);
}

// Cubic Hermite between a and b over a segment of length h (s), at u ∈ [0, 1].
Eigen::Vector3d hermite(const Eigen::Vector3d& a, const Eigen::Vector3d& ma, const Eigen::Vector3d& b,
                        const Eigen::Vector3d& mb, double h, double u) {
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * a + (u3 - 2 * u2 + u) * h * ma + (-2 * u3 + 3 * u2) * b + (u3 - u2) * h * mb;
}

Eigen::Matrix3d slerp_rotation(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double u) {
  const Eigen::Quaterniond qa(a), qb(b);
  return qa.slerp(u, qb).normalized().toRotationMatrix();
}

}  // namespace

CameraPose look_at_pose(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
                        double fov_y) {
  if (!eye.allFinite() || !target.allFinite() || !up.allFinite())
    throw InputError("camera: position, target and up must be finite");
  const Eigen::Vector3d f = target - eye;
  if (!(f.norm() > 1e-12 * std::max(1.0, eye.norm())))
    throw InputError("camera: position and target coincide");
  if (!(up.norm() > 0)) throw InputError("camera: up must not be zero");
  CameraPose p;
  p.eye = eye;
  p.rotation = look_rotation(f, up);
  p.fov_y = fov_y;
  p.target = target;
  return p;
}

CameraPose orbit_pose(const OrbitView& v, const OrbitParams& params) {
  const Camera cam = make_orbit_camera(v, params);  // validates
  CameraPose p;
  // The eye exactly as make_orbit_camera computes it, so that camera_at gives the same t bit for bit.
  const double ce = std::cos(v.polar), se = std::sin(v.polar);
  const double sa = std::sin(v.azimuth), ca = std::cos(v.azimuth);
  const Eigen::Vector3d offset(ce * sa, se, ce * ca);
  p.eye = params.target + params.radius * offset;
  p.rotation = cam.R;
  p.fov_y = params.fov_y;
  p.target = params.target;
  p.orbit_view = v;
  return p;
}

Camera camera_at(const CameraPose& pose, int width, int height) {
  if (width <= 0 || height <= 0)
    throw InputError("camera: image size must be positive, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(pose.fov_y > 0 && pose.fov_y < std::numbers::pi))
    throw InputError("camera: vertical field of view must lie in (0, 180) degrees, got " +
                     num(rad_to_deg(pose.fov_y)));
  Camera cam;
  cam.R = pose.rotation;
  cam.t = -cam.R * pose.eye;
  cam.width = width;
  cam.height = height;
  cam.fy = 0.5 * height / std::tan(0.5 * pose.fov_y);
  cam.fx = cam.fy;
  cam.cx = 0.5 * width;
  cam.cy = 0.5 * height;
  return cam;
}

int CameraPath::frame_count() const {
  if (frames) return *frames;
  if (keys.empty()) return 0;
  return static_cast<int>(std::floor(keys.back().t * fps + 1e-9)) + 1;
}

CameraPose CameraPath::pose_at(double t) const {
  if (keys.empty()) throw InputError("camera path " + source + ": no keys");
  if (!(t > keys.front().t)) return keys.front().pose;
  if (!(t < keys.back().t)) return keys.back().pose;
  const size_t i = segment_of(keys, t);
  const CameraKey& a = keys[i];
  const CameraKey& b = keys[i + 1];
  if (t == a.t) return a.pose;  // keys are hit exactly
  if (interpolation == PathInterpolation::kStep) return a.pose;
  const double h = b.t - a.t;
  const double u = (t - a.t) / h;
  CameraPose p;
  p.fov_y = (1 - u) * a.pose.fov_y + u * b.pose.fov_y;
  const bool targets = a.pose.target && b.pose.target;
  if (interpolation == PathInterpolation::kLinear) {
    p.eye = (1 - u) * a.pose.eye + u * b.pose.eye;
    p.rotation = slerp_rotation(a.pose.rotation, b.pose.rotation, u);
    if (targets) p.target = (1 - u) * *a.pose.target + u * *b.pose.target;
    return p;
  }
  // kSmooth: the eye (and target) through every key with continuous velocity.
  std::vector<double> times;
  std::vector<Eigen::Vector3d> eyes;
  for (const auto& k : keys) times.push_back(k.t), eyes.push_back(k.pose.eye);
  p.eye = hermite(a.pose.eye, smoothness * smooth_tangent(eyes, times, i), b.pose.eye,
                  smoothness * smooth_tangent(eyes, times, i + 1), h, u);
  bool all_targets = true;
  for (const auto& k : keys) all_targets = all_targets && k.pose.target.has_value();
  if (!all_targets) {
    p.rotation = slerp_rotation(a.pose.rotation, b.pose.rotation, u);
    if (targets) p.target = (1 - u) * *a.pose.target + u * *b.pose.target;
    return p;
  }
  std::vector<Eigen::Vector3d> tgts;
  for (const auto& k : keys) tgts.push_back(*k.pose.target);
  const Eigen::Vector3d target =
      hermite(*a.pose.target, smoothness * smooth_tangent(tgts, times, i), *b.pose.target,
              smoothness * smooth_tangent(tgts, times, i + 1), h, u);
  Eigen::Vector3d up = (1 - u) * pose_up(a.pose) + u * pose_up(b.pose);
  if (up.norm() < 1e-9) up = pose_up(a.pose);
  if ((target - p.eye).norm() > 1e-12 * std::max(1.0, p.eye.norm())) {
    p.rotation = look_rotation(target - p.eye, up);
  } else {
    p.rotation = slerp_rotation(a.pose.rotation, b.pose.rotation, u);
  }
  p.target = target;
  return p;
}

void validate_camera_path(const CameraPath& path) {
  const std::string where = "camera path " + path.source;
  if (path.keys.empty()) throw InputError(where + ": no frames or keys");
  if (!(path.fps > 0) || !std::isfinite(path.fps))
    throw InputError(where + ": fps must be positive, got " + num(path.fps));
  if (path.frames && *path.frames < 1)
    throw InputError(where + ": frame count must be at least 1, got " + std::to_string(*path.frames));
  if ((path.render_width && *path.render_width < 1) || (path.render_height && *path.render_height < 1))
    throw InputError(where + ": render size must be positive");
  if (!(path.smoothness >= 0) || !std::isfinite(path.smoothness))
    throw InputError(where + ": smoothness must be finite and non-negative, got " + num(path.smoothness));
  for (size_t i = 0; i < path.keys.size(); ++i) {
    const CameraKey& k = path.keys[i];
    const std::string key = where + ": key " + std::to_string(i);
    if (!std::isfinite(k.t)) throw InputError(key + ": time is not finite");
    if (i > 0 && !(k.t > path.keys[i - 1].t))
      throw InputError(key + ": times must increase, got " + num(k.t) + " after " + num(path.keys[i - 1].t));
    const CameraPose& p = k.pose;
    if (!p.eye.allFinite() || !p.rotation.allFinite() || (p.target && !p.target->allFinite()))
      throw InputError(key + ": camera is not finite");
    const double det = p.rotation.determinant();
    const double ortho =
        (p.rotation * p.rotation.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (std::abs(det - 1) > 1e-3 || ortho > 1e-3)
      throw InputError(key + ": camera rotation is not rigid (det " + num(det) + ", off-orthonormal by " +
                       num(ortho) + ")");
    if (!(p.fov_y > 0 && p.fov_y < std::numbers::pi))
      throw InputError(key + ": field of view must lie in (0, 180) degrees, got " + num(rad_to_deg(p.fov_y)));
  }
}

}  // namespace anamorph
