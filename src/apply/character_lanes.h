// The 8-lane per-frame kernel of CharacterMeshDeformer (anamorph/apply/character_field.h, docs/design.md
// §23, "Float hot path"): per block of the group's field evaluation, D ← S_g⁻¹·f and J ← L⁻¹·J_f·L·J in
// lanes, and after the last group the skinning S(t)·D with the normal from cof(A(t)·J). Internal to the
// apply module (it lives under src/).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace anamorph::detail {

constexpr size_t kInverseRecord = 13;  // S_g⁻¹ (3×4 row-major) and the left-alone flag
constexpr size_t kJointRecord = 16;    // a joint's skinning matrix at `now`: 3×4 row-major, 4 zeros

// What one pass of the kernel reads and writes (pointers into the deformer's tables; null = absent).
struct LaneFrame {
  // Skinning at `now`: the joints' records and the vertices' influences (null joints: not skinned now).
  const float* joints16 = nullptr;
  const uint32_t* influence_start = nullptr;
  const float* influence_w = nullptr;
  const int* influence_j = nullptr;
  // This group's conjugation (null: S_g = I).
  const float* inverse = nullptr;
  const float* forward = nullptr;
  const float* prev_rows = nullptr;     // n × 3, the positions before this group (for left-alone vertices)
  const float* jac_in = nullptr;        // 9 per vertex in 8-lane records: J so far (null: I)
  const float* bind_normals = nullptr;  // 3 per vertex in 8-lane records (null: no normals)
  bool field_jacobians = false;         // jacobians from the field (else: none, or only skinning)
  bool last = true;
  float* out_points = nullptr;   // last: n × 3 rows
  float* out_normals = nullptr;  // last: n × 3 rows, or null
  float* next_rows = nullptr;    // not last: n × 3 rows, D after this group
  float* jac_out = nullptr;      // not last: 9 per vertex in 8-lane records
};

// One block of the field's SoA evaluation (its block sink's arguments: the block's first vertex, its
// count, the SoA stride, the points and the field's Jacobians, or null) through the frame `f`, in the
// vector level simd_level() picks.
void run_lanes(const LaneFrame& f, size_t begin, size_t cnt, size_t stride, const float* p, const float* jf);

// Rows (n × m) into 8-lane records of m elements (the padding zero).
void to_records(const float* rows, size_t n, size_t m, std::vector<float>& out);

}  // namespace anamorph::detail
