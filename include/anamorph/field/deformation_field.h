// The view-dependent deformation field f_v (paper Eq. 9–10, corrected in docs/design.md §3) and its hot
// path: N points × n layers evaluated exactly at the current view, with Jacobians.
//
// Composition mode (the paper):  D_0 = p,  D_k = B_k(v)·Φ_k(D_{k−1}) + (1 − B_k(v))·D_{k−1},  f_v = D_n,
//   J_k = B_k·DΦ_k(D_{k−1})·J_{k−1} + (1 − B_k)·J_{k−1}, J_0 = I.
//   Each layer acts on the output of the layers before it, so a layer authored on the already-deformed
//   model composes with them (φ2∘φ1 at a view where both weights are ~1).
// VDG mode (Rademacher 1999, the baseline): f_v(p) = Σ_k w_k(v)·Φ_k(p), every Φ_k on the ORIGINAL p,
//   w = barycentric weights of the key views on the view sphere (ViewTriangulation), Σ w_k = 1.
//   The key views are the enabled layers' views plus identity views, which carry the identity and make
//   an edit fade out: the automatic ones (FieldOptions::vdg_auto_identity_views, on by default: a ring
//   around each key view at 2.5 basis widths, anamorph/field/vdg_identity_views.h) and those set with
//   set_vdg_identity_views. Without any identity view the blend of the nearest edits acts from EVERY
//   view (VDG itself has no fall-off). The weight cutoff does not apply in VDG mode; the basis widths
//   only place the automatic identity views.
//
// Non-finite input points: FieldOptions::nan_policy (default: InputError naming the point index).
// Points behind / too near a layer's camera: that layer is the identity there (LayerDepth gate), so a
// layer may be authored from a camera inside the scene.
// Views: a FieldView (anamorph/field/field_view.h); B_k follows the viewing camera's direction about the
// layer's own target when the view carries the camera's eye. In VDG mode the one direction the key-view
// triangulation is queried with is measured about the first enabled layer's target.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/field_layer.h"
#include "anamorph/field/field_view.h"
#include "anamorph/field/view_triangulation.h"

namespace anamorph {

enum class BlendMode { kComposition, kVdg };
enum class NanPolicy {
  kThrow,        // InputError "point i is not finite"
  kPassThrough,  // the point is returned unchanged (NaN stays NaN), Jacobian identity
};

struct FieldOptions {
  BlendMode mode = BlendMode::kComposition;
  double weight_cutoff = 1e-6;  // layers with B_k(v) below this are skipped entirely (cost nothing)
  NanPolicy nan_policy = NanPolicy::kThrow;
  size_t block_size = 512;              // points per parallel block (1..4096, rounded up to a multiple of 8)
  bool vdg_auto_identity_views = true;  // VDG mode: add identity views around the key views
};

using RowPoints3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

class DeformationField {
 public:
  explicit DeformationField(FieldOptions options = {});

  // Layers, in composition order. add/replace validate the layer (InputError).
  size_t add_layer(FieldLayer layer);
  void replace_layer(size_t index, FieldLayer layer);
  void remove_layer(size_t index);
  void set_layer_enabled(size_t index, bool enabled);
  void clear();
  size_t layer_count() const { return layers_.size(); }
  const FieldLayer& layer(size_t index) const;
  const std::vector<FieldLayer>& layers() const { return layers_; }

  const FieldOptions& options() const { return options_; }
  void set_options(const FieldOptions& options);  // validates
  void set_vdg_identity_views(std::vector<OrbitView> views);
  const std::vector<OrbitView>& vdg_identity_views() const { return identity_views_; }
  // The automatic identity views in use (VDG mode with vdg_auto_identity_views; empty otherwise).
  const std::vector<OrbitView>& vdg_auto_identity_views() const { return auto_identity_views_; }

  // Per-layer blend weights at view v: B_k(v) (composition, 0 for disabled layers) or the VDG
  // barycentric weight of the layer's key view.
  std::vector<double> weights(const FieldView& v) const;
  // Indices of the layers that cost time at v (weight ≥ cutoff, enabled).
  std::vector<size_t> active_layers(const FieldView& v) const;

  // Double-precision reference for one point (world units); jac (3×3) may be null.
  Eigen::Vector3d evaluate_point(const Eigen::Vector3d& p, const FieldView& v, Eigen::Matrix3d* jac) const;

  // Hot path. positions: n × 3 row-major float (world). out_points: n × 3 (may equal positions).
  // out_jacobians: n × 9 row-major 3×3 per point, or null. Parallel over blocks; no per-point allocation.
  void evaluate(const float* positions, size_t n, const FieldView& v, float* out_points,
                float* out_jacobians) const;
  void evaluate(const RowPoints3f& positions, const FieldView& v, RowPoints3f& out_points,
                std::vector<float>* out_jacobians = nullptr) const;

  // Block form for fused consumers (apply): `sink(begin, count, points, jacobians)` is called once per
  // block, concurrently from several threads, with the block's deformed points (count × 3) and
  // Jacobians (count × 9, or null when !with_jacobians), valid only during the call. `identity` is
  // true when no layer acts at v (then points are the input and Jacobians I).
  using BlockSink =
      std::function<void(size_t begin, size_t count, const float* points, const float* jacobians)>;
  void evaluate_blocks(const float* positions, size_t n, const FieldView& v, bool with_jacobians,
                       const BlockSink& sink) const;

  // Structure-of-arrays block form, the fastest (no transposition): `sink(begin, count, stride, points,
  // jacobians)` per block, concurrently, with points as 3 arrays (x, y, z; entry a of component c at
  // points[c·stride + a]) and Jacobians as 9 arrays (row-major J00 … J22 at jacobians[e·stride + a]) or
  // null. Entries [0, count) are the block's points; stride ≥ count is a multiple of 8, and entries
  // [count, ⌈count/8⌉·8) are finite padding (zero points, identity Jacobians), so that 8-lane consumers
  // need no tail loop. Valid only during the call.
  using SoaBlockSink = std::function<void(size_t begin, size_t count, size_t stride, const float* points,
                                          const float* jacobians)>;
  void evaluate_blocks_soa(const float* positions, size_t n, const FieldView& v, bool with_jacobians,
                           const SoaBlockSink& sink) const;

  // Whether the field is exactly the identity at v (no active layer).
  bool is_identity(const FieldView& v) const { return active_layers(v).empty(); }

  // Bytes per layer besides its warp: the FieldLayer record plus the per-evaluation kernel record
  // (the layer's name string beyond short-string size is extra). Independent of the model size;
  // the warp's own memory is the warp's (GridAffineWarp::memory_bytes(), a rig's tables).
  static size_t bytes_per_layer_record();

 private:
  void rebuild_vdg();
  void active_with_weights(const FieldView& v, std::vector<size_t>& idx, std::vector<double>& w) const;

  FieldOptions options_;
  std::vector<FieldLayer> layers_;
  std::vector<OrbitView> identity_views_;
  std::vector<OrbitView> auto_identity_views_;
  ViewTriangulation vdg_;
  std::vector<int> vdg_keys_;  // triangulation index → layer index, or −1 for an identity view
};

}  // namespace anamorph
