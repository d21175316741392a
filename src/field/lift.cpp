// Reference lift of a 2D warp to 3D (see anamorph/field/lift.h).
#include "anamorph/field/lift.h"

#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

void validate_depth(const LayerDepth& d) {
  if (!std::isfinite(d.min_depth) || !(d.min_depth > 0.0))
    throw InputError("layer depth: min_depth must be finite and > 0, got " + std::to_string(d.min_depth));
  if (!std::isfinite(d.min_depth_falloff) || !(d.min_depth_falloff > 0.0))
    throw InputError("layer depth: min_depth_falloff must be finite and > 0, got " +
                     std::to_string(d.min_depth_falloff));
  if (!d.use_range) return;
  if (!std::isfinite(d.near) || !std::isfinite(d.far) || !(d.near <= d.far))
    throw InputError("layer depth range: need finite near <= far, got [" + std::to_string(d.near) + ", " +
                     std::to_string(d.far) + "]");
  if (!std::isfinite(d.falloff) || d.falloff < 0.0)
    throw InputError("layer depth range: falloff must be finite and >= 0, got " + std::to_string(d.falloff));
}

double smoothstep01(double t, double* ds) {
  if (t <= 0.0) {
    if (ds) *ds = 0.0;
    return 0.0;
  }
  if (t >= 1.0) {
    if (ds) *ds = 0.0;
    return 1.0;
  }
  if (ds) *ds = 6.0 * t * (1.0 - t);
  return t * t * (3.0 - 2.0 * t);
}

double depth_gate(const LayerDepth& d, double z, double* dg) {
  double ds_clip = 0.0;
  const double g_clip = smoothstep01((z - d.min_depth) / d.min_depth_falloff, &ds_clip);
  double g = g_clip, dgdz = ds_clip / d.min_depth_falloff;
  if (d.use_range) {
    double g_range = 0.0, dg_range = 0.0;
    if (d.falloff > 0.0) {
      double s1d = 0.0, s2d = 0.0;
      const double s1 = smoothstep01((z - (d.near - d.falloff)) / d.falloff, &s1d);
      const double s2 = smoothstep01(((d.far + d.falloff) - z) / d.falloff, &s2d);
      g_range = s1 * s2;
      dg_range = (s1d * s2 - s1 * s2d) / d.falloff;
    } else {
      g_range = (z >= d.near && z <= d.far) ? 1.0 : 0.0;
    }
    dgdz = dgdz * g_range + g_clip * dg_range;
    g = g_clip * g_range;
  }
  if (dg) *dg = dgdz;
  return g;
}

Eigen::Vector3d lift_camera_ungated(const Warp2D& warp, const Camera& cam, const Eigen::Vector3d& p,
                                    Eigen::Matrix3d* jac) {
  const double z = p.z();
  const Eigen::Vector2d q(cam.fx * p.x() / z + cam.cx, cam.fy * p.y() / z + cam.cy);
  Eigen::Matrix2d dphi;
  const Eigen::Vector2d u = warp.map(q, jac ? &dphi : nullptr);
  const Eigen::Vector3d out((u.x() - cam.cx) / cam.fx * z, (u.y() - cam.cy) / cam.fy * z, z);
  if (jac) {
    Eigen::Matrix<double, 2, 3> dpi;
    dpi << cam.fx / z, 0.0, -cam.fx * p.x() / (z * z), 0.0, cam.fy / z, -cam.fy * p.y() / (z * z);
    const Eigen::Matrix<double, 2, 3> m = dphi * dpi;
    jac->row(0) = (z / cam.fx) * m.row(0);
    (*jac)(0, 2) += (u.x() - cam.cx) / cam.fx;
    jac->row(1) = (z / cam.fy) * m.row(1);
    (*jac)(1, 2) += (u.y() - cam.cy) / cam.fy;
    jac->row(2) << 0.0, 0.0, 1.0;
  }
  return out;
}

Eigen::Vector3d lift_camera(const Warp2D& warp, const Camera& cam, const LayerDepth& depth,
                            const Eigen::Vector3d& p, Eigen::Matrix3d* jac) {
  double dg = 0.0;
  const double g = depth_gate(depth, p.z(), &dg);
  if (g == 0.0 && dg == 0.0) {
    if (jac) jac->setIdentity();
    return p;
  }
  Eigen::Matrix3d dphi;
  const Eigen::Vector3d phi = lift_camera_ungated(warp, cam, p, jac ? &dphi : nullptr);
  const Eigen::Vector3d disp = phi - p;
  if (jac) {
    *jac = Eigen::Matrix3d::Identity() + g * (dphi - Eigen::Matrix3d::Identity());
    jac->col(2) += disp * dg;
  }
  return p + g * disp;
}

Eigen::Vector3d lift_world(const Warp2D& warp, const Camera& cam, const LayerDepth& depth,
                           const Eigen::Vector3d& p, Eigen::Matrix3d* jac) {
  const Eigen::Vector3d pc = cam.R * p + cam.t;
  double dg = 0.0;
  if (depth_gate(depth, pc.z(), &dg) == 0.0 && dg == 0.0) {  // clipped: p itself, not its round trip
    if (jac) jac->setIdentity();
    return p;
  }
  Eigen::Matrix3d jc;
  const Eigen::Vector3d out_c = lift_camera(warp, cam, depth, pc, jac ? &jc : nullptr);
  if (jac) *jac = cam.R.transpose() * jc * cam.R;
  return cam.R.transpose() * (out_c - cam.t);
}

}  // namespace anamorph
