// The rig warp's point location (internal to anamorph::rig; the concept and its math are in
// anamorph/rig/rig_warp.h): a uniform grid over the skirt box whose cells name the triangles that
// overlap them, the per-triangle data the lookups read, and the double-precision lookup. The float
// lookups of RigWarp::displacement_batch read the same tables (rig/rig_warp_float.cpp).
//
// The tables, in one of two formats chosen once at construction:
//  - Compact (rigs with fewer than 65,534 triangles and at most 65,535 cells of three or more
//    candidates; ≈ 4 bytes per cell): per cell one 32-bit word, `pair_`: two 16-bit triangle ids
//    (the second kNoId for a single triangle), or kNoId and the index of a 32-byte `quad_` record.
//    A record holds the cell's candidates (3–8 ids, most-covering first, unused ones kNoId — a
//    vertex's cell overlaps all its triangles; or kCrowdedId, a 32-bit offset into `crowded_` and a
//    count, for the rare cells with more), then one byte per sub-cell (kSub × kSub): the positions in
//    that list (4 bits each, 0xF none) of the one or two candidates overlapping the sub-cell, or 0xFF
//    (use the whole list). With them the float path tests at most two triangles for 99 % of the
//    points.
//  - General (larger rigs, or RigWarpOptions::compact_tables = false; ≈ 3× the memory): CSR lists
//    of the triangles overlapping each cell (`cell_start_`, `cell_tris_`) and each cell's only
//    triangle (`cell_`, −1 when it has several). The float path then goes through double.
// Compact tables also carry two 8-float records per triangle for the float path, in the two halves
// of `rec_f_`: the map (rest vertex 0 p0, A − I row-major, φ(p0) − p0) and the containment test (p0
// again, ∇λ1, ∇λ2, 2 unused). A 400×400 rig (a 600×600-cell box with the skirt) holds ≈ 3.0 MB.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <vector>

#include "anamorph/rig/rig_warp.h"

namespace anamorph::detail {

constexpr int kQuad = 8;  // candidate ids per quad_ record
constexpr int kSub = 4;   // a record's cell is split kSub × kSub for the float path
constexpr int kSubWords = kSub * kSub;
constexpr int kQuadStride =
    kQuad + kSubWords / 2;               // uint16 per record (32 bytes): ids, then a byte per sub-cell
constexpr uint16_t kNoId = 0xFFFF;       // no triangle (and: the cell word names a record)
constexpr uint16_t kCrowdedId = 0xFFFE;  // first id of a record whose list is in crowded_

// One triangle of the rig or the skirt: rest vertex 0, the barycentric gradients (NaN for a
// degenerate skirt sliver, which never contains anything), and — set by the pose — deformed
// vertex 0 and the deformed edges from it.
struct RigTriangle {
  double px, py;    // rest vertex 0
  double g1x, g1y;  // ∇λ1
  double g2x, g2y;  // ∇λ2
  double ox, oy;    // deformed vertex 0
  double d1x, d1y;  // deformed vertex 1 − vertex 0
  double d2x, d2y;  // deformed vertex 2 − vertex 0
};

// 64-byte aligned storage (copies stay aligned): the float path's records are read in aligned halves.
template <class T>
struct LineAligned {
  using value_type = T;
  LineAligned() = default;
  template <class U>
  LineAligned(const LineAligned<U>&) {}
  T* allocate(size_t n) { return static_cast<T*>(::operator new (n * sizeof(T), std::align_val_t{64})); }
  void deallocate(T* p, size_t) { ::operator delete (p, std::align_val_t{64}); }
  friend bool operator==(const LineAligned&, const LineAligned&) { return true; }
};

// The compact tables as the float lookups read them.
struct FloatTables {
  const float* map;   // 8 floats per triangle: p0, A − I, φ(p0) − p0
  const float* test;  // 8 floats per triangle: p0, ∇λ1, ∇λ2
  const uint32_t* pairs;
  const uint16_t* quad;
  const int* crowded;
  float x0, y0, x1, y1, inv_cell;
  int nx, ny;
};

class PointLocation {
 public:
  // Builds the tables for triangles `tris` (rows of indices into `rest`, px) over the box
  // [box[0], box[2]] × [box[1], box[3]]. Throws InputError for a grid of more than 64M cells.
  PointLocation(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest, const Eigen::Vector4d& box,
                const RigWarpOptions& options);

  // The deformed side of every triangle from the deformed points (rows as `rest`), and the float records.
  // still (optional, one entry per triangle): triangles whose three vertices are exactly at rest; their
  // map is stored as the exact identity (zero displacement, A − I = 0), not as a rounded affine map.
  void set_pose(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& deformed,
                const std::vector<uint8_t>* still = nullptr);
  bool still(size_t t) const { return !still_.empty() && still_[t] != 0; }

  // The triangle containing (x, y) (inside the box) with its barycentric λ1, λ2; in a numerical gap
  // the candidate nearest to containing it; −1 where the cell has none (cannot happen for a box
  // covered by the skirt).
  int find(double x, double y, double& l1, double& l2) const;
  size_t cell_of(double x, double y) const;
  const RigTriangle& triangle(size_t t) const { return tri_[t]; }
  size_t num_triangles() const { return tri_.size(); }

  bool compact() const { return !pair_.empty(); }
  FloatTables float_tables() const;  // compact tables only
  // For prefetching: the cell words (compact), else `cell_` as 32-bit words; and the mask of the
  // word's first triangle id.
  const uint32_t* cell_words() const;
  uint32_t cell_word_mask() const { return compact() ? 0xFFFFu : 0xFFFFFFFFu; }

  double x0() const { return x0_; }
  double y0() const { return y0_; }
  double x1() const { return x1_; }
  double y1() const { return y1_; }
  size_t grid_cells() const { return static_cast<size_t>(nx_) * static_cast<size_t>(ny_); }
  double mean_candidates() const { return mean_candidates_; }
  size_t memory_bytes() const;

 private:
  // Construction, in order.
  void make_triangles(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest);
  void make_grid(const Eigen::Vector4d& box, double cell_px);
  void list_cells(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest);
  int valid_candidates(size_t c, uint16_t* ids) const;
  bool fits_compact(const RigWarpOptions& options) const;
  std::vector<size_t> encode_compact(double cell_px);
  void order_by_coverage(size_t c, double cell_px, uint16_t* ids, int k) const;
  void fill_subcells(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest,
                     const std::vector<size_t>& quad_cells, double cell_px);
  void fill_subcell_bytes(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest, size_t c, uint16_t* rec,
                          double cell_px) const;
  void keep_general();
  void write_float_records();

  void candidates(size_t cell, int* buf, const int*& begin, const int*& end) const;

  std::vector<RigTriangle> tri_;
  std::vector<uint8_t> still_;  // per triangle: exactly at rest (empty: none is flagged)
  double x0_ = 0, y0_ = 0, x1_ = 0, y1_ = 0, inv_cell_ = 1;
  int nx_ = 0, ny_ = 0;
  double mean_candidates_ = 0;
  // General tables (emptied when compact).
  std::vector<int> cell_start_, cell_tris_;
  std::vector<int> cell_;
  // Compact tables (empty when general).
  std::vector<uint32_t> pair_;
  std::vector<uint16_t> quad_;
  std::vector<int> crowded_;
  std::vector<float, LineAligned<float>> rec_f_;
  float fx0_ = 0, fy0_ = 0, fx1_ = 0, fy1_ = 0, finv_cell_ = 1;
};

// ------------------------------------------------------------------ inline lookups (RigWarp::map)

// The cell index of grid coordinate v (in cells) on an axis of n cells, clamped to [0, n − 1] before
// the conversion to int (a coordinate beyond int's range, or NaN, has no defined conversion).
inline int clamped_cell(double v, int n) {
  if (!(v > 0.0)) return 0;  // also NaN
  return v < static_cast<double>(n - 1) ? static_cast<int>(v) : n - 1;
}

inline size_t PointLocation::cell_of(double x, double y) const {
  const int i = clamped_cell((x - x0_) * inv_cell_, nx_), j = clamped_cell((y - y0_) * inv_cell_, ny_);
  return static_cast<size_t>(j) * nx_ + i;
}

// The candidate triangles of cell c: [begin, end), in buf (≥ kQuad ints) or in the tables.
inline void PointLocation::candidates(size_t c, int* buf, const int*& begin, const int*& end) const {
  if (pair_.empty()) {
    begin = cell_tris_.data() + cell_start_[c];
    end = cell_tris_.data() + cell_start_[c + 1];
    return;
  }
  const uint32_t e = pair_[c];
  begin = buf;
  if ((e & 0xFFFFu) != kNoId) {
    buf[0] = static_cast<int>(e & 0xFFFFu);
    end = buf + ((e >> 16) != kNoId ? (buf[1] = static_cast<int>(e >> 16), 2) : 1);
    return;
  }
  const uint16_t* q = quad_.data() + kQuadStride * static_cast<size_t>(e >> 16);
  if (q[0] == kCrowdedId) {
    begin = crowded_.data() + (uint32_t{q[1]} | (uint32_t{q[2]} << 16));
    end = begin + q[3];
    return;
  }
  int k = 0;
  while (k < kQuad && q[k] != kNoId) buf[k] = q[k], ++k;
  end = buf + k;
}

inline int PointLocation::find(double x, double y, double& l1, double& l2) const {
  const size_t c = cell_of(x, y);
  int buf[kQuad];
  const int *it, *end;
  if (!pair_.empty() || cell_[c] < 0) {
    candidates(c, buf, it, end);
  } else {
    buf[0] = cell_[c];
    it = buf;
    end = buf + 1;
  }
  if (end - it == 1) {  // the cell lies inside this triangle
    const RigTriangle& T = tri_[static_cast<size_t>(*it)];
    const double dx = x - T.px, dy = y - T.py;
    l1 = T.g1x * dx + T.g1y * dy;
    l2 = T.g2x * dx + T.g2y * dy;
    return *it;
  }
  int best = -1;
  double best_min = -std::numeric_limits<double>::infinity();
  for (; it != end; ++it) {
    const RigTriangle& T = tri_[static_cast<size_t>(*it)];
    const double dx = x - T.px, dy = y - T.py;
    const double a = T.g1x * dx + T.g1y * dy, b = T.g2x * dx + T.g2y * dy;
    const double mn = std::min(std::min(a, b), 1.0 - a - b);
    if (mn >= -1e-12) {
      l1 = a;
      l2 = b;
      return *it;
    }
    if (mn > best_min) {
      best_min = mn;
      best = *it;
      l1 = a;
      l2 = b;
    }
  }
  return best;
}

}  // namespace anamorph::detail
