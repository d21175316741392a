// The CPU side of splat rendering (no GL): covariances computed once per upload (and per geometry
// update of a deformed cloud), culling per frame, and a plain reference of the per-splat projection
// that the GPU pass performs (for tests and for anyone who needs a splat's screen footprint).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/model/model.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

// Reference constants of the 3DGS rasteriser.
constexpr float kSplatNearZ = 0.2f;          // means at camera z ≤ this are culled
constexpr float kSplatLowPass = 0.3f;        // px², added to the diagonal of Σ₂
constexpr float kSplatMaxAlpha = 0.99f;      // α is clamped to this
constexpr float kSplatMinAlpha = 1.f / 255;  // fragments below are discarded
constexpr float kSplatFrustumClamp = 1.3f;   // J is evaluated with x/z, y/z clamped to 1.3× the frustum

// Per-splat data derived once per upload. Invalid splats (any non-finite position, log scale,
// rotation, opacity logit or SH coefficient) get NaN in cov6[6i] and extent[i] and are never drawn.
struct SplatUploadData {
  std::vector<float> cov6;     // 6 per splat: Σ upper triangle xx, xy, xz, yy, yz, zz (world units²)
  std::vector<float> extent;   // per splat: largest scale σ_max (world units), bounds the footprint
  std::vector<float> opacity;  // per splat: sigmoid(logit); 0 when the attributes are invalid
  // Per splat: 1 when the opacity logit (NaN), DC or higher-order SH is non-finite. Geometry updates
  // keep these splats invalid; a splat invalid only by its geometry becomes valid again when an
  // update gives it finite geometry.
  std::vector<uint8_t> attributes_invalid;
  size_t invalid = 0;  // number of invalid splats
};
SplatUploadData prepare_splats(const SplatCloud& splats);

// Replaces the geometry of prepared splats: the CPU part of Renderer::update_splat_geometry.
// positions: n × 3 centres (world), cov6: n × 6 covariances (upper triangle as SplatUploadData::cov6),
// sh_rotation_wxyz: n × 4 quaternions or null (only checked for finiteness here). data must hold n
// splats (prepare_splats of the uploaded cloud), else InputError. Rewrites data.cov6, data.extent
// (here an upper bound of σ_max from the covariance's trace and deviatoric norm: exact for spheres
// and needles (two equal small axes), at most 15.5% above for flat disks, so culling stays
// conservative) and data.invalid;
// copies the positions into out_positions and sets out_bounds to the valid splats' centres. A splat
// is invalid when any of its values is non-finite or its attributes were invalid at preparation.
// Parallel (TBB); allocates nothing when out_positions already has n rows.
void update_splat_geometry_data(const float* positions, const float* cov6, const float* sh_rotation_wxyz,
                                size_t n, SplatUploadData& data, RowMatrix3f& out_positions,
                                Bounds& out_bounds);

// Culls splats for one camera and returns those left, with their camera depths (unsorted).
// A splat is kept when its data is valid, its mean's camera z lies in [max(z_min, kSplatNearZ),
// z_max], and a conservative bound of its screen footprint meets the image.
struct SplatCullResult {
  std::vector<uint32_t> ids;
  std::vector<float> depths;  // camera z of ids[k]
};
// positions: N × 3 splat means (world), data: prepare_splats() of the same cloud.
void cull_splats(const RowMatrix3f& positions, const SplatUploadData& data, const Camera& camera, float z_min,
                 float z_max, SplatCullResult& out);

// Splats binned into square screen tiles for the tiled (compute) rasteriser. For each tile, the
// entries are indices k into the sorted id array, ascending (so: back to front), of every splat whose
// α ≥ 1/255 ellipse's bounding box (plus 1 px) meets the tile.
struct TileBins {
  int tile_size = 16;
  int tiles_x = 0, tiles_y = 0;
  std::vector<uint32_t> offsets;  // tiles_x·tiles_y + 1: entries of tile t are [offsets[t], offsets[t+1])
  std::vector<uint32_t> entries;
};
// sorted_ids: splat ids (e.g. cull_splats + sort_by_depth). Tiles are row-major from the image's top
// left. Throws InputError if more than max_entries entries would be needed (huge splats).
void bin_splats(const RowMatrix3f& positions, const SplatUploadData& data, const Camera& camera,
                const std::vector<uint32_t>& sorted_ids, int tile_size, TileBins& out,
                size_t max_entries = size_t{1} << 28);

// The screen footprint of one splat, as drawn (reference implementation of the GPU pass).
struct ProjectedSplat {
  bool visible = false;          // false: culled (behind, degenerate, transparent) — other fields unset
  Eigen::Vector2f center;        // px, image coordinates (camera.project(μ))
  float depth = 0;               // camera z of the mean
  Eigen::Matrix2f cov2d;         // Σ₂ including the low-pass, px²
  Eigen::Matrix2f conic;         // Σ₂⁻¹
  float opacity = 0;             // sigmoid(logit)
  Eigen::Vector3f color;         // SH colour along (μ − eye)/|μ − eye| (or Rᵀ of it), + 0.5, ≥ 0
  int radius = 0;                // ceil(3·sqrt(λmax(Σ₂))), px, as the reference
  Eigen::Vector2f axis0, axis1;  // half-axes of the drawn rectangle (px): ±axis0 ± axis1 around center
};
ProjectedSplat project_splat(const SplatCloud& splats, size_t i, const Camera& camera);
// The same with an SH frame rotation R given as a quaternion (w, x, y, z), as the GPU pass applies
// after Renderer::update_splat_geometry: the colour is evaluated along Rᵀd instead of d, which equals
// the colour of the splat whose SH coefficients were rotated by R. The quaternion is normalised (a
// zero one means no rotation); a non-finite one makes the splat invalid (not visible).
ProjectedSplat project_splat(const SplatCloud& splats, size_t i, const Camera& camera,
                             const Eigen::Vector4f& sh_rotation_wxyz);
// Rᵀd for the rotation R of the quaternion q = (w, x, y, z) (normalised; zero: d), re-normalised:
// the direction the SH of a splat with SH frame rotation q are evaluated along (CPU mirror of the shader).
Eigen::Vector3f sh_frame_direction(const Eigen::Vector4f& q_wxyz, const Eigen::Vector3f& d);

// Factor k such that o·exp(−½k²) = 1/255: the ellipse dᵀΣ₂⁻¹d ≤ k² holds all fragments with
// α ≥ 1/255. Returns 0 when o < 1/255 (nothing visible).
float splat_extent_sigmas(float opacity);

}  // namespace anamorph
