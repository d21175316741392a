// The per-frame deformation of a fixed splat cloud for drawing: the hot path of the studio, of
// `render -p` and of turntables (paper §3.3, docs/design.md §4).
//
// Prepared once from a cloud (its centres and rest covariances Σ = R S Sᵀ Rᵀ, kept as structure of
// arrays), then per view v, for every splat with J = Df_v(μ):
//   μ' = f_v(μ),   Σ' = J Σ Jᵀ (upper triangle),   q = the polar rotation of J as a unit quaternion.
// A renderer draws the deformed cloud from these with the ORIGINAL SH coefficients evaluated along Rᵀd
// (Renderer::update_splat_geometry): c'(d) = c(Rᵀd) is exactly what rotating the coefficients gives
// (deform_splats, the bake path), without rewriting 45 floats per splat per frame and without the
// eigen-decomposition of Σ' into scales and a rotation. Everything runs in 8 float lanes (AVX2 + FMA
// when the CPU has them), fused per block with the field's evaluation.
//
// Order: the deformer works on the splats sorted along a 3D Morton (Z-order) curve of their centres,
// so that the splats of a block project close together in every layer's image and the rig's lookup
// tables stay in cache (random order is cache-bound: docs/performance.md). Its outputs come in that order:
// row k is input splat order()[k]. A renderer is given the cloud reordered once (reorder()); the
// depth sort of every frame makes the order irrelevant to the image.
//
// The polar rotation: scaled Newton iterations X ← ½(γX + X⁻ᵀ/γ) (Frobenius scaling) to ~1e-6,
// det J ≤ 0 (a fold-over) through polar_rotation_float's SVD branch, the same rotation as the bake path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

struct DeformedSplatGeometry {
  RowMatrix3f positions;           // n × 3, world
  std::vector<float> cov6;         // n × 6: Σ' xx xy xz yy yz zz (the renderer's layout)
  std::vector<float> sh_rotation;  // n × 4 unit quaternions (w, x, y, z); empty when not requested
  bool identity = false;           // no layer acts at this view: the rest geometry, rotations identity
};

class SplatDeformer {
 public:
  // Copies what the per-frame update needs (centres, rest covariances: 36 bytes per splat). Splats
  // with non-finite scales or rotations get a NaN covariance (a renderer skips them).
  explicit SplatDeformer(const SplatCloud& cloud);

  size_t size() const { return n_; }
  // Row k of every output is input splat order()[k] (a permutation of 0 … n−1).
  const std::vector<uint32_t>& order() const { return order_; }
  // The input cloud in the deformer's order (every per-splat array permuted, extras included).
  SplatCloud reorder(const SplatCloud& cloud) const;

  // Deforms the prepared cloud as seen from v into out (buffers reused when their sizes match).
  // with_sh_rotation = false leaves out.sh_rotation empty (for clouds of SH degree 0).
  // Throws what DeformationField::evaluate throws (e.g. a non-finite centre under NanPolicy::kThrow).
  void update(const DeformationField& field, const FieldView& v, DeformedSplatGeometry& out,
              bool with_sh_rotation = true) const;

  // The rest covariance of output row k (input splat order()[k]; upper triangle, 6 floats).
  void rest_covariance(size_t i, float* cov6) const;

 private:
  size_t n_ = 0;
  std::vector<uint32_t> order_;
  std::vector<float> positions_;  // n × 3 in output order (the field reads AoS centres)
  std::vector<float> cov_;        // 6 arrays of n (+ 8 padding) floats: xx, xy, xz, yy, yz, zz
  size_t stride_ = 0;             // n rounded up to a multiple of 8, plus 8
};

}  // namespace anamorph
