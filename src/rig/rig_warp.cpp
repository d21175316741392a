// Point location grid and evaluation of the rig's piecewise-affine warp (see rig_warp.h).
#include "anamorph/rig/rig_warp.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

RigWarp::RigWarp(const Rig& rig, const RigWarpOptions& options) : options_(options) {
  const RigMesh& m = rig.mesh;
  if (!(options.cell_px > 0.0) || !std::isfinite(options.cell_px))
    throw InputError("RigWarp: cell_px must be > 0, got " + std::to_string(options.cell_px));
  if (m.skirt_triangles.rows() == 0 || m.triangles.rows() == 0)
    throw InputError("RigWarp: the rig mesh has no triangles or no skirt");
  const Eigen::Index nv = m.vertices.rows(), ns = m.skirt_points.rows();
  num_rig_ = static_cast<int>(m.triangles.rows());
  tris_.resize(m.triangles.rows() + m.skirt_triangles.rows(), 3);
  tris_ << m.triangles, m.skirt_triangles;
  rest_.resize(nv + ns, 2);
  rest_ << m.vertices, m.skirt_points;
  x0_ = m.skirt_box[0];
  y0_ = m.skirt_box[1];
  x1_ = m.skirt_box[2];
  y1_ = m.skirt_box[3];
  if (!(x1_ > x0_ && y1_ > y0_)) throw InputError("RigWarp: empty skirt box");

  // Skirt points follow their nearest boundary vertex (a mesh vertex of a skirt triangle).
  std::vector<int> boundary;
  {
    std::vector<bool> on(nv, false);
    for (Eigen::Index i = 0; i < m.skirt_triangles.size(); ++i) {
      const int v = m.skirt_triangles.data()[i];
      if (v < nv) on[v] = true;
    }
    for (Eigen::Index v = 0; v < nv; ++v)
      if (on[v]) boundary.push_back(static_cast<int>(v));
    if (boundary.empty()) boundary.push_back(0);
  }
  skirt_anchor_.resize(ns);
  for (Eigen::Index s = 0; s < ns; ++s) {
    double best = std::numeric_limits<double>::infinity();
    for (int v : boundary) {
      const double d = (m.vertices.row(v) - m.skirt_points.row(s)).squaredNorm();
      if (d < best) {
        best = d;
        skirt_anchor_[s] = v;
      }
    }
  }

  // Rest-side triangle data (barycentric gradients).
  const Eigen::Index nt = tris_.rows();
  tri_.resize(nt);
  for (Eigen::Index t = 0; t < nt; ++t) {
    const Eigen::Vector2d p0 = rest_.row(tris_(t, 0)), p1 = rest_.row(tris_(t, 1)),
                          p2 = rest_.row(tris_(t, 2));
    const Eigen::Vector2d e1 = p1 - p0, e2 = p2 - p0;
    const double det = e1.x() * e2.y() - e1.y() * e2.x();
    Tri& T = tri_[t];
    T.px = p0.x();
    T.py = p0.y();
    if (det == 0.0) {  // degenerate skirt sliver: never reported as containing anything
      T.g1x = T.g1y = T.g2x = T.g2y = std::numeric_limits<double>::quiet_NaN();
    } else {
      // [λ1; λ2] = [e1 e2]⁻¹ (q − p0)
      T.g1x = e2.y() / det;
      T.g1y = -e2.x() / det;
      T.g2x = -e1.y() / det;
      T.g2y = e1.x() / det;
    }
  }

  // Grid: each cell lists the triangles overlapping it (exact strip clipping, conservative by 1e-7).
  inv_cell_ = 1.0 / options.cell_px;
  nx_ = std::max(1, static_cast<int>(std::ceil((x1_ - x0_) * inv_cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((y1_ - y0_) * inv_cell_)));
  if (static_cast<double>(nx_) * ny_ > 64e6)
    throw InputError("RigWarp: location grid of " + std::to_string(nx_) + "x" + std::to_string(ny_) +
                     " cells is too large; raise cell_px");
  cell_start_.assign(static_cast<size_t>(nx_) * ny_ + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> cursor;
    if (pass == 1) {
      for (size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
      cell_tris_.resize(static_cast<size_t>(cell_start_.back()));
      cursor.assign(cell_start_.begin(), cell_start_.end() - 1);
    }
    for (Eigen::Index t = 0; t < nt; ++t) {
      double vx[3], vy[3];
      for (int k = 0; k < 3; ++k) {
        vx[k] = (rest_(tris_(t, k), 0) - x0_) * inv_cell_;
        vy[k] = (rest_(tris_(t, k), 1) - y0_) * inv_cell_;
      }
      const double ymin = std::min({vy[0], vy[1], vy[2]}), ymax = std::max({vy[0], vy[1], vy[2]});
      const int j0 = std::clamp(static_cast<int>(std::floor(ymin - 1e-7)), 0, ny_ - 1);
      const int j1 = std::clamp(static_cast<int>(std::floor(ymax + 1e-7)), 0, ny_ - 1);
      for (int j = j0; j <= j1; ++j) {
        const double ya = std::max<double>(j, ymin), yb = std::min<double>(j + 1, ymax);
        double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin;
        for (int k = 0; k < 3; ++k) {
          if (vy[k] >= ya && vy[k] <= yb) {
            xmin = std::min(xmin, vx[k]);
            xmax = std::max(xmax, vx[k]);
          }
          const int l = (k + 1) % 3;
          if (vy[k] == vy[l]) continue;
          for (double yc : {ya, yb}) {
            const double s = (yc - vy[k]) / (vy[l] - vy[k]);
            if (s < 0.0 || s > 1.0) continue;
            const double xc = vx[k] + s * (vx[l] - vx[k]);
            xmin = std::min(xmin, xc);
            xmax = std::max(xmax, xc);
          }
        }
        if (!(xmin <= xmax)) continue;
        const int i0 = std::clamp(static_cast<int>(std::floor(xmin - 1e-7)), 0, nx_ - 1);
        const int i1 = std::clamp(static_cast<int>(std::floor(xmax + 1e-7)), 0, nx_ - 1);
        for (int i = i0; i <= i1; ++i) {
          const size_t c = static_cast<size_t>(j) * nx_ + i;
          if (pass == 0)
            ++cell_start_[c + 1];
          else
            cell_tris_[static_cast<size_t>(cursor[c]++)] = static_cast<int>(t);
        }
      }
    }
  }
  // Most cells see a single triangle: store it directly (one load), else −1 − (first list index).
  cell_.resize(static_cast<size_t>(nx_) * ny_);
  for (size_t c = 0; c < cell_.size(); ++c)
    cell_[c] =
        cell_start_[c + 1] - cell_start_[c] == 1 ? cell_tris_[static_cast<size_t>(cell_start_[c])] : -1;
  set_pose(rig);
}

void RigWarp::set_pose(const Rig& rig) {
  const Eigen::Index nv = rig.mesh.vertices.rows();
  if (nv + static_cast<Eigen::Index>(skirt_anchor_.size()) != rest_.rows())
    throw InputError("RigWarp::set_pose: the rig's mesh differs from the one the warp was built for");
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  Eigen::MatrixX2d D(rest_.rows(), 2);
  D.topRows(nv) = X;
  for (size_t s = 0; s < skirt_anchor_.size(); ++s) {
    const int a = skirt_anchor_[s];
    D.row(nv + static_cast<Eigen::Index>(s)) =
        rest_.row(nv + static_cast<Eigen::Index>(s)) + (X.row(a) - rest_.row(a));
  }
  deformed_ = D;
  for (Eigen::Index t = 0; t < tris_.rows(); ++t) {
    Tri& T = tri_[t];
    const Eigen::Vector2d o = D.row(tris_(t, 0)), a = D.row(tris_(t, 1)), b = D.row(tris_(t, 2));
    T.ox = o.x();
    T.oy = o.y();
    T.d1x = a.x() - o.x();
    T.d1y = a.y() - o.y();
    T.d2x = b.x() - o.x();
    T.d2y = b.y() - o.y();
  }
}

// Returns the containing triangle (or, in a numerical gap, the candidate nearest to containing it).
inline size_t RigWarp::cell_of(double x, double y) const {
  int i = static_cast<int>((x - x0_) * inv_cell_), j = static_cast<int>((y - y0_) * inv_cell_);
  i = std::min(std::max(i, 0), nx_ - 1);
  j = std::min(std::max(j, 0), ny_ - 1);
  return static_cast<size_t>(j) * nx_ + i;
}

inline int RigWarp::find(double x, double y, double& l1, double& l2) const {
  const size_t c = cell_of(x, y);
  const int single = cell_[c];
  if (single >= 0) {  // the cell lies inside this triangle
    const Tri& T = tri_[static_cast<size_t>(single)];
    const double dx = x - T.px, dy = y - T.py;
    l1 = T.g1x * dx + T.g1y * dy;
    l2 = T.g2x * dx + T.g2y * dy;
    return single;
  }
  const int* it = cell_tris_.data() + cell_start_[c];
  const int* end = cell_tris_.data() + cell_start_[c + 1];
  int best = -1;
  double best_min = -std::numeric_limits<double>::infinity();
  for (; it != end; ++it) {
    const Tri& T = tri_[static_cast<size_t>(*it)];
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

inline void RigWarp::eval_inside(double x, double y, double* out, double* jac) const {
  double l1 = 0, l2 = 0;
  const int t = find(x, y, l1, l2);
  if (t < 0) {  // cannot happen for a box fully covered by the skirt; stay defined anyway
    out[0] = x;
    out[1] = y;
    if (jac) jac[0] = 1, jac[1] = 0, jac[2] = 0, jac[3] = 1;
    return;
  }
  const Tri& T = tri_[static_cast<size_t>(t)];
  out[0] = T.ox + l1 * T.d1x + l2 * T.d2x;
  out[1] = T.oy + l1 * T.d1y + l2 * T.d2y;
  if (jac) {  // A = [d1 d2] [∇λ1ᵀ; ∇λ2ᵀ]
    jac[0] = T.d1x * T.g1x + T.d2x * T.g2x;
    jac[1] = T.d1x * T.g1y + T.d2x * T.g2y;
    jac[2] = T.d1y * T.g1x + T.d2y * T.g2x;
    jac[3] = T.d1y * T.g1y + T.d2y * T.g2y;
  }
}

inline void RigWarp::eval(double x, double y, double* out, double* jac) const {
  const bool in_x = x >= x0_ && x <= x1_, in_y = y >= y0_ && y <= y1_;
  if (in_x && in_y) {
    eval_inside(x, y, out, jac);
    return;
  }
  // Beyond the box: φ(p) + (q − p), p the closest box point; Dφ = A·P + (I − P), P = diag(in_x, in_y).
  const double cx = std::clamp(x, x0_, x1_), cy = std::clamp(y, y0_, y1_);
  double j[4];
  eval_inside(cx, cy, out, jac ? j : nullptr);
  out[0] += x - cx;
  out[1] += y - cy;
  if (jac) {
    const double px = in_x ? 1.0 : 0.0, py = in_y ? 1.0 : 0.0;
    jac[0] = j[0] * px + (1.0 - px);
    jac[1] = j[1] * py;
    jac[2] = j[2] * px;
    jac[3] = j[3] * py + (1.0 - py);
  }
}

Eigen::Vector2d RigWarp::map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const {
  double out[2], j[4];
  eval(q.x(), q.y(), out, jacobian ? j : nullptr);
  if (jacobian) *jacobian << j[0], j[1], j[2], j[3];
  return {out[0], out[1]};
}

void RigWarp::map_batch(const double* q, size_t n, double* out, double* jac) const {
  // Random queries miss the caches: prefetch the cell 16 points ahead and its triangle 8 ahead.
  auto range = [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) {
      if (i + 16 < e) __builtin_prefetch(&cell_[cell_of(q[2 * i + 32], q[2 * i + 33])]);
      if (i + 8 < e) {
        const int t = cell_[cell_of(q[2 * i + 16], q[2 * i + 17])];
        if (t >= 0) __builtin_prefetch(&tri_[static_cast<size_t>(t)]);
      }
      eval(q[2 * i], q[2 * i + 1], out + 2 * i, jac ? jac + 4 * i : nullptr);
    }
  };
  constexpr size_t kChunk = 16384;
  if (!options_.parallel_batch || n < 4 * kChunk) {
    range(0, n);
    return;
  }
  tbb::parallel_for(size_t{0}, (n + kChunk - 1) / kChunk,
                    [&](size_t c) { range(c * kChunk, std::min(n, (c + 1) * kChunk)); });
}

int RigWarp::locate(const Eigen::Vector2d& q) const {
  if (!(q.x() >= x0_ && q.x() <= x1_ && q.y() >= y0_ && q.y() <= y1_)) return -1;
  double l1, l2;
  return find(q.x(), q.y(), l1, l2);
}

double RigWarp::mean_candidates() const {
  return static_cast<double>(cell_tris_.size()) / static_cast<double>(grid_cells());
}

}  // namespace anamorph
