// Orbit camera and pinhole projection (conventions in anamorph/core/camera.h).
#include "anamorph/core/camera.h"

#include <cmath>
#include <numbers>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

double wrap_angle(double a) {
  const double two_pi = 2.0 * std::numbers::pi;
  a = std::fmod(a, two_pi);
  if (a <= -std::numbers::pi) a += two_pi;
  if (a > std::numbers::pi) a -= two_pi;
  return a;
}

double deg_to_rad(double d) { return d * std::numbers::pi / 180.0; }
double rad_to_deg(double r) { return r * 180.0 / std::numbers::pi; }

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Eigen::Vector3d Camera::eye() const { return -R.transpose() * t; }
Eigen::Vector3d Camera::to_camera(const Eigen::Vector3d& p) const { return R * p + t; }
Eigen::Vector3d Camera::to_world(const Eigen::Vector3d& p) const { return R.transpose() * (p - t); }

Eigen::Vector2d Camera::project_camera(const Eigen::Vector3d& p) const {
  return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
}

Eigen::Vector2d Camera::project(const Eigen::Vector3d& p) const { return project_camera(to_camera(p)); }

Eigen::Vector3d Camera::unproject(const Eigen::Vector2d& uv, double z) const {
  return {(uv.x() - cx) / fx * z, (uv.y() - cy) / fy * z, z};
}

Camera make_orbit_camera(const OrbitView& v, const OrbitParams& p) {
  if (!std::isfinite(v.azimuth) || !std::isfinite(v.polar))
    throw InputError("orbit view: azimuth and polar angle must be finite numbers");
  if (std::abs(v.polar) > std::numbers::pi / 2 + 1e-9)
    throw InputError("orbit view: polar angle (elevation) must lie in [-90, 90] degrees, got " +
                     std::to_string(rad_to_deg(v.polar)));
  if (!(p.radius > 0) || !std::isfinite(p.radius))
    throw InputError("orbit camera: radius must be positive, got " + std::to_string(p.radius));
  if (!(p.fov_y > 0 && p.fov_y < std::numbers::pi))
    throw InputError("orbit camera: vertical field of view must lie in (0, 180) degrees, got " +
                     std::to_string(rad_to_deg(p.fov_y)));
  if (p.width <= 0 || p.height <= 0)
    throw InputError("orbit camera: image size must be positive, got " + std::to_string(p.width) + "x" +
                     std::to_string(p.height));
  if (!p.target.allFinite()) throw InputError("orbit camera: target must be finite");

  const double ce = std::cos(v.polar), se = std::sin(v.polar);
  const double sa = std::sin(v.azimuth), ca = std::cos(v.azimuth);
  const Eigen::Vector3d offset(ce * sa, se, ce * ca);  // unit vector target → eye
  const Eigen::Vector3d eye = p.target + p.radius * offset;
  const Eigen::Vector3d forward = -offset;  // camera +z
  // Right = forward × up_world, falling back near the poles to the azimuth's tangent direction.
  Eigen::Vector3d right(ca, 0.0, -sa);          // d(offset)/dθ direction, horizontal
  Eigen::Vector3d down = forward.cross(right);  // camera +y (z × x = y)
  Camera cam;
  cam.R.row(0) = right.normalized();
  cam.R.row(1) = down.normalized();
  cam.R.row(2) = forward;
  cam.t = -cam.R * eye;
  cam.width = p.width;
  cam.height = p.height;
  cam.fy = 0.5 * p.height / std::tan(0.5 * p.fov_y);
  cam.fx = cam.fy;
  cam.cx = 0.5 * p.width;
  cam.cy = 0.5 * p.height;
  return cam;
}

}  // namespace anamorph
