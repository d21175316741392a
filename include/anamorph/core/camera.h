// Pinhole cameras and the orbit camera that places them around a model.
//
// Conventions (fixed once for the whole project, docs/design.md §5):
// - World: right-handed, Y up. A model's front faces +Z.
// - Orbit view v = (azimuth θ, polar η), radians. η is the ELEVATION above the horizontal (XZ) plane,
//   η ∈ [−π/2, π/2]; θ ∈ (−π, π], θ = 0 looks at the model's front from +Z, θ = +π/2 from +X.
//   Eye = target + r·(cos η·sin θ, sin η, cos η·cos θ).
// - Camera space (OpenCV): x right, y down, z forward (z > 0 in front of the camera).
//   p_cam = R·p_world + t.
// - Pixels: u right, v down, origin at the top-left corner of the image; pixel (i, j) covers
//   [i, i+1) × [j, j+1), so its centre is (i + 0.5, j + 0.5). The optical axis hits (W/2, H/2).
// - Intrinsics K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], square pixels: fx = fy = (H/2)/tan(fov_y/2).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>

namespace anamorph {

// A view direction on the orbit sphere, in radians.
struct OrbitView {
  double azimuth = 0.0;  // θ, wrapped to (−π, π]
  double polar = 0.0;    // η, elevation, [−π/2, π/2]
};

// Wraps an angle to (−π, π].
double wrap_angle(double radians);
double deg_to_rad(double degrees);
double rad_to_deg(double radians);

// A calibrated pinhole camera: world → camera pose and intrinsics, with its image size in pixels.
struct Camera {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // world → camera rotation
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      // world → camera translation
  double fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0;    // intrinsics, px
  int width = 0, height = 0;                        // image size, px

  Eigen::Matrix3d K() const;
  Eigen::Vector3d eye() const;                                      // camera centre, world
  Eigen::Vector3d to_camera(const Eigen::Vector3d& p_world) const;  // R p + t
  Eigen::Vector3d to_world(const Eigen::Vector3d& p_cam) const;     // Rᵀ (p − t)
  // Projects a camera-space point (z > 0) to pixels: (fx x/z + cx, fy y/z + cy).
  Eigen::Vector2d project_camera(const Eigen::Vector3d& p_cam) const;
  Eigen::Vector2d project(const Eigen::Vector3d& p_world) const;
  // Camera-space point at depth z that projects to pixel uv: z·K⁻¹[uv; 1].
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv, double z) const;
};

// Parameters of an orbit camera around a target. Sizes in px, angles in radians, radius in world units.
struct OrbitParams {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  double radius = 3.0;
  double fov_y = 0.8726646259971648;  // vertical field of view, radians (default 50°)
  int width = 400;
  int height = 400;
};

// Builds the camera looking at params.target from view v (see the conventions above).
// Throws InputError for a non-positive radius or image size, a field of view outside (0, π), or NaNs.
Camera make_orbit_camera(const OrbitView& v, const OrbitParams& params);

}  // namespace anamorph
