// The deformation field evaluated on the GPU: render/shaders/field.glsl run as a transform-feedback
// vertex pass over the rest splats (or mesh vertices), writing μ', Σ' = JΣJᵀ and the SH frame
// rotation per splat into GL buffers, with no CPU field. The tables come from pack_field_gpu
// (anamorph/field/field_gpu_data.h); per view only the acting layers and weights are set
// (field_gpu_view). The CPU reference is DeformationField / SplatDeformer; tests compare the two.
//
// Needs a current GL 4.5 context (the renderer's). Float precision throughout, as the CPU float path.
#pragma once

#include <cstddef>
#include <memory>
#include <utility>

#include "anamorph/field/field_gpu_data.h"

namespace anamorph {

class GpuField {
 public:
  GpuField();  // compiles the programs; throws anamorph::Error without a usable GL 4.5 context
  ~GpuField();
  GpuField(const GpuField&) = delete;
  GpuField& operator=(const GpuField&) = delete;

  // Uploads the packed field (replacing the last one). Throws InputError when a table has more rows
  // than GL_MAX_TEXTURE_SIZE (naming the table and the limit).
  void set_field(const FieldGpuData& data);
  // Re-uploads rows [first_row, last_row] of tri_map (repack_layer_maps' result) after a re-pose.
  void update_layer_maps(const FieldGpuData& data, std::pair<int, int> rows);
  // The view: acting layers and weights (≤ kFieldGpuMaxActive). Throws InputError for a layer index
  // outside the uploaded field.
  void set_view(const FieldGpuView& view);

  // Splats: the rest centres (n × 3, world) and covariances (n × 6: xx xy xz yy yz zz), uploaded once.
  void set_splats(const float* positions, const float* cov6, size_t n);
  size_t splat_count() const;
  // Runs the pass for the current view; the results stay in the buffers below (n × 3, n × 6 and n × 4
  // floats: μ', Σ', the quaternion w x y z of the polar rotation of J).
  void deform_splats();
  unsigned int positions_buffer() const;
  unsigned int covariances_buffer() const;
  unsigned int rotations_buffer() const;
  // Reads the last pass's results back (any pointer may be null).
  void read_splats(float* positions, float* cov6, float* rotations) const;

  // Mesh vertices: uploads n points (n × 3) and normals (n × 3, or null: none), runs the pass, reads
  // back f_v(p) and the normalised cofactor normals cof(J)·n (out_normals may be null).
  void deform_points(const float* positions, const float* normals, size_t n, float* out_positions,
                     float* out_normals);

  // GL timer query around each pass (waits for the result: for benchmarks). Off by default.
  void set_timing(bool on);
  double last_pass_ms() const;  // GPU time of the last pass with timing on, else 0

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace anamorph
