// Piecewise-affine grid warp (see anamorph/field/grid_affine_warp.h).
#include "anamorph/field/grid_affine_warp.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

GridAffineWarp::GridAffineWarp(double x0, double y0, double cell, int nx, int ny,
                               const std::vector<double>& deformed)
    : x0_(x0), y0_(y0), cell_(cell), inv_cell_(1.0 / cell), nx_(nx), ny_(ny) {
  if (nx < 1 || ny < 1 || nx > 1 << 14 || ny > 1 << 14)
    throw InputError("grid affine warp: need 1..16384 cells per axis, got " + std::to_string(nx) + "x" +
                     std::to_string(ny));
  if (!std::isfinite(cell) || !(cell > 0.0) || !std::isfinite(x0) || !std::isfinite(y0))
    throw InputError("grid affine warp: cell size must be finite and > 0, origin finite");
  const size_t nv = static_cast<size_t>(nx + 1) * static_cast<size_t>(ny + 1);
  if (deformed.size() != 2 * nv)
    throw InputError("grid affine warp: expected " + std::to_string(2 * nv) + " deformed coordinates, got " +
                     std::to_string(deformed.size()));
  for (double v : deformed)
    if (!std::isfinite(v)) throw InputError("grid affine warp: deformed vertex positions must be finite");
  affine_.resize(static_cast<size_t>(nx) * ny * 2 * 6);
  auto vert = [&](int i, int j) {
    const size_t k = static_cast<size_t>(j) * (nx + 1) + i;
    return Eigen::Vector2d(deformed[2 * k], deformed[2 * k + 1]);
  };
  auto rest = [&](int i, int j) { return Eigen::Vector2d(x0 + i * cell, y0 + j * cell); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int tri[2][3][2] = {{{0, 0}, {1, 0}, {1, 1}}, {{0, 0}, {1, 1}, {0, 1}}};
      for (int t = 0; t < 2; ++t) {
        const Eigen::Vector2d r0 = rest(i + tri[t][0][0], j + tri[t][0][1]);
        const Eigen::Vector2d r1 = rest(i + tri[t][1][0], j + tri[t][1][1]);
        const Eigen::Vector2d r2 = rest(i + tri[t][2][0], j + tri[t][2][1]);
        const Eigen::Vector2d d0 = vert(i + tri[t][0][0], j + tri[t][0][1]);
        const Eigen::Vector2d d1 = vert(i + tri[t][1][0], j + tri[t][1][1]);
        const Eigen::Vector2d d2 = vert(i + tri[t][2][0], j + tri[t][2][1]);
        Eigen::Matrix2d er, ed;
        er << r1 - r0, r2 - r0;
        ed << d1 - d0, d2 - d0;
        const Eigen::Matrix2d a = ed * er.inverse();
        const Eigen::Vector2d b = d0 - a * r0;
        // Stored as A − I and the displacement at the cell corner o, in float: small numbers, so float
        // keeps ~1e-7 of the displacement (not of the pixel coordinate) and the table halves.
        const Eigen::Vector2d o = rest(i, j);
        const Eigen::Vector2d disp = a * o + b - o;
        float* dst = affine_.data() + ((static_cast<size_t>(j) * nx + i) * 2 + t) * 6;
        dst[0] = static_cast<float>(a(0, 0) - 1.0);
        dst[1] = static_cast<float>(a(0, 1));
        dst[2] = static_cast<float>(a(1, 0));
        dst[3] = static_cast<float>(a(1, 1) - 1.0);
        dst[4] = static_cast<float>(disp.x());
        dst[5] = static_cast<float>(disp.y());
      }
    }
}

GridAffineWarp GridAffineWarp::from_function(
    double x0, double y0, double cell, int nx, int ny,
    const std::function<Eigen::Vector2d(const Eigen::Vector2d&)>& f) {
  if (nx < 1 || ny < 1 || nx > 1 << 14 || ny > 1 << 14)
    throw InputError("grid affine warp: need 1..16384 cells per axis");
  std::vector<double> d(2 * static_cast<size_t>(nx + 1) * (ny + 1));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const Eigen::Vector2d v = f(Eigen::Vector2d(x0 + i * cell, y0 + j * cell));
      const size_t k = static_cast<size_t>(j) * (nx + 1) + i;
      d[2 * k] = v.x();
      d[2 * k + 1] = v.y();
    }
  return GridAffineWarp(x0, y0, cell, nx, ny, d);
}

Eigen::Vector2d GridAffineWarp::map(const Eigen::Vector2d& q, Eigen::Matrix2d* j) const {
  return map_via_batch(q, j);
}

bool GridAffineWarp::affine_triangulation(AffineTriangulation* out) const {
  if (!out) return true;
  const int vx = nx_ + 1, vy = ny_ + 1;
  out->rest.resize(static_cast<Eigen::Index>(vx) * vy, 2);
  for (int j = 0; j < vy; ++j)
    for (int i = 0; i < vx; ++i)
      out->rest.row(static_cast<Eigen::Index>(j) * vx + i) << x0_ + i * cell_, y0_ + j * cell_;
  out->deformed.resize(out->rest.rows(), 2);
  for (Eigen::Index v = 0; v < out->rest.rows(); ++v)
    out->deformed.row(v) = map(out->rest.row(v).transpose(), nullptr);
  out->triangles.resize(static_cast<Eigen::Index>(nx_) * ny_ * 2, 3);
  for (int j = 0; j < ny_; ++j)
    for (int i = 0; i < nx_; ++i) {
      const int v00 = j * vx + i, v10 = v00 + 1, v01 = v00 + vx, v11 = v01 + 1;
      const Eigen::Index t = (static_cast<Eigen::Index>(j) * nx_ + i) * 2;
      out->triangles.row(t) << v00, v10, v11;  // the (i,j)–(i+1,j+1) diagonal, as the constructor
      out->triangles.row(t + 1) << v00, v11, v01;
    }
  out->box << x0_, y0_, x0_ + nx_ * cell_, y0_ + ny_ * cell_;
  return true;
}

void GridAffineWarp::map_batch(const double* q, size_t n, double* out, double* jac) const {
  const double wmax = nx_, hmax = ny_;
  for (size_t i = 0; i < n; ++i) {
    const double gx = (q[2 * i] - x0_) * inv_cell_, gy = (q[2 * i + 1] - y0_) * inv_cell_;
    // Clamp to the domain (grid units); NaN goes to 0 so that the lookup stays in bounds.
    const bool in_x = gx >= 0.0 && gx <= wmax, in_y = gy >= 0.0 && gy <= hmax;
    const double cx = in_x ? gx : (gx > wmax ? wmax : 0.0);
    const double cy = in_y ? gy : (gy > hmax ? hmax : 0.0);
    const int ci = std::min(static_cast<int>(cx), nx_ - 1), cj = std::min(static_cast<int>(cy), ny_ - 1);
    const int t = (cx - ci) >= (cy - cj) ? 0 : 1;
    const float* a = affine_.data() + ((static_cast<size_t>(cj) * nx_ + ci) * 2 + t) * 6;
    const double rx = (cx - ci) * cell_, ry = (cy - cj) * cell_;  // clamped point − cell corner, px
    // φ(q_c) − q_c = (A − I)(q_c − o) + (φ(o) − o); outside, q moves by the same amount.
    out[2 * i] = q[2 * i] + (a[0] * rx + a[1] * ry + a[4]);
    out[2 * i + 1] = q[2 * i + 1] + (a[2] * rx + a[3] * ry + a[5]);
    if (jac) {
      // Inside: A. Outside along an axis, the clamped coordinate does not move: I + (A − I)·P.
      const double px = in_x ? 1.0 : 0.0, py = in_y ? 1.0 : 0.0;
      jac[4 * i] = 1.0 + a[0] * px;
      jac[4 * i + 1] = a[1] * py;
      jac[4 * i + 2] = a[2] * px;
      jac[4 * i + 3] = 1.0 + a[3] * py;
    }
  }
}

void GridAffineWarp::displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy,
                                        float* jac, size_t stride) const {
  // The same map as map_batch, in float: grid units relative to the origin stay small numbers.
  const float wmax = static_cast<float>(nx_), hmax = static_cast<float>(ny_);
  const float fx0 = static_cast<float>(x0_), fy0 = static_cast<float>(y0_);
  const float inv = static_cast<float>(inv_cell_), cell = static_cast<float>(cell_);
  const float* table = affine_.data();
  for (size_t i = 0; i < n; ++i) {
    const float gx = (qx[i] - fx0) * inv, gy = (qy[i] - fy0) * inv;
    const bool in_x = gx >= 0.f && gx <= wmax, in_y = gy >= 0.f && gy <= hmax;
    const float cx = in_x ? gx : (gx > wmax ? wmax : 0.f);
    const float cy = in_y ? gy : (gy > hmax ? hmax : 0.f);
    const int ci = std::min(static_cast<int>(cx), nx_ - 1), cj = std::min(static_cast<int>(cy), ny_ - 1);
    const float fx = cx - static_cast<float>(ci), fy = cy - static_cast<float>(cj);
    const int t = fx >= fy ? 0 : 1;
    const float* a = table + ((static_cast<size_t>(cj) * nx_ + ci) * 2 + t) * 6;
    const float rx = fx * cell, ry = fy * cell;
    dx[i] = a[0] * rx + a[1] * ry + a[4];
    dy[i] = a[2] * rx + a[3] * ry + a[5];
    if (jac) {
      const float px = in_x ? 1.f : 0.f, py = in_y ? 1.f : 0.f;
      jac[i] = 1.f + a[0] * px;
      jac[stride + i] = a[1] * py;
      jac[2 * stride + i] = a[2] * px;
      jac[3 * stride + i] = 1.f + a[3] * py;
    }
  }
}

}  // namespace anamorph
