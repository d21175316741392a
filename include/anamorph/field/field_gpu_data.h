// A deformation field packed into flat, texel-friendly arrays for evaluation in a shader (the GL 4.5
// renderer's GPU field pass and a WebGL2 player share this layout and render/shaders/field.glsl).
// GL-free: this only builds the arrays; uploading them is the renderer's (or a web page's) business.
//
// Four 2D tables, each `width` texels wide (a power of two ≤ 4096; texel i at (i mod width, i / width)):
//   layers   RGBA32F, 8 texels per field layer (all layers, disabled ones too, in field order):
//            0–2: rows of the camera's R (world → camera) with fx, fy, cx in .w; 3: t with cy;
//            4: the triangulation's box (a rig's skirt box) x0 y0 x1 y1 (px); 5: 1/cell, min_depth,
//            1/min_depth_falloff, range mode (0 none, 1 hard cut, 2 smooth); 6: near, far, near − falloff,
//            far + falloff; 7: 1/falloff, 0, 0, 0.
//            A turn layer (FieldLayer::turn, anamorph/field/turn_layer.h) has no triangles and its own
//            record: 0–2: rows of the box frame F with the pivot's x, y, z in .w; 3: box centre,
//            falloff²; 4: box half extents, 1/falloff; 5: axis a (the fixed axis, else +Y), 3 (the
//            kind, where a rig layer keeps its range mode 0–2); 6: a_p = (−cos θ_k, 0, sin θ_k), 1 for a
//            fixed axis else 0; 7: zeros. Its angles are per view (FieldGpuView::turn).
//   uints    R32UI: per layer a header of 8 words at 8·layer (cell base, index base, triangle base,
//            nx, ny, triangle count, 0, 0), then each layer's grid: nx·ny + 1 cell offsets (relative
//            to the index base) and the candidate lists (triangle ids local to the layer).
//   tri_rest RGBA32F, 2 texels per triangle (all layers' triangles, layer by layer; depends only on
//            the rest mesh): (p0.x, p0.y, ∇λ1.x, ∇λ1.y), (∇λ2.x, ∇λ2.y, 0, 0).
//   tri_map  RGBA32F, 2 texels per triangle (the pose): (A00 − 1, A01, A10, A11 − 1), (φ(p0) − p0, 0, 0),
//            so that φ(q) − q = (A − I)(q − p0) + φ(p0) − p0 inside the triangle (a displacement keeps
//            float's precision for the motion, as the CPU's float path does).
// The layers' warps come as AffineTriangulation (anamorph/core/warp2d.h): any Warp2D that has one
// (Warp2D::affine_triangulation: RigWarp and GridAffineWarp) runs on the GPU, others do not. The grid is
// uniform over the triangulation's box, cells of `cell_px`; a cell lists every non-degenerate triangle
// (for a rig: rig and skirt) that overlaps it. Beyond the box φ(q) = φ(p) + (q − p), p the closest box
// point. Re-posing a rig changes only its layer's tri_map rows (repack_layer_maps).
//
// Per view, the CPU computes which layers act and their weights (field_gpu_view): the shader's uniforms.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/warp2d.h"
#include "anamorph/field/deformation_field.h"

namespace anamorph {

struct FieldGpuOptions {
  int width = 4096;      // texels per table row: a power of two in [64, 4096] (WebGL2 limits)
  double cell_px = 2.0;  // side of a location grid cell, px (> 0); smaller: fewer candidates, bigger tables
};

struct FieldGpuLayerInfo {
  size_t tri_begin = 0, tri_count = 0;  // the layer's triangles in tri_rest / tri_map (triangles, not texels)
  int nx = 0, ny = 0;                   // its grid
  size_t cells_begin = 0, index_begin = 0, index_count = 0;  // its words in `uints`
};

struct FieldGpuData {
  int width = 4096;
  int width_log2 = 12;
  std::vector<float> layers;            // RGBA32F texels (4 floats each), padded to whole rows
  std::vector<uint32_t> uints;          // R32UI texels, padded to whole rows
  std::vector<float> tri_rest;          // RGBA32F texels, padded to whole rows
  std::vector<float> tri_map;           // RGBA32F texels, padded to whole rows
  std::vector<FieldGpuLayerInfo> info;  // per field layer
  double cell_px = 2.0;

  size_t layer_count() const { return info.size(); }
  // Rows of each table (its height as a texture).
  int layer_rows() const { return static_cast<int>(layers.size() / 4 / static_cast<size_t>(width)); }
  int uint_rows() const { return static_cast<int>(uints.size() / static_cast<size_t>(width)); }
  int tri_rows() const { return static_cast<int>(tri_rest.size() / 4 / static_cast<size_t>(width)); }
  size_t bytes() const { return 4 * (layers.size() + uints.size() + tri_rest.size() + tri_map.size()); }
};

// Packs every layer of the field (every layer is a turn layer or its warp has an affine triangulation:
// InputError naming the layer otherwise, for a turn layer in the VDG blend mode, and for bad options or
// a grid of more than 64M cells).
FieldGpuData pack_field_gpu(const DeformationField& field, const FieldGpuOptions& options = {});
// Whether pack_field_gpu accepts the field (every layer is a turn layer or its warp has an affine
// triangulation; no turn layer in the VDG blend mode).
bool field_gpu_supported(const DeformationField& field);

// After a layer's warp was re-posed (same rest mesh): rewrites only its triangles' tri_map texels and
// returns the rows [first, last] of tri_map that changed (for a partial texture upload). Throws
// InputError when the layer's triangulation differs in size from the packed one (a turn layer has none:
// re-pack the field when it changes).
std::pair<int, int> repack_layer_maps(FieldGpuData& data, size_t layer, const Warp2D& warp);

// What the shader needs per view: the acting layers in stacking order and their weights (composition:
// B_k(v), 1 for an always-on turn layer; VDG: the barycentric weights), as DeformationField::
// active_layers / weights give them, and per acting layer two drive angles (turn, 2 per layer: a turn
// layer's (α, β) of turn_angles at the view about its target, or (α + β, 0) for a fixed axis; zeros
// for a rig layer).
struct FieldGpuView {
  std::vector<int> layers;
  std::vector<float> weights;
  std::vector<float> turn;
  bool vdg = false;
};
FieldGpuView field_gpu_view(const DeformationField& field, const FieldView& v);

// The most layers one shader pass takes at a view (the uniform arrays' size in field.glsl).
constexpr int kFieldGpuMaxActive = 64;

}  // namespace anamorph
