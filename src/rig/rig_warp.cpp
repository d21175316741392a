// Point location grid and evaluation of the rig's piecewise-affine warp (see rig_warp.h).
#include "anamorph/rig/rig_warp.h"

#include <immintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/core/simd.h"
#include "anamorph/core/transpose8.h"

namespace anamorph {

namespace {
constexpr int kQuad = 8;  // candidate ids per record of a cell with 3 or more (RigWarp::quad_)
constexpr int kSub = 4;   // such a cell is also split kSub × kSub for the float path
constexpr int kSubWords = kSub * kSub;
constexpr int kQuadStride = kQuad + kSubWords / 2;  // uint16 per quad_ record (32 bytes): ids, then a byte per sub-cell

}  // namespace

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
  mean_candidates_ = static_cast<double>(cell_tris_.size()) / static_cast<double>(static_cast<size_t>(nx_) * ny_);
  fx0_ = static_cast<float>(x0_);
  fy0_ = static_cast<float>(y0_);
  fx1_ = static_cast<float>(x1_);
  fy1_ = static_cast<float>(y1_);
  finv_cell_ = static_cast<float>(inv_cell_);
  // Compact tables (triangle ids 0 … 0xFFFD; 0xFFFE and 0xFFFF are markers): one word per cell, a quad
  // record per cell with 3–4 candidates, a list for the few crowded cells; the CSR lists are dropped.
  const size_t cells = static_cast<size_t>(nx_) * ny_;
  bool compact = options.compact_tables && nt < 0xFFFE;
  std::vector<size_t> quad_cells;  // the cell of each quad_ record
  if (compact) {
    pair_.assign(cells, 0xFFFFFFFFu);
    quad_cells.clear();
    quad_.clear();
    crowded_.clear();
    for (size_t c = 0; c < cells && compact; ++c) {
      uint16_t ids[kQuad];
      std::fill(ids, ids + kQuad, uint16_t{0xFFFF});
      int k = 0;  // valid (non-degenerate) candidates
      for (int e = cell_start_[c]; e < cell_start_[c + 1]; ++e) {
        const int t = cell_tris_[static_cast<size_t>(e)];
        if (!std::isfinite(tri_[static_cast<size_t>(t)].g1x)) continue;
        if (k < kQuad) ids[k] = static_cast<uint16_t>(t);
        ++k;
      }
      if (k >= 2 && k <= kQuad) {
        // Most-covering candidate first (3×3 samples of the cell): the vector path tests candidates in
        // order and stops once every lane has found its triangle.
        int hits[kQuad] = {};
        const double cx0 = x0_ + static_cast<double>(c % static_cast<size_t>(nx_)) * options.cell_px;
        const double cy0 = y0_ + static_cast<double>(c / static_cast<size_t>(nx_)) * options.cell_px;
        for (int sy = 0; sy < 3; ++sy)
          for (int sx = 0; sx < 3; ++sx) {
            const double px = cx0 + (sx + 0.5) / 3.0 * options.cell_px, py = cy0 + (sy + 0.5) / 3.0 * options.cell_px;
            for (int a = 0; a < k; ++a) {
              const Tri& T = tri_[ids[a]];
              const double l1 = T.g1x * (px - T.px) + T.g1y * (py - T.py), l2 = T.g2x * (px - T.px) + T.g2y * (py - T.py);
              if (std::min(std::min(l1, l2), 1.0 - l1 - l2) >= 0.0) {
                ++hits[a];
                break;
              }
            }
          }
        int order[kQuad];
        std::iota(order, order + k, 0);
        std::stable_sort(order, order + k, [&](int a, int b) { return hits[a] > hits[b]; });
        uint16_t sorted[kQuad];
        for (int a = 0; a < k; ++a) sorted[a] = ids[order[a]];
        std::copy(sorted, sorted + k, ids);
      }
      if (k >= 1 && k <= 2) {
        pair_[c] = uint32_t{ids[0]} | (uint32_t{ids[1]} << 16);
        continue;
      }
      const size_t q = quad_.size() / kQuadStride;
      if (q >= 0xFFFF) {  // too many crowded cells for 16-bit record indices: keep the CSR lists
        compact = false;
        break;
      }
      pair_[c] = 0xFFFFu | (static_cast<uint32_t>(q) << 16);
      if (k == 0 || k > kQuad) {  // every candidate (slivers too) in crowded_: 0xFFFE, offset (2 × 16 bits), count
        const uint32_t off = static_cast<uint32_t>(crowded_.size());
        const int count = cell_start_[c + 1] - cell_start_[c];
        for (int e = cell_start_[c]; e < cell_start_[c + 1]; ++e) crowded_.push_back(cell_tris_[static_cast<size_t>(e)]);
        ids[0] = 0xFFFE;
        ids[1] = static_cast<uint16_t>(off & 0xFFFFu);
        ids[2] = static_cast<uint16_t>(off >> 16);
        ids[3] = static_cast<uint16_t>(std::min(count, 0xFFFF));
      }
      quad_.insert(quad_.end(), ids, ids + kQuad);
      quad_.insert(quad_.end(), kSubWords / 2, uint16_t{0xFFFF});  // sub-cell bytes: filled below
      quad_cells.push_back(c);
    }
  }
  if (compact) {
    // The float path's sub-cells of every quad cell (in parallel): a byte with the positions (4 bits
    // each, in the record's id list; the one covering more of the sub-cell first, 0xF for none) of the
    // one or two candidates that overlap the sub-cell grown by 1e-4 px, else 0xFF (the cell's list).
    const double sub = options.cell_px / kSub, grow = 1e-4 * options.cell_px;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, quad_cells.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t qi = r.begin(); qi < r.end(); ++qi) {
        uint16_t* rec = quad_.data() + qi * kQuadStride;
        int k = 0;
        while (k < kQuad && rec[k] < 0xFFFE) ++k;
        if (k < 3) continue;  // a crowded cell (0xFFFE): its list only
        const size_t c = quad_cells[qi];
        const double cx0 = x0_ + static_cast<double>(c % static_cast<size_t>(nx_)) * options.cell_px;
        const double cy0 = y0_ + static_cast<double>(c / static_cast<size_t>(nx_)) * options.cell_px;
        // Separating axes per candidate: its bounding box, and its three edge lines evaluated once at
        // the (kSub + 1)² sub-cell corners (a sub-cell is outside an edge when all its corners are,
        // by more than the growth).
        bool over[kQuad][kSubWords];
        for (int a = 0; a < k; ++a) {
          Eigen::Vector2d v[3];
          for (int i = 0; i < 3; ++i) v[i] = rest_.row(tris_(rec[a], i)).transpose();
          const double bx0 = std::min({v[0].x(), v[1].x(), v[2].x()}), bx1 = std::max({v[0].x(), v[1].x(), v[2].x()});
          const double by0 = std::min({v[0].y(), v[1].y(), v[2].y()}), by1 = std::max({v[0].y(), v[1].y(), v[2].y()});
          double val[3][(kSub + 1) * (kSub + 1)], slack[3];
          for (int e = 0; e < 3; ++e) {
            const Eigen::Vector2d p = v[e], q = v[(e + 1) % 3], apex = v[(e + 2) % 3];
            Eigen::Vector2d n(q.y() - p.y(), p.x() - q.x());
            if (n.dot(apex - p) < 0) n = -n;  // inside: ≥ 0
            slack[e] = (std::abs(n.x()) + std::abs(n.y())) * grow;
            for (int j = 0; j <= kSub; ++j)
              for (int i = 0; i <= kSub; ++i)
                val[e][j * (kSub + 1) + i] = n.dot(Eigen::Vector2d(cx0 + i * sub, cy0 + j * sub) - p);
          }
          for (int w = 0; w < kSubWords; ++w) {
            const int i = w % kSub, j = w / kSub;
            const double x0 = cx0 + i * sub - grow, x1 = cx0 + (i + 1) * sub + grow;
            const double y0 = cy0 + j * sub - grow, y1 = cy0 + (j + 1) * sub + grow;
            bool o = !(bx1 < x0 || bx0 > x1 || by1 < y0 || by0 > y1);
            for (int e = 0; e < 3 && o; ++e) {
              const double* f = val[e];
              const double most = std::max({f[j * (kSub + 1) + i], f[j * (kSub + 1) + i + 1], f[(j + 1) * (kSub + 1) + i],
                                         f[(j + 1) * (kSub + 1) + i + 1]});
              o = most >= -slack[e];
            }
            over[a][w] = o;
          }
        }
        uint8_t* bytes = reinterpret_cast<uint8_t*>(rec + kQuad);
        for (int w = 0; w < kSubWords; ++w) {
          const double bx = cx0 + (w % kSub) * sub, by = cy0 + (w / kSub) * sub;
          int hit[3], nh = 0;  // positions in the record's id list
          for (int a = 0; a < k && nh < 3; ++a)
            if (over[a][w]) hit[nh++] = a;
          if (nh == 0 || nh == 3) continue;
          if (nh == 2) {
            int cover[2] = {0, 0};  // 3×3 samples of the sub-cell: the first test usually settles it
            const Tri& T0 = tri_[static_cast<size_t>(rec[hit[0]])];
            for (int sy = 0; sy < 3; ++sy)
              for (int sx = 0; sx < 3; ++sx) {
                const double px = bx + (sx + 0.5) / 3.0 * sub, py = by + (sy + 0.5) / 3.0 * sub;
                const double l1 = T0.g1x * (px - T0.px) + T0.g1y * (py - T0.py), l2 = T0.g2x * (px - T0.px) + T0.g2y * (py - T0.py);
                ++cover[std::min(std::min(l1, l2), 1.0 - l1 - l2) >= 0.0 ? 0 : 1];
              }
            if (cover[1] > cover[0]) std::swap(hit[0], hit[1]);
          }
          bytes[w] = static_cast<uint8_t>(hit[0] | ((nh == 2 ? hit[1] : 0xF) << 4));
        }
      }
    });
    std::vector<int>().swap(cell_start_);
    std::vector<int>().swap(cell_tris_);
    quad_.shrink_to_fit();
    crowded_.shrink_to_fit();
  } else {  // large rigs: the single-triangle shortcut per cell plus the CSR lists
    std::vector<uint32_t>().swap(pair_);
    std::vector<uint16_t>().swap(quad_);
    std::vector<int>().swap(crowded_);
    cell_.resize(cells);
    for (size_t c = 0; c < cells; ++c)
      cell_[c] = cell_start_[c + 1] - cell_start_[c] == 1 ? cell_tris_[static_cast<size_t>(cell_start_[c])] : -1;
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
  // Two records of 8 floats per triangle, 32-byte aligned: its affine map, then (in the second half of
  // the array) its containment test. Every lookup reads a map; only points in cells with more than one
  // candidate read tests, so the maps alone share the cache lines (two triangles per line).
  const size_t nt = tri_.size();
  rec_f_.assign(16 * nt, 0.f);
  for (size_t t = 0; t < nt; ++t) {
    const Tri& T = tri_[t];
    float* a = rec_f_.data() + 8 * t;
    float* b = rec_f_.data() + 8 * (nt + t);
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
    b[0] = a[0];
    b[1] = a[1];
    b[2] = ok ? static_cast<float>(T.g1x) : nan;
    b[3] = ok ? static_cast<float>(T.g1y) : nan;
    b[4] = ok ? static_cast<float>(T.g2x) : nan;
    b[5] = ok ? static_cast<float>(T.g2y) : nan;
  }
}

// Returns the containing triangle (or, in a numerical gap, the candidate nearest to containing it).
inline size_t RigWarp::cell_of(double x, double y) const {
  int i = static_cast<int>((x - x0_) * inv_cell_), j = static_cast<int>((y - y0_) * inv_cell_);
  i = std::min(std::max(i, 0), nx_ - 1);
  j = std::min(std::max(j, 0), ny_ - 1);
  return static_cast<size_t>(j) * nx_ + i;
}

// The candidate triangles of cell c: [begin, end), in buf (≥ kQuad ints) or in the tables.
inline void RigWarp::candidates(size_t c, int* buf, const int*& begin, const int*& end) const {
  if (pair_.empty()) {
    begin = cell_tris_.data() + cell_start_[c];
    end = cell_tris_.data() + cell_start_[c + 1];
    return;
  }
  const uint32_t e = pair_[c];
  begin = buf;
  if ((e & 0xFFFFu) != 0xFFFFu) {
    buf[0] = static_cast<int>(e & 0xFFFFu);
    end = buf + ((e >> 16) != 0xFFFFu ? (buf[1] = static_cast<int>(e >> 16), 2) : 1);
    return;
  }
  const uint16_t* q = quad_.data() + kQuadStride * static_cast<size_t>(e >> 16);
  if (q[0] == 0xFFFEu) {
    begin = crowded_.data() + (uint32_t{q[1]} | (uint32_t{q[2]} << 16));
    end = begin + q[3];
    return;
  }
  int k = 0;
  while (k < kQuad && q[k] != 0xFFFFu) buf[k] = q[k], ++k;
  end = buf + k;
}

inline int RigWarp::find(double x, double y, double& l1, double& l2) const {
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
    const Tri& T = tri_[static_cast<size_t>(*it)];
    const double dx = x - T.px, dy = y - T.py;
    l1 = T.g1x * dx + T.g1y * dy;
    l2 = T.g2x * dx + T.g2y * dy;
    return *it;
  }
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
  const uint32_t* words = pair_.empty() ? reinterpret_cast<const uint32_t*>(cell_.data()) : pair_.data();
  auto range = [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) {
      if (i + 16 < e) __builtin_prefetch(&words[cell_of(q[2 * i + 32], q[2 * i + 33])]);
      if (i + 8 < e) {
        const uint32_t t = words[cell_of(q[2 * i + 16], q[2 * i + 17])] & (pair_.empty() ? 0xFFFFFFFFu : 0xFFFFu);
        if (t < tri_.size()) __builtin_prefetch(&tri_[t]);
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

size_t RigWarp::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return sizeof(*this) + bytes(skirt_anchor_) + bytes(tri_) + bytes(cell_start_) + bytes(cell_tris_) + bytes(cell_) +
         bytes(rec_f_) + bytes(pair_) + bytes(quad_) + bytes(crowded_) +
         static_cast<size_t>(tris_.size() * sizeof(int) + (rest_.size() + deformed_.size()) * sizeof(double));
}

double RigWarp::mean_candidates() const {
  return mean_candidates_;
}

namespace {

// The float tables of a RigWarp, for the free functions below.
struct FloatTables {
  const float* map;   // 8 floats per triangle: p0, A − I, φ(p0) − p0
  const float* test;  // 8 floats per triangle: p0, ∇λ1, ∇λ2
  const uint32_t* pairs;
  const uint16_t* quad;
  const int* crowded;
  float x0, y0, x1, y1, inv_cell;
  int nx, ny;
};

// Smallest barycentric coordinate of (x, y) in test record r (NaN for degenerate slivers).
inline float inside(const float* r, float x, float y) {
  const float ex = x - r[0], ey = y - r[1];
  const float l1 = r[2] * ex + r[3] * ey, l2 = r[4] * ex + r[5] * ey;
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
    if ((e >> 16) != 0xFFFFu && !(inside(T.test + 8 * static_cast<size_t>(t), cx, cy) >= -1e-6f))
      t = e >> 16;  // not in the first, so in the second
  } else {  // more: the containing one, else the nearest to containing
    const uint16_t* q = T.quad + kQuadStride * static_cast<size_t>(e >> 16);
    float best_min = -std::numeric_limits<float>::infinity();
    auto consider = [&](uint32_t cand) {
      const float mn = inside(T.test + 8 * static_cast<size_t>(cand), cx, cy);
      if (mn > best_min || t == 0xFFFFu) {
        best_min = mn;
        t = cand;
      }
      return mn >= -1e-6f;
    };
    if (q[0] != 0xFFFEu) {
      for (int k = 0; k < kQuad && q[k] != 0xFFFFu; ++k)
        if (consider(q[k])) break;
    } else {
      const int* list = T.crowded + (uint32_t{q[1]} | (uint32_t{q[2]} << 16));
      for (const int* it = list; it != list + q[3]; ++it)
        if (consider(static_cast<uint32_t>(*it))) break;
    }
    if (t == 0xFFFFu) {  // cannot happen for a box covered by the skirt; stay defined anyway
      *dx = *dy = 0.f;
      if (j) j[0] = 1.f, j[stride] = 0.f, j[2 * stride] = 0.f, j[3 * stride] = 1.f;
      return;
    }
  }
  const float* a = T.map + 8 * static_cast<size_t>(t);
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

// The 8-float records (of `recs`) of triangles id[0..7], transposed: f[k] holds float k for the 8 lanes. Records k and k + 4 share a register (16-byte loads, the upper ones inserted
// straight from memory, which needs no shuffle unit), then two in-lane 4×4 transposes: 16 shuffles
// where a full 8×8 transpose takes 24, and the shuffle port is what this lookup waits on.
__attribute__((target("avx2,fma"))) inline void load_transposed(const float* recs, const int* id, __m256* f) {
  const float* r[8];
  for (int k = 0; k < 8; ++k) r[k] = recs + 8 * static_cast<size_t>(id[k]);
  for (int h = 0; h < 2; ++h) {
    __m256 in[4];
    for (int k = 0; k < 4; ++k)
      in[k] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(r[k] + 4 * h)), _mm_load_ps(r[k + 4] + 4 * h), 1);
    const __m256 t0 = _mm256_unpacklo_ps(in[0], in[1]), t1 = _mm256_unpackhi_ps(in[0], in[1]);
    const __m256 t2 = _mm256_unpacklo_ps(in[2], in[3]), t3 = _mm256_unpackhi_ps(in[2], in[3]);
    f[4 * h] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
    f[4 * h + 1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
    f[4 * h + 2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
    f[4 * h + 3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  }
}

// The smallest barycentric coordinate of the points (x, y) in the triangles tid[0..7] (their test
// records: p0, ∇λ1, ∇λ2); NaN for degenerate slivers.
__attribute__((target("avx2,fma"))) inline __m256 min_barycentric8(const float* tests, const int* tid, __m256 x,
                                                                   __m256 y) {
  __m256 f[8];
  load_transposed(tests, tid, f);
  const __m256 ex = _mm256_sub_ps(x, f[0]), ey = _mm256_sub_ps(y, f[1]);
  const __m256 l1 = _mm256_fmadd_ps(f[2], ex, _mm256_mul_ps(f[3], ey));
  const __m256 l2 = _mm256_fmadd_ps(f[4], ex, _mm256_mul_ps(f[5], ey));
  return _mm256_min_ps(_mm256_min_ps(l1, l2), _mm256_sub_ps(_mm256_sub_ps(_mm256_set1_ps(1.f), l1), l2));
}

// 8 query points clamped to the box (beyond it φ continues by the displacement at the closest box point;
// NaN goes to x0/y0), with the masks of the coordinates that were inside.
__attribute__((target("avx2,fma"))) inline void clamp_to_box(const float* qx, const float* qy, __m256 x0, __m256 y0,
                                                             __m256 x1, __m256 y1, __m256& cx, __m256& cy,
                                                             __m256& in_x, __m256& in_y) {
  const __m256 x = _mm256_loadu_ps(qx), y = _mm256_loadu_ps(qy);
  in_x = _mm256_and_ps(_mm256_cmp_ps(x, x0, _CMP_GE_OQ), _mm256_cmp_ps(x, x1, _CMP_LE_OQ));
  in_y = _mm256_and_ps(_mm256_cmp_ps(y, y0, _CMP_GE_OQ), _mm256_cmp_ps(y, y1, _CMP_LE_OQ));
  cx = _mm256_blendv_ps(_mm256_blendv_ps(x0, x1, _mm256_cmp_ps(x, x1, _CMP_GT_OQ)), x, in_x);
  cy = _mm256_blendv_ps(_mm256_blendv_ps(y0, y1, _mm256_cmp_ps(y, y1, _CMP_GT_OQ)), y, in_y);
}

// The 16-bit ids at positions pos of the quad records starting at 32-bit words base (lanes of mask).
__attribute__((target("avx2,fma"))) inline __m256i quad_id_at(const int* words, __m256i base, __m256i pos,
                                                              __m256i mask) {
  const __m256i w = _mm256_mask_i32gather_epi32(_mm256_set1_epi32(-1), words, _mm256_add_epi32(base, _mm256_srli_epi32(pos, 1)),
                                                mask, 4);
  return _mm256_and_si256(_mm256_srlv_epi32(w, _mm256_slli_epi32(_mm256_and_si256(pos, _mm256_set1_epi32(1)), 4)),
                          _mm256_set1_epi32(0xFFFF));
}

// The positions of the set bits of every 8-bit mask, packed 4 bits each (low nibble first).
constexpr std::array<uint32_t, 256> make_lane_lists() {
  std::array<uint32_t, 256> t{};
  for (unsigned m = 0; m < 256; ++m) {
    uint32_t packed = 0;
    int k = 0;
    for (unsigned b = 0; b < 8; ++b)
      if (m & (1u << b)) packed |= b << (4 * k++);
    t[m] = packed;
  }
  return t;
}
constexpr std::array<uint32_t, 256> kLaneLists = make_lane_lists();

// Appends the lanes of each of the vectors v[0..m) selected by mask (8 bits), in order, to out[k] + at
// (8 ints are written to each); returns the count of selected lanes.
template <int m>
__attribute__((target("avx2,fma"))) inline int append_lanes(int* const* out, int at, const __m256i* v, int mask) {
  const __m256i shifts = _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28);
  const __m256i lanes = _mm256_and_si256(
      _mm256_srlv_epi32(_mm256_set1_epi32(static_cast<int>(kLaneLists[static_cast<size_t>(mask)])), shifts),
      _mm256_set1_epi32(0xF));
  for (int k = 0; k < m; ++k)
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[k] + at), _mm256_permutevar8x32_epi32(v[k], lanes));
  return __builtin_popcount(static_cast<unsigned>(mask));
}

// Lanes [0, count) of a group of 8 list entries (count ≤ 8), as a vector mask.
__attribute__((target("avx2,fma"))) inline __m256i first_lanes(int count) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(count), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

// Group g (8 entries from g) of a list of `count` points: how many are real, their lane mask, and the
// coordinates the list carries (float bits in int arrays).
struct ListGroup {
  int lanes;
  __m256i valid;
  __m256 x, y;
};
__attribute__((target("avx2,fma"))) inline ListGroup list_group(const int* xs, const int* ys, int g, int count) {
  const int lanes = std::min(8, count - g);
  return {lanes, first_lanes(lanes), _mm256_loadu_ps(reinterpret_cast<const float*>(xs + g)),
          _mm256_loadu_ps(reinterpret_cast<const float*>(ys + g))};
}

// 8 points at a time with AVX2, in passes per chunk of 256 points:
//  A. every point: its cell word; points of cells with one candidate are settled, those with two go to
//     the list of points to test, those with more to the list of sub-cell lookups;
//  B. the sub-cell lookups, 8 listed points at a time: the sub-cell's byte and the one or two ids it
//     names (two: to the test list); a sub-cell that meets three or more candidates goes to the list
//     for B', a crowded cell's point to the scalar list;
//  B'. up to 8 candidates of the cell's record tested in turn, 8 listed points at a time;
//  C. the tests, 8 listed points at a time: inside the first candidate, else the second;
//  D. every point: the affine map of its triangle; then the scalar list by the scalar path.
// Listing the points that need B, B' or C packs them into full vectors: the dependent gathers of those
// steps run once per 8 such points instead of once per 8 points of which one or two need them (φ on the
// field's queries: −27 %), and which candidate contains a point is a select, not a
// (mispredicted) branch.
__attribute__((target("avx2,fma"))) inline __attribute__((always_inline)) void displacement_avx2_body(
    const FloatTables& T, const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
    size_t stride) {
  const __m256 x0 = _mm256_set1_ps(T.x0), y0 = _mm256_set1_ps(T.y0), x1 = _mm256_set1_ps(T.x1),
               y1 = _mm256_set1_ps(T.y1), inv = _mm256_set1_ps(T.inv_cell), one = _mm256_set1_ps(1.f),
               zero = _mm256_setzero_ps(), tol = _mm256_set1_ps(-1e-6f);
  const __m256i nxm = _mm256_set1_epi32(T.nx - 1), nym = _mm256_set1_epi32(T.ny - 1),
                nx = _mm256_set1_epi32(T.nx);
  const size_t n8 = n / 8 * 8;
  const __m256i none = _mm256_set1_epi32(0xFFFF);
  const int* words = reinterpret_cast<const int*>(T.quad);
  constexpr size_t kChunk = 256;
  alignas(32) int tri_buf[kChunk];  // each point's triangle
  alignas(32) float cx_buf[kChunk], cy_buf[kChunk];  // each point clamped to the box
  uint8_t beyond[kChunk / 8];  // per 8 points: whether any lies beyond the box
  // The lists: chunk offset, the point clamped to the box (float bits), the cell word's halves (sub, many:
  // the quad record; test: the two candidates).
  alignas(32) int sub_at[kChunk + 8], sub_x[kChunk + 8], sub_y[kChunk + 8], sub_rec[kChunk + 8];
  alignas(32) int test_at[kChunk + 8], test_x[kChunk + 8], test_y[kChunk + 8], test_c0[kChunk + 8],
      test_c1[kChunk + 8];
  alignas(32) int many_at[kChunk + 8], many_x[kChunk + 8], many_y[kChunk + 8], many_rec[kChunk + 8];
  alignas(32) int slow_at[kChunk + 8];
  int* const sub_lists[4] = {sub_at, sub_x, sub_y, sub_rec};
  int* const test_lists[5] = {test_at, test_x, test_y, test_c0, test_c1};
  int* const many_lists[4] = {many_at, many_x, many_y, many_rec};
  int* const slow_lists[1] = {slow_at};
  for (size_t chunk = 0; chunk < n8; chunk += kChunk) {
    const size_t end = std::min(n8, chunk + kChunk);
    int n_sub = 0, n_test = 0, n_many = 0, n_slow = 0;
    // A. The cell words.
    for (size_t i = chunk; i < end; i += 8) {
      __m256 cx, cy, in_x, in_y;
      clamp_to_box(qx + i, qy + i, x0, y0, x1, y1, cx, cy, in_x, in_y);
      const __m256i ci = _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(cx, x0), inv)), nxm);
      const __m256i cj = _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(cy, y0), inv)), nym);
      const __m256i cell = _mm256_add_epi32(_mm256_mullo_epi32(cj, nx), ci);
      const __m256i e = _mm256_i32gather_epi32(reinterpret_cast<const int*>(T.pairs), cell, 4);
      const __m256i c0 = _mm256_and_si256(e, none), c1 = _mm256_srli_epi32(e, 16);  // more: 0xFFFF, quad record
      _mm256_store_si256(reinterpret_cast<__m256i*>(tri_buf + (i - chunk)), c0);
      _mm256_store_ps(cx_buf + (i - chunk), cx);
      _mm256_store_ps(cy_buf + (i - chunk), cy);
      beyond[(i - chunk) / 8] = _mm256_movemask_ps(_mm256_and_ps(in_x, in_y)) != 0xFF;
      const int multi = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(c0, none)));
      const int second = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(c1, none))) ^ 0xFF;
      if ((multi | second) == 0) continue;
      const __m256i v[5] = {_mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(i - chunk)),
                                             _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)),
                            _mm256_castps_si256(cx), _mm256_castps_si256(cy), c0, c1};
      const __m256i w[4] = {v[0], v[1], v[2], c1};
      n_sub += append_lanes<4>(sub_lists, n_sub, w, multi);
      n_test += append_lanes<5>(test_lists, n_test, v, second & ~multi);
    }
    // B. Sub-cells of the cells with three or more candidates (coordinates already clamped to the box).
    for (int g = 0; g < n_sub; g += 8) {
      const auto [lanes, valid, cx, cy] = list_group(sub_x, sub_y, g, n_sub);
      const __m256 gx = _mm256_mul_ps(_mm256_sub_ps(cx, x0), inv), gy = _mm256_mul_ps(_mm256_sub_ps(cy, y0), inv);
      const __m256i ci = _mm256_min_epi32(_mm256_cvttps_epi32(gx), nxm);
      const __m256i cj = _mm256_min_epi32(_mm256_cvttps_epi32(gy), nym);
      const __m256 sub = _mm256_set1_ps(static_cast<float>(kSub));
      const __m256i top = _mm256_set1_epi32(kSub - 1), zi = _mm256_setzero_si256();
      const __m256i si = _mm256_max_epi32(
          _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(gx, _mm256_cvtepi32_ps(ci)), sub)), top), zi);
      const __m256i sj = _mm256_max_epi32(
          _mm256_min_epi32(_mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(gy, _mm256_cvtepi32_ps(cj)), sub)), top), zi);
      // The sub-cell's byte (record q: 32-bit words 8q … 8q + 7, the bytes from word 4), then the ids at
      // the positions it names (the same cache line).
      const __m256i rec = _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(sub_rec + g)), valid);
      const __m256i base = _mm256_mullo_epi32(rec, _mm256_set1_epi32(kQuadStride / 2));
      const __m256i sidx = _mm256_add_epi32(si, _mm256_mullo_epi32(sj, _mm256_set1_epi32(kSub)));
      const __m256i bw = _mm256_mask_i32gather_epi32(
          _mm256_set1_epi32(-1), words,
          _mm256_add_epi32(_mm256_add_epi32(base, _mm256_set1_epi32(kQuad / 2)), _mm256_srli_epi32(sidx, 2)), valid, 4);
      const __m256i byte = _mm256_and_si256(
          _mm256_srlv_epi32(bw, _mm256_slli_epi32(_mm256_and_si256(sidx, _mm256_set1_epi32(3)), 3)),
          _mm256_set1_epi32(0xFF));
      const __m256i p0 = _mm256_and_si256(byte, _mm256_set1_epi32(0xF)), p1 = _mm256_srli_epi32(byte, 4);
      const __m256i fifteen = _mm256_set1_epi32(0xF);
      const __m256i found = _mm256_andnot_si256(_mm256_cmpeq_epi32(p0, fifteen), valid);
      const __m256i has1 = _mm256_andnot_si256(_mm256_cmpeq_epi32(p1, fifteen), found);
      // Not found (the cell's whole list, or a crowded cell): triangle 0 for now, then the scalar path.
      const __m256i id0 = _mm256_blendv_epi8(zi, quad_id_at(words, base, p0, found), found);
      const __m256i id1 = _mm256_blendv_epi8(none, quad_id_at(words, base, p1, has1), has1);
      alignas(32) int at[8], tri[8];
      const __m256i atv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sub_at + g));
      _mm256_store_si256(reinterpret_cast<__m256i*>(at), atv);
      _mm256_store_si256(reinterpret_cast<__m256i*>(tri), id0);
      for (int k = 0; k < lanes; ++k) tri_buf[at[k]] = tri[k];
      {  // not found: the record's list of up to 8 (in step B'), or a crowded cell's (the scalar path)
        const __m256i crowded = _mm256_cmpeq_epi32(quad_id_at(words, base, zi, valid), _mm256_set1_epi32(0xFFFE));
        const int lost = ~_mm256_movemask_ps(_mm256_castsi256_ps(found)) & ((1 << lanes) - 1);
        const int cm = _mm256_movemask_ps(_mm256_castsi256_ps(crowded));
        n_slow += append_lanes<1>(slow_lists, n_slow, &atv, lost & cm);
        const __m256i w[4] = {atv, _mm256_castps_si256(cx), _mm256_castps_si256(cy), rec};
        n_many += append_lanes<4>(many_lists, n_many, w, lost & ~cm);
      }
      const __m256i v[5] = {atv, _mm256_castps_si256(cx), _mm256_castps_si256(cy), id0, id1};
      n_test += append_lanes<5>(test_lists, n_test, v, _mm256_movemask_ps(_mm256_castsi256_ps(has1)));
    }
    // B'. Points whose sub-cell meets three or more of the cell's candidates: the first that contains
    // the point, else the one nearest to containing it (as the scalar path decides).
    for (int g = 0; g < n_many; g += 8) {
      const auto [lanes, valid, cx, cy] = list_group(many_x, many_y, g, n_many);
      const __m256i rec = _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(many_rec + g)), valid);
      const __m256i base = _mm256_mullo_epi32(rec, _mm256_set1_epi32(kQuadStride / 2));
      __m256i best = quad_id_at(words, base, _mm256_setzero_si256(), valid);
      best = _mm256_and_si256(best, valid);  // unused lanes: triangle 0
      __m256 best_min = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
      __m256i resolved = _mm256_xor_si256(valid, _mm256_set1_epi32(-1));
      for (int c = 0; c < kQuad && _mm256_movemask_ps(_mm256_castsi256_ps(resolved)) != 0xFF; ++c) {
        const __m256i open = _mm256_xor_si256(resolved, _mm256_set1_epi32(-1));
        const __m256i id = quad_id_at(words, base, _mm256_set1_epi32(c), open);
        const __m256i exists = _mm256_andnot_si256(_mm256_cmpeq_epi32(id, none), open);
        alignas(32) int tid[8];
        _mm256_store_si256(reinterpret_cast<__m256i*>(tid), _mm256_and_si256(id, exists));
        const __m256 mn = min_barycentric8(T.test, tid, cx, cy);
        const __m256i better = _mm256_and_si256(exists, _mm256_castps_si256(_mm256_cmp_ps(mn, best_min, _CMP_GT_OQ)));
        best = _mm256_blendv_epi8(best, id, better);
        best_min = _mm256_blendv_ps(best_min, mn, _mm256_castsi256_ps(better));
        const __m256i inside = _mm256_and_si256(exists, _mm256_castps_si256(_mm256_cmp_ps(mn, tol, _CMP_GE_OQ)));
        resolved = _mm256_or_si256(resolved, _mm256_or_si256(inside, _mm256_andnot_si256(exists, open)));
      }
      alignas(32) int tri[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(tri), best);
      for (int k = 0; k < lanes; ++k) tri_buf[many_at[g + k]] = tri[k];
    }
    // C. Inside the first candidate, else the second (the cell or sub-cell is covered by the two).
    for (int g = 0; g < n_test; g += 8) {
      const auto [lanes, valid, cx, cy] = list_group(test_x, test_y, g, n_test);
      const __m256i c0 = _mm256_and_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(test_c0 + g)), valid);
      const __m256i c1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(test_c1 + g));
      alignas(32) int tid[8], best[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(tid), c0);
      const __m256 mn = min_barycentric8(T.test, tid, cx, cy);
      const __m256i in0 = _mm256_castps_si256(_mm256_cmp_ps(mn, tol, _CMP_GE_OQ));
      _mm256_store_si256(reinterpret_cast<__m256i*>(best), _mm256_blendv_epi8(c1, c0, in0));
      for (int k = 0; k < lanes; ++k) tri_buf[test_at[g + k]] = best[k];
    }
    // D. The affine maps of the chosen triangles.
    for (size_t i = chunk; i < end; i += 8) {
      const __m256 cx = _mm256_load_ps(cx_buf + (i - chunk)), cy = _mm256_load_ps(cy_buf + (i - chunk));
      __m256 f[8];
      load_transposed(T.map, tri_buf + (i - chunk), f);  // p0, A − I, φ(p0) − p0
      const __m256 rx = _mm256_sub_ps(cx, f[0]), ry = _mm256_sub_ps(cy, f[1]);
      const __m256 a2 = f[2], a3 = f[3], a4 = f[4], a5 = f[5];
      _mm256_storeu_ps(dx + i, _mm256_fmadd_ps(a2, rx, _mm256_fmadd_ps(a3, ry, f[6])));
      _mm256_storeu_ps(dy + i, _mm256_fmadd_ps(a4, rx, _mm256_fmadd_ps(a5, ry, f[7])));
      if (jac && !beyond[(i - chunk) / 8]) {  // inside: A
        _mm256_storeu_ps(jac + i, _mm256_add_ps(a2, one));
        _mm256_storeu_ps(jac + stride + i, a3);
        _mm256_storeu_ps(jac + 2 * stride + i, a4);
        _mm256_storeu_ps(jac + 3 * stride + i, _mm256_add_ps(a5, one));
      } else if (jac) {  // beyond the box along an axis: I + (A − I)·P, P = diag(in_x, in_y)
        __m256 ccx, ccy, in_x, in_y;
        clamp_to_box(qx + i, qy + i, x0, y0, x1, y1, ccx, ccy, in_x, in_y);
        const __m256 px = _mm256_blendv_ps(zero, one, in_x), py = _mm256_blendv_ps(zero, one, in_y);
        _mm256_storeu_ps(jac + i, _mm256_fmadd_ps(a2, px, one));
        _mm256_storeu_ps(jac + stride + i, _mm256_mul_ps(a3, py));
        _mm256_storeu_ps(jac + 2 * stride + i, _mm256_mul_ps(a4, px));
        _mm256_storeu_ps(jac + 3 * stride + i, _mm256_fmadd_ps(a5, py, one));
      }
    }
    for (int k = 0; k < n_slow; ++k) {
      const size_t i = chunk + static_cast<size_t>(slow_at[k]);
      displacement_one(T, qx[i], qy[i], dx + i, dy + i, jac ? jac + i : nullptr, stride);
    }
  }
  displacement_scalar(T, qx, qy, n8, n, dx, dy, jac, stride);
}

// The body compiled twice: for AVX2 + FMA, and with AVX-512VL (the same 8 lanes and instructions, but
// 32 vector registers, so the many constants and lists of the passes stay in registers).
__attribute__((target("avx2,fma"))) void displacement_avx2(const FloatTables& T, const float* qx, const float* qy,
                                                           size_t n, float* dx, float* dy, float* jac, size_t stride) {
  displacement_avx2_body(T, qx, qy, n, dx, dy, jac, stride);
}
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq,avx512bw"))) void displacement_avx512(
    const FloatTables& T, const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac, size_t stride) {
  displacement_avx2_body(T, qx, qy, n, dx, dy, jac, stride);
}

}  // namespace

void RigWarp::displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                                 size_t stride) const {
  if (pair_.empty()) {  // too many triangles for the 16-bit tables
    Warp2D::displacement_batch(qx, qy, n, dx, dy, jac, stride);
    return;
  }
  const FloatTables T{rec_f_.data(), rec_f_.data() + 8 * tri_.size(), pair_.data(), quad_.data(), crowded_.data(), fx0_, fy0_, fx1_,
                      fy1_, finv_cell_, nx_, ny_};
  static const SimdLevel level = simd_level();
  if (level == SimdLevel::kAvx512) displacement_avx512(T, qx, qy, n, dx, dy, jac, stride);
  else if (level == SimdLevel::kAvx2) displacement_avx2(T, qx, qy, n, dx, dy, jac, stride);
  else displacement_scalar(T, qx, qy, 0, n, dx, dy, jac, stride);
}

}  // namespace anamorph
