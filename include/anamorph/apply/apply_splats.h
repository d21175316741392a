// Applying a view-dependent deformation field to Gaussian splats (paper §3.3, docs/design.md §4):
//   μ' = f_v(μ),   Σ' = J Σ Jᵀ  (J = Df_v(μ); the paper's JᵀΣJ is wrong for a push-forward),
//   Σ' re-expressed as log scales + a unit quaternion (symmetric 3×3 eigen-decomposition, proper
//   rotation, eigenvalues floored), SH degree 1–3 rotated by the polar rotation of J, normals (when the
//   cloud has them) by the cofactor cof(J) = det(J)·J⁻ᵀ, normalised, as meshes (apply_mesh.h): finite
//   for a singular J, zero where cof(J)·n = 0.
// Splats the field does not touch (J = I exactly, e.g. no active layer or behind every camera) keep
// their stored scale, quaternion and SH bit for bit.
// Output goes to a separate SplatCloud whose buffers are reused from frame to frame (no reallocation
// when its size already matches); the input is never modified.
#pragma once

#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

struct SplatApplyOptions {
  bool update_covariance = true;  // false: only positions move, scales/rotations are copied
  bool rotate_sh = true;          // false: SH coefficients are copied unrotated (colours may smear)
  // Attributes the field never changes (opacity, DC colour, extras, SH degree) are copied only when
  // true or when the output's size differs; a studio deforming the same input every frame can set it
  // false after the first frame.
  bool copy_static = true;
  double min_eigenvalue_rel = 1e-12;  // eigenvalue floor relative to the largest one (and ≥ 1e-30)
};

// Deforms `input` as seen from view v into `output`. Throws what DeformationField::evaluate throws.
void deform_splats(const DeformationField& field, const FieldView& v, const SplatCloud& input,
                   SplatCloud& output, const SplatApplyOptions& options = {});
SplatCloud deform_splats(const DeformationField& field, const FieldView& v, const SplatCloud& input,
                         const SplatApplyOptions& options = {});

// For renderers that take covariances directly: deformed centres (n × 3) and Σ' as its upper triangle
// (n × 6: xx xy xz yy yz zz), without the eigen-decomposition, in the input's order. Outputs are
// resized. One call prepares a SplatDeformer (sorting the splats, rest covariances) and drops it: for
// frame after frame keep a SplatDeformer (splat_deformer.h) instead.
void deform_splat_covariances(const DeformationField& field, const FieldView& v, const SplatCloud& input,
                              RowMatrix3f& out_positions, std::vector<float>& out_cov6);

// Σ → (log scales, unit quaternion w x y z): eigen-decomposition with a proper rotation (det +1) and
// eigenvalues floored at max(λ_max·min_eigenvalue_rel, 1e-30).
void covariance_to_log_scale_rotation(const Eigen::Matrix3d& sigma, double min_eigenvalue_rel,
                                      Eigen::Vector3f& log_scale, Eigen::Vector4f& quat_wxyz);

}  // namespace anamorph
