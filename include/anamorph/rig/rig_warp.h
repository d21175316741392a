// The rig's 2D deformation φ as an anamorph::Warp2D: the piecewise-affine map of the rest mesh onto
// the deformed (skinned) mesh, continued continuously everywhere in R².
//
// Inside a rig triangle t, φ(q) = A_t q + b_t and Dφ = A_t (exact barycentric interpolation of the
// skinned vertices). Outside the silhouette (and in its holes) φ is the piecewise-linear interpolation
// over the rig's skirt triangulation, whose extra vertices (the box around the image) move with the
// displacement of their nearest silhouette boundary vertex; beyond the box, φ(q) = φ(p) + (q − p) with
// p the closest point of the box, i.e. far away φ is a translation by the displacement of the nearest
// boundary. φ is continuous everywhere (no jumps at the silhouette, at holes or at the box).
// Point location is O(1): a uniform grid over the box lists the triangles overlapping each cell.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <new>
#include <vector>

#include "anamorph/core/warp2d.h"
#include "anamorph/rig/rig.h"

namespace anamorph {

struct RigWarpOptions {
  double cell_px = 1.0;        // side of a point-location grid cell, px (> 0)
  bool parallel_batch = true;  // map_batch splits large batches over TBB workers
  // Compact 16-bit location tables (fast, ≈ 4 bytes per cell), used when the rig has fewer than
  // 65,534 triangles; false, or a larger rig: the general CSR tables (any size, ≈ 3× the memory).
  bool compact_tables = true;
};

class RigWarp final : public Warp2D {
 public:
  // Builds the location grid for rig.mesh and the pose for rig.handles. Throws InputError for a
  // rig without a skirt or with an invalid option.
  explicit RigWarp(const Rig& rig, const RigWarpOptions& options = {});

  // Re-poses with the rig's current handle transforms (same mesh as at construction; the number of
  // handles and the weights may have changed). Cheap: O(#V·#H + #F).
  void set_pose(const Rig& rig);

  Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const override;
  void map_batch(const double* q, size_t n, double* out, double* jac) const override;
  // Float structure-of-arrays path (the field's hot loop): the same map from float tables, one cell
  // load and one 32-byte map record per point where the cell lies in a single triangle; the points
  // that need a test or a sub-cell lookup are listed and done 8 at a time.
  void displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                          size_t jac_stride) const override;

  // Index of the triangle containing q: [0, #F) a rig triangle, [#F, #F + #T) a skirt triangle,
  // −1 outside the skirt box.
  int locate(const Eigen::Vector2d& q) const;
  int num_rig_triangles() const { return num_rig_; }
  size_t grid_cells() const { return static_cast<size_t>(nx_) * static_cast<size_t>(ny_); }
  double mean_candidates() const;  // average triangles per grid cell
  size_t memory_bytes() const;     // everything the warp holds (tables, mesh, pose)
  // All triangles (rig then skirt) as indices into rest_points()/deformed_points(): mesh vertices
  // then skirt points, #V + #S rows, px.
  const Eigen::MatrixX3i& all_triangles() const { return tris_; }
  const Eigen::MatrixX2d& rest_points() const { return rest_; }
  const Eigen::MatrixX2d& deformed_points() const { return deformed_; }

 private:
  struct Tri {
    double px, py;    // rest vertex 0
    double g1x, g1y;  // ∇λ1
    double g2x, g2y;  // ∇λ2
    double ox, oy;    // deformed vertex 0
    double d1x, d1y;  // deformed vertex 1 − vertex 0
    double d2x, d2y;  // deformed vertex 2 − vertex 0
  };
  size_t cell_of(double x, double y) const;
  int find(double x, double y, double& l1, double& l2) const;
  void candidates(size_t cell, int* buf, const int*& begin, const int*& end) const;
  void eval_inside(double x, double y, double* out, double* jac) const;
  void eval(double x, double y, double* out, double* jac) const;

  RigWarpOptions options_;
  int num_rig_ = 0;
  Eigen::MatrixX3i tris_;          // all triangles: rig then skirt, indices into rest_
  Eigen::MatrixX2d rest_;          // mesh vertices then skirt points
  Eigen::MatrixX2d deformed_;      // their images under the current pose
  std::vector<int> skirt_anchor_;  // per skirt point: the boundary mesh vertex it follows
  std::vector<Tri> tri_;
  double x0_ = 0, y0_ = 0, x1_ = 0, y1_ = 0, inv_cell_ = 1;
  int nx_ = 0, ny_ = 0;
  // Large rigs only (65,534 triangles or more, or too many crowded cells): CSR lists of the triangles
  // overlapping each cell, and the cell's only triangle (−1 when it has several).
  std::vector<int> cell_start_, cell_tris_;
  std::vector<int> cell_;
  double mean_candidates_ = 0;
  // Compact tables (rigs with fewer than 65,534 triangles), used by every path. Per cell one 32-bit
  // word: two 16-bit triangle ids (the second 0xFFFF for a single triangle), or 0xFFFF and the index
  // of a quad_ record. A quad record (32 bytes) holds the cell's candidates (3–8 ids, most-covering
  // first, unused ones 0xFFFF — a vertex's cell overlaps all its triangles; or 0xFFFE, a 32-bit
  // offset into crowded_ and a count, for the rare cells with more), then one byte per 0.25-px
  // sub-cell (4 × 4): the positions in that list (4 bits each, 0xF none) of the one or two candidates
  // overlapping the sub-cell, or 0xFF (use the whole list). With them the float path tests at most two
  // triangles for 99 % of the points. Per triangle two 8-float records for the float path, in the two
  // halves of rec_f_: the map (rest vertex 0 p0, A − I row-major, φ(p0) − p0) and the containment test
  // (p0 again, ∇λ1, ∇λ2, 2 unused). A 400×400 rig
  // (a 600×600-cell box with the skirt) holds ≈ 3.0 MB in all.
  template <class T>
  struct LineAligned {  // 64-byte aligned storage (copies of the warp stay aligned)
    using value_type = T;
    LineAligned() = default;
    template <class U>
    LineAligned(const LineAligned<U>&) {}
    T* allocate(size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{64})); }
    void deallocate(T* p, size_t) { ::operator delete(p, std::align_val_t{64}); }
    friend bool operator==(const LineAligned&, const LineAligned&) { return true; }
  };
  std::vector<float, LineAligned<float>> rec_f_;
  std::vector<uint32_t> pair_;
  std::vector<uint16_t> quad_;
  std::vector<int> crowded_;
  float fx0_ = 0, fy0_ = 0, fx1_ = 0, fy1_ = 0, finv_cell_ = 1;
};

}  // namespace anamorph
