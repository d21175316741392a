// Point location grid and evaluation of the rig's piecewise-affine warp (see rig_warp.h).
#include "anamorph/rig/rig_warp.h"

#include <immintrin.h>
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
  fx0_ = static_cast<float>(x0_);
  fy0_ = static_cast<float>(y0_);
  fx1_ = static_cast<float>(x1_);
  fy1_ = static_cast<float>(y1_);
  finv_cell_ = static_cast<float>(inv_cell_);
  if (nt < 0xFFFE) {  // ids 0 … 0xFFFD; 0xFFFE and 0xFFFF are markers
    pair_.resize(cell_.size());
    quad_.assign(4 * cell_.size(), 0xFFFF);
    for (size_t c = 0; c < cell_.size(); ++c) {
      uint16_t ids[4] = {0xFFFF, 0xFFFF, 0xFFFF, 0xFFFF};
      int k = 0;  // valid (non-degenerate) candidates
      for (int e = cell_start_[c]; e < cell_start_[c + 1]; ++e) {
        const int t = cell_tris_[static_cast<size_t>(e)];
        if (!std::isfinite(tri_[static_cast<size_t>(t)].g1x)) continue;
        if (k < 4) ids[k] = static_cast<uint16_t>(t);
        ++k;
      }
      if (k >= 1 && k <= 2) {
        pair_[c] = uint32_t{ids[0]} | (uint32_t{ids[1]} << 16);
        continue;
      }
      if (k == 0 || k > 4) ids[0] = 0xFFFE;  // (none cannot happen inside a covered box)
      pair_[c] = 0xFFFFFFFFu;
      std::copy(ids, ids + 4, quad_.begin() + static_cast<std::ptrdiff_t>(4 * c));
    }
  }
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
  if (pair_.empty()) return;
  rec_f_.resize(12 * tri_.size());
  for (size_t t = 0; t < tri_.size(); ++t) {
    const Tri& T = tri_[t];
    float* a = rec_f_.data() + 12 * t;
    const bool ok = std::isfinite(T.g1x);  // degenerate skirt slivers: never chosen as containing
    const float nan = std::numeric_limits<float>::quiet_NaN();
    a[0] = static_cast<float>(T.px);
    a[1] = static_cast<float>(T.py);
    a[2] = ok ? static_cast<float>(T.d1x * T.g1x + T.d2x * T.g2x - 1.0) : 0.f;
    a[3] = ok ? static_cast<float>(T.d1x * T.g1y + T.d2x * T.g2y) : 0.f;
    a[4] = ok ? static_cast<float>(T.d1y * T.g1x + T.d2y * T.g2x) : 0.f;
    a[5] = ok ? static_cast<float>(T.d1y * T.g1y + T.d2y * T.g2y - 1.0) : 0.f;
    a[6] = static_cast<float>(T.ox - T.px);
    a[7] = static_cast<float>(T.oy - T.py);
    a[8] = ok ? static_cast<float>(T.g1x) : nan;
    a[9] = ok ? static_cast<float>(T.g1y) : nan;
    a[10] = ok ? static_cast<float>(T.g2x) : nan;
    a[11] = ok ? static_cast<float>(T.g2y) : nan;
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

namespace {

// The float tables of a RigWarp, for the free functions below.
struct FloatTables {
  const float* rec;
  const uint32_t* pairs;
  const uint16_t* quad;
  const int* cell_start;
  const int* cell_tris;
  float x0, y0, x1, y1, inv_cell;
  int nx, ny;
};

// Smallest barycentric coordinate of (x, y) in triangle record r (NaN for degenerate slivers).
inline float inside(const float* r, float x, float y) {
  const float ex = x - r[0], ey = y - r[1];
  const float l1 = r[8] * ex + r[9] * ey, l2 = r[10] * ex + r[11] * ey;
  return std::min(std::min(l1, l2), 1.f - l1 - l2);
}

// One point (the scalar path: tails, cells with three or more candidates, CPUs without AVX2).
inline void displacement_one(const FloatTables& T, float x, float y, float* dx, float* dy, float* j, size_t stride) {
  // Beyond the box φ continues by the displacement at the closest box point (NaN goes to x0/y0).
  const bool in_x = x >= T.x0 && x <= T.x1, in_y = y >= T.y0 && y <= T.y1;
  const float cx = in_x ? x : (x > T.x1 ? T.x1 : T.x0);
  const float cy = in_y ? y : (y > T.y1 ? T.y1 : T.y0);
  const int ci = std::min(static_cast<int>((cx - T.x0) * T.inv_cell), T.nx - 1);
  const int cj = std::min(static_cast<int>((cy - T.y0) * T.inv_cell), T.ny - 1);
  const size_t c = static_cast<size_t>(cj) * static_cast<size_t>(T.nx) + static_cast<size_t>(ci);
  const uint32_t e = T.pairs[c];
  uint32_t t = 0xFFFFu;
  if ((e & 0xFFFFu) != 0xFFFFu) {  // one or two candidates covering the cell
    t = e & 0xFFFFu;
    if ((e >> 16) != 0xFFFFu && !(inside(T.rec + 12 * static_cast<size_t>(t), cx, cy) >= -1e-6f))
      t = e >> 16;  // not in the first, so in the second
  } else {  // more: the containing one, else the nearest to containing
    const uint16_t* q = T.quad + 4 * c;
    float best_min = -std::numeric_limits<float>::infinity();
    auto consider = [&](uint32_t cand) {
      const float mn = inside(T.rec + 12 * static_cast<size_t>(cand), cx, cy);
      if (mn > best_min || t == 0xFFFFu) {
        best_min = mn;
        t = cand;
      }
      return mn >= -1e-6f;
    };
    if (q[0] != 0xFFFEu) {
      for (int k = 0; k < 4 && q[k] != 0xFFFFu; ++k)
        if (consider(q[k])) break;
    } else {
      for (const int* it = T.cell_tris + T.cell_start[c]; it != T.cell_tris + T.cell_start[c + 1]; ++it)
        if (consider(static_cast<uint32_t>(*it))) break;
    }
    if (t == 0xFFFFu) {  // cannot happen for a box covered by the skirt; stay defined anyway
      *dx = *dy = 0.f;
      if (j) j[0] = 1.f, j[stride] = 0.f, j[2 * stride] = 0.f, j[3 * stride] = 1.f;
      return;
    }
  }
  const float* a = T.rec + 12 * static_cast<size_t>(t);
  const float rx = cx - a[0], ry = cy - a[1];
  *dx = a[2] * rx + a[3] * ry + a[6];
  *dy = a[4] * rx + a[5] * ry + a[7];
  if (j) {  // inside: A; beyond the box along an axis: I + (A − I)·P, P = diag(in_x, in_y)
    const float px = in_x ? 1.f : 0.f, py = in_y ? 1.f : 0.f;
    j[0] = 1.f + a[2] * px;
    j[stride] = a[3] * py;
    j[2 * stride] = a[4] * px;
    j[3 * stride] = 1.f + a[5] * py;
  }
}

void displacement_scalar(const FloatTables& T, const float* qx, const float* qy, size_t begin, size_t n,
                         float* dx, float* dy, float* jac, size_t stride) {
  for (size_t i = begin; i < n; ++i)
    displacement_one(T, qx[i], qy[i], dx + i, dy + i, jac ? jac + i : nullptr, stride);
}

// 8 points at a time with AVX2 gathers: the loads of neighbouring points (cell word, triangle records)
// overlap instead of waiting on each other, and which candidate contains a point is a select, not a
// (mispredicted) branch. Lanes whose cell has more than four candidates are redone by the scalar path.
__attribute__((target("avx2,fma"))) void displacement_avx2(const FloatTables& T, const float* qx, const float* qy,
                                                           size_t n, float* dx, float* dy, float* jac,
                                                           size_t stride) {
  const __m256 x0 = _mm256_set1_ps(T.x0), y0 = _mm256_set1_ps(T.y0), x1 = _mm256_set1_ps(T.x1),
               y1 = _mm256_set1_ps(T.y1), inv = _mm256_set1_ps(T.inv_cell), one = _mm256_set1_ps(1.f),
               zero = _mm256_setzero_ps(), tol = _mm256_set1_ps(-1e-6f);
  const __m256i nxm = _mm256_set1_epi32(T.nx - 1), nym = _mm256_set1_epi32(T.ny - 1),
                nx = _mm256_set1_epi32(T.nx), twelve = _mm256_set1_epi32(12);
#define ANAMORPH_G(base, k) _mm256_i32gather_ps(T.rec + (k), (base), 4)
  const size_t n8 = n / 8 * 8;
  for (size_t i = 0; i < n8; i += 8) {
    const __m256 x = _mm256_loadu_ps(qx + i), y = _mm256_loadu_ps(qy + i);
    const __m256 in_x = _mm256_and_ps(_mm256_cmp_ps(x, x0, _CMP_GE_OQ), _mm256_cmp_ps(x, x1, _CMP_LE_OQ));
    const __m256 in_y = _mm256_and_ps(_mm256_cmp_ps(y, y0, _CMP_GE_OQ), _mm256_cmp_ps(y, y1, _CMP_LE_OQ));
    const __m256 cx = _mm256_blendv_ps(_mm256_blendv_ps(x0, x1, _mm256_cmp_ps(x, x1, _CMP_GT_OQ)), x, in_x);
    const __m256 cy = _mm256_blendv_ps(_mm256_blendv_ps(y0, y1, _mm256_cmp_ps(y, y1, _CMP_GT_OQ)), y, in_y);
    const __m256i ci = _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(cx, x0), inv)), nxm);
    const __m256i cj = _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(cy, y0), inv)), nym);
    const __m256i cell = _mm256_add_epi32(_mm256_mullo_epi32(cj, nx), ci);
    // Candidates per lane: the cell word (two ids), or for cells with more, their four ids.
    const __m256i none = _mm256_set1_epi32(0xFFFF);
    const __m256i e = _mm256_i32gather_epi32(reinterpret_cast<const int*>(T.pairs), cell, 4);
    const __m256i multi = _mm256_cmpeq_epi32(e, _mm256_set1_epi32(-1));
    __m256i cand[4];
    cand[0] = _mm256_and_si256(e, none);
    cand[1] = _mm256_srli_epi32(e, 16);
    cand[2] = cand[3] = none;
    int redo = 0;
    if (_mm256_movemask_ps(_mm256_castsi256_ps(multi))) [[unlikely]] {
      alignas(32) int cidx[8], cq[4][8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(cidx), cell);
      for (int c = 0; c < 4; ++c) _mm256_store_si256(reinterpret_cast<__m256i*>(cq[c]), cand[c]);
      const int m = _mm256_movemask_ps(_mm256_castsi256_ps(multi));
      for (int k = 0; k < 8; ++k) {
        if (!(m & (1 << k))) continue;
        const uint16_t* q = T.quad + 4 * static_cast<size_t>(cidx[k]);
        for (int c = 0; c < 4; ++c) cq[c][k] = q[c];
        if (q[0] == 0xFFFEu) redo |= 1 << k, cq[0][k] = 0, cq[1][k] = 0xFFFF;  // scalar afterwards
      }
      for (int c = 0; c < 4; ++c) cand[c] = _mm256_load_si256(reinterpret_cast<const __m256i*>(cq[c]));
    }
    // The first candidate that contains the point; the last one without a test (the cell is covered).
    __m256i best = cand[0];
    __m256i resolved = _mm256_cmpeq_epi32(cand[1], none);
    for (int c = 0; c < 3 && _mm256_movemask_ps(_mm256_castsi256_ps(resolved)) != 0xFF; ++c) {
      const __m256i b0 = _mm256_mullo_epi32(_mm256_andnot_si256(resolved, cand[c]), twelve);
      const __m256 ex = _mm256_sub_ps(cx, ANAMORPH_G(b0, 0)), ey = _mm256_sub_ps(cy, ANAMORPH_G(b0, 1));
      const __m256 l1 = _mm256_fmadd_ps(ANAMORPH_G(b0, 8), ex, _mm256_mul_ps(ANAMORPH_G(b0, 9), ey));
      const __m256 l2 = _mm256_fmadd_ps(ANAMORPH_G(b0, 10), ex, _mm256_mul_ps(ANAMORPH_G(b0, 11), ey));
      const __m256 mn = _mm256_min_ps(_mm256_min_ps(l1, l2), _mm256_sub_ps(_mm256_sub_ps(one, l1), l2));
      const __m256i in_c = _mm256_andnot_si256(resolved, _mm256_castps_si256(_mm256_cmp_ps(mn, tol, _CMP_GE_OQ)));
      best = _mm256_blendv_epi8(best, cand[c], in_c);
      resolved = _mm256_or_si256(resolved, in_c);
      // Not in candidate c and c + 1 is the last: take it.
      const __m256i last = c + 2 > 3 ? _mm256_set1_epi32(-1) : _mm256_cmpeq_epi32(cand[c + 2], none);
      const __m256i take = _mm256_andnot_si256(resolved, last);
      best = _mm256_blendv_epi8(best, cand[c + 1], take);
      resolved = _mm256_or_si256(resolved, take);
    }
    const __m256i b = _mm256_mullo_epi32(best, twelve);
    const __m256 rx = _mm256_sub_ps(cx, ANAMORPH_G(b, 0)), ry = _mm256_sub_ps(cy, ANAMORPH_G(b, 1));
    const __m256 a2 = ANAMORPH_G(b, 2), a3 = ANAMORPH_G(b, 3), a4 = ANAMORPH_G(b, 4), a5 = ANAMORPH_G(b, 5);
    _mm256_storeu_ps(dx + i, _mm256_fmadd_ps(a2, rx, _mm256_fmadd_ps(a3, ry, ANAMORPH_G(b, 6))));
    _mm256_storeu_ps(dy + i, _mm256_fmadd_ps(a4, rx, _mm256_fmadd_ps(a5, ry, ANAMORPH_G(b, 7))));
    if (jac) {
      const __m256 px = _mm256_blendv_ps(zero, one, in_x), py = _mm256_blendv_ps(zero, one, in_y);
      _mm256_storeu_ps(jac + i, _mm256_fmadd_ps(a2, px, one));
      _mm256_storeu_ps(jac + stride + i, _mm256_mul_ps(a3, py));
      _mm256_storeu_ps(jac + 2 * stride + i, _mm256_mul_ps(a4, px));
      _mm256_storeu_ps(jac + 3 * stride + i, _mm256_fmadd_ps(a5, py, one));
    }
    if (redo)
      for (int k = 0; k < 8; ++k)
        if (redo & (1 << k))
          displacement_one(T, qx[i + k], qy[i + k], dx + i + k, dy + i + k, jac ? jac + i + k : nullptr, stride);
  }
  displacement_scalar(T, qx, qy, n8, n, dx, dy, jac, stride);
#undef ANAMORPH_G
}

}  // namespace

void RigWarp::displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                                 size_t stride) const {
  if (pair_.empty()) {  // too many triangles for the 16-bit tables
    Warp2D::displacement_batch(qx, qy, n, dx, dy, jac, stride);
    return;
  }
  const FloatTables T{rec_f_.data(), pair_.data(), quad_.data(), cell_start_.data(), cell_tris_.data(), fx0_, fy0_, fx1_,
                      fy1_, finv_cell_, nx_, ny_};
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) displacement_avx2(T, qx, qy, n, dx, dy, jac, stride);
  else displacement_scalar(T, qx, qy, 0, n, dx, dy, jac, stride);
}

}  // namespace anamorph
