// The rig's 2D deformation φ as an anamorph::Warp2D: the piecewise-affine map of the rest mesh onto
// the deformed (skinned) mesh, continued continuously everywhere in R².
//
// Inside a rig triangle t, φ(q) = A_t q + b_t and Dφ = A_t (exact barycentric interpolation of the
// skinned vertices). Outside the silhouette (and in its holes) φ is the piecewise-linear interpolation
// over the rig's skirt triangulation, whose extra vertices (the box around the image) move with the
// displacement of their nearest silhouette boundary vertex; beyond the box, φ(q) = φ(p) + (q − p) with
// p the closest point of the box, i.e. far away φ is a translation by the displacement of the nearest
// boundary. φ is continuous everywhere (no jumps at the silhouette, at holes or at the box).
// A rig cut to a region (silhouette.region) keeps every skirt point at rest instead: its mesh vertices
// on the region's border are fixed by the weights (anamorph/rig/rig.h), so φ is the identity outside
// the region, exactly (triangles whose vertices are all at rest are evaluated as q itself, in double
// and float), and continuous across the region's border.
// Point location is O(1): a uniform grid over the box lists the triangles overlapping each cell (its
// tables are private: src/rig/point_location.h).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <vector>

#include "anamorph/core/warp2d.h"
#include "anamorph/rig/rig.h"

namespace anamorph {

namespace detail {
class PointLocation;
}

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
  RigWarp(const RigWarp& other);      // deep copy of the tables
  RigWarp(RigWarp&& other) noexcept;  // leaves `other` only fit to be assigned to or destroyed
  RigWarp& operator=(const RigWarp& other);
  RigWarp& operator=(RigWarp&& other) noexcept;
  ~RigWarp() override;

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
  // Its rig and skirt triangles (all_triangles, rest_points, deformed_points) with the bounds of the
  // rest points (which include the skirt box's corners) as the box: the GPU field runs it.
  bool affine_triangulation(AffineTriangulation* out) const override;

  // Index of the triangle containing q: [0, #F) a rig triangle, [#F, #F + #T) a skirt triangle,
  // −1 outside the skirt box.
  int locate(const Eigen::Vector2d& q) const;
  int num_rig_triangles() const { return num_rig_; }
  size_t grid_cells() const;
  double mean_candidates() const;  // average triangles per grid cell
  size_t memory_bytes() const;     // everything the warp holds (tables, mesh, pose)
  // All triangles (rig then skirt) as indices into rest_points()/deformed_points(): mesh vertices
  // then skirt points, #V + #S rows, px.
  const Eigen::MatrixX3i& all_triangles() const { return tris_; }
  const Eigen::MatrixX2d& rest_points() const { return rest_; }
  const Eigen::MatrixX2d& deformed_points() const { return deformed_; }

 private:
  int eval_inside(double x, double y, double* out, double* jac) const;  // returns the triangle
  void eval(double x, double y, double* out, double* jac) const;

  RigWarpOptions options_;
  int num_rig_ = 0;
  Eigen::MatrixX3i tris_;          // all triangles: rig then skirt, indices into rest_
  Eigen::MatrixX2d rest_;          // mesh vertices then skirt points
  Eigen::MatrixX2d deformed_;      // their images under the current pose
  std::vector<int> skirt_anchor_;  // per skirt point: the boundary mesh vertex it follows (−1: fixed)
  bool fixed_skirt_ = false;       // the rig is cut to a region: the skirt stays at rest
  std::unique_ptr<detail::PointLocation> loc_;  // grid, cell tables, per-triangle records
};

}  // namespace anamorph
