// Rotating spherical-harmonic colour coefficients (degree 1–3, the reference 3DGS real basis of
// anamorph/model/splat_cloud.h) and extracting the rotation part of a deformation's Jacobian.
//
// A rotated splat must show, in direction d, the colour the original showed in Rᵀd:
// c'(d) = c(Rᵀd). Band l (2l+1 coefficients) transforms by a (2l+1)² matrix; here it is obtained by
// sampling the band at 2l+1 fixed generic directions d_i (Y_l, well conditioned, inverted once):
// coefficients' = Y_l⁻¹ · Y_l(Rᵀd_i) · coefficients — exact up to rounding for every rotation.
// Band 1 uses the closed form (its coefficients are a permuted, sign-flipped 3-vector).
#pragma once

#include <Eigen/Core>

namespace anamorph {

// Rotates one splat's higher-order SH coefficients. in/out: 3·((degree+1)² − 1) floats in the
// SplatCloud::sh_rest layout (coefficient-major: index 3·(k−1) + channel). degree 0..3; in != out.
// R: a proper rotation (world frame).
void rotate_sh_coefficients(const Eigen::Matrix3f& R, int degree, const float* in, float* out);

// Rotation part Q of the polar decomposition J = Q·S (S symmetric positive definite), det Q = +1.
// For det J ≤ 0 (a fold-over) the closest proper rotation U·diag(1, 1, det(UVᵀ))·Vᵀ from the SVD.
Eigen::Matrix3d polar_rotation(const Eigen::Matrix3d& J);
// Float version (accurate to ~1e-6, what SH rotation of float coefficients needs; the hot path).
Eigen::Matrix3f polar_rotation_float(const Eigen::Matrix3f& J);

}  // namespace anamorph
