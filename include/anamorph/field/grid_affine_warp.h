// A piecewise-affine 2D warp on a regular triangulated grid: the same kind of map (and the same
// memory work per point: one cell lookup, one 2×3 affine) as a rig's φ on its triangle mesh, without
// the rig. Useful as a stand-in in benchmarks and as a cheap way to tabulate any smooth warp.
//
// Domain: [x0, x0 + nx·cell] × [y0, y0 + ny·cell] px, (nx+1)(ny+1) grid vertices with deformed
// positions; each cell is split along its (i,j)–(i+1,j+1) diagonal into two triangles, each with its
// own affine map φ(q) = A q + b, so φ is continuous (up to the float table: ~1e-5 px at edges). Outside the
// domain φ(q) = q + (φ(q_c) − q_c) with q_c the closest domain point: continuous everywhere, the identity far
// away if the border is fixed.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "anamorph/core/warp2d.h"

namespace anamorph {

class GridAffineWarp final : public Warp2D {
 public:
  // deformed: (nx+1)(ny+1) × 2 row-major deformed vertex positions (px), vertex (i, j) at row
  // j·(nx+1) + i, rest position (x0 + i·cell, y0 + j·cell). Throws InputError on nx, ny < 1,
  // cell ≤ 0, a wrong size or non-finite values.
  GridAffineWarp(double x0, double y0, double cell_px, int nx, int ny, const std::vector<double>& deformed);

  // Tabulates f at the grid vertices.
  static GridAffineWarp from_function(double x0, double y0, double cell_px, int nx, int ny,
                                      const std::function<Eigen::Vector2d(const Eigen::Vector2d&)>& f);

  Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const override;
  void map_batch(const double* q, size_t n, double* out, double* jac) const override;
  void displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                          size_t jac_stride) const override;
  // Its triangles (two per cell, as above) over the (nx+1)(ny+1) grid vertices, deformed as map()
  // gives them, with the domain as the box: the same map, so the GPU field runs it.
  bool affine_triangulation(AffineTriangulation* out) const override;

  size_t memory_bytes() const { return sizeof(*this) + affine_.capacity() * sizeof(float); }
  int nx() const { return nx_; }
  int ny() const { return ny_; }

 private:
  double x0_, y0_, cell_, inv_cell_;
  int nx_, ny_;
  // Per triangle (2 per cell, cell-major), float: A − I (4 values) and φ(o) − o at the cell corner o.
  std::vector<float> affine_;
};

}  // namespace anamorph
