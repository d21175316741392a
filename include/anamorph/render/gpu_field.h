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
#include <vector>

#include "anamorph/field/field_gpu_data.h"

namespace anamorph {

constexpr int kGpuCharacterMaxGroups = 16;  // a character's layer groups in one pass (field.glsl)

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

  // Skinned characters (anamorph/apply/character_field.h's CharacterMeshDeformer in one pass: the field
  // per layer group conjugated by the vertex's blended skinning transform at the group's authoring pose,
  // then skinning at the current time; field.glsl's ANAMORPH_FIELD_CHARACTER entry).
  // A bind-space mesh uploaded once: n points and normals (n × 3; normals may be null), and n × 8 joint
  // indices and weights (both null: an unskinned mesh). Returns its id for deform_character.
  size_t add_character_mesh(const float* positions, const float* normals, const int* joints,
                            const float* weights, size_t n);
  // The joints for the next passes: `joints` skinning matrices (3×4 row-major, 12 floats each) now, and
  // per layer group at its authoring pose. InputError for more than kGpuCharacterMaxGroups groups or
  // more joints than a texture row holds (GL_MAX_TEXTURE_SIZE / 3).
  void set_character_pose(int joints, const float* now, const std::vector<const float*>& groups);
  // Runs the pass over mesh `id` for the current view (set_view): group g acts with the view's layers
  // [ranges[g].first, ranges[g].second); identity[g] != 0 where S_g = I on this mesh (no conjugation).
  // Reads back the posed, deformed points and the cofactor normals (out_normals may be null).
  void deform_character(size_t id, const std::vector<std::pair<int, int>>& ranges,
                        const std::vector<char>& identity, float* out_positions, float* out_normals);

  // GL timer query around each pass (waits for the result: for benchmarks). Off by default.
  void set_timing(bool on);
  double last_pass_ms() const;  // GPU time of the last pass with timing on, else 0

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace anamorph
