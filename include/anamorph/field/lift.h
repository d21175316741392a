// Lifting a 2D warp φ (pixels of a layer's camera) to a 3D deformation Φ (paper Eq. 5–7, with the
// full Jacobian of docs/design.md §2). This is the double-precision REFERENCE; the fast float path lives
// in DeformationField and is compared against it in the tests.
//
// In the layer camera's coordinates p = (x, y, z), z > 0 in front:
//   Φ(p) = z·K⁻¹[φ(π(p)); 1]      (the point slides in its own depth plane onto φ(π(p)))
//   DΦ row x = (z/f_x)(Dφ·Dπ)_row0 + ((u_x − c_x)/f_x)·e_zᵀ, row y likewise, row z = e_zᵀ.
// Depth gate g(z) ∈ [0, 1]: the layer acts as Φ_g(p) = p + g(z)(Φ(p) − p), so points behind or too near
// the camera, and points outside the optional depth range, are left alone; g is C¹ (smoothstep ramps),
// so nothing tears, and its derivative enters the Jacobian: DΦ_g = I + g(DΦ − I) + (Φ − p)·g'(z)·e_zᵀ.
#pragma once

#include <Eigen/Core>

#include "anamorph/core/camera.h"
#include "anamorph/core/warp2d.h"

namespace anamorph {

// Where along the layer camera's z axis (world units) a layer acts.
struct LayerDepth {
  // Camera clip: g = 0 for z ≤ min_depth, ramping (smoothstep) to 1 at z = min_depth + min_depth_falloff.
  double min_depth = 1e-3;          // > 0
  double min_depth_falloff = 1e-2;  // > 0
  // Optional depth range (the paper's "cutting plane"): g = 1 for z ∈ [near, far], falling smoothly to
  // 0 at near − falloff and far + falloff. falloff = 0 gives a hard cut (discontinuous, allowed).
  bool use_range = false;
  double near = 0.0;
  double far = 0.0;
  double falloff = 0.05;  // world units, ≥ 0
};

// Throws InputError for non-finite or out-of-domain values (min_depth ≤ 0, falloffs < 0, near > far).
void validate_depth(const LayerDepth& depth);

// C¹ smoothstep s(t) = 3t² − 2t³ on [0, 1], clamped outside; *ds = s'(t) if ds is not null.
double smoothstep01(double t, double* ds = nullptr);

// The depth gate g(z) and, if dg is not null, g'(z).
double depth_gate(const LayerDepth& depth, double z, double* dg = nullptr);

// Pure Φ (no gate) in camera coordinates; p_cam.z must be > 0. jac (3×3) may be null.
Eigen::Vector3d lift_camera_ungated(const Warp2D& warp, const Camera& cam, const Eigen::Vector3d& p_cam,
                                    Eigen::Matrix3d* jac);

// Gated Φ_g in camera coordinates, defined for every finite p_cam (identity where g = 0).
Eigen::Vector3d lift_camera(const Warp2D& warp, const Camera& cam, const LayerDepth& depth,
                            const Eigen::Vector3d& p_cam, Eigen::Matrix3d* jac);

// Gated Φ in world coordinates: Φ_w(p) = Rᵀ(Φ_g(Rp + t) − t), J_w = Rᵀ J_cam R; exactly p (J = I) where
// the gate is 0 (behind or too near the camera, outside the depth range).
Eigen::Vector3d lift_world(const Warp2D& warp, const Camera& cam, const LayerDepth& depth,
                           const Eigen::Vector3d& p_world, Eigen::Matrix3d* jac);

}  // namespace anamorph
