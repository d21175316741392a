// Construction of the rig warp's point-location tables (see rig/point_location.h), one function per
// phase: triangles → grid → per-cell lists → (compact) cell words and records → sub-cells, or
// (general) the single-triangle shortcut; then, per pose, the float records.
#include "rig/point_location.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph::detail {

PointLocation::PointLocation(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest,
                             const Eigen::Vector4d& box, const RigWarpOptions& options) {
  make_triangles(tris, rest);
  make_grid(box, options.cell_px);
  list_cells(tris, rest);
  if (fits_compact(options)) {
    const std::vector<size_t> quad_cells = encode_compact(options.cell_px);
    fill_subcells(tris, rest, quad_cells, options.cell_px);
  } else {
    keep_general();
  }
}

// Rest-side triangle data (barycentric gradients).
void PointLocation::make_triangles(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest) {
  const Eigen::Index nt = tris.rows();
  tri_.resize(static_cast<size_t>(nt));
  for (Eigen::Index t = 0; t < nt; ++t) {
    const Eigen::Vector2d p0 = rest.row(tris(t, 0)), p1 = rest.row(tris(t, 1)), p2 = rest.row(tris(t, 2));
    const Eigen::Vector2d e1 = p1 - p0, e2 = p2 - p0;
    const double det = e1.x() * e2.y() - e1.y() * e2.x();
    RigTriangle& T = tri_[static_cast<size_t>(t)];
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
}

void PointLocation::make_grid(const Eigen::Vector4d& box, double cell_px) {
  x0_ = box[0];
  y0_ = box[1];
  x1_ = box[2];
  y1_ = box[3];
  inv_cell_ = 1.0 / cell_px;
  // Counted in double and checked before the conversion to int (a huge or non-finite box has none).
  const auto cells = [](double extent) {
    return std::isfinite(extent) ? std::clamp(std::ceil(extent), 1.0, 1e9) : 1e9;
  };
  const double gx = cells((x1_ - x0_) * inv_cell_), gy = cells((y1_ - y0_) * inv_cell_);
  if (gx * gy > 64e6)
    throw InputError("RigWarp: location grid of " + std::to_string(static_cast<long long>(gx)) + "x" +
                     std::to_string(static_cast<long long>(gy)) + " cells is too large; raise cell_px");
  nx_ = static_cast<int>(gx);
  ny_ = static_cast<int>(gy);
  fx0_ = static_cast<float>(x0_);
  fy0_ = static_cast<float>(y0_);
  fx1_ = static_cast<float>(x1_);
  fy1_ = static_cast<float>(y1_);
  finv_cell_ = static_cast<float>(inv_cell_);
}

// The CSR lists of the triangles overlapping each cell: exact clipping of the triangle to each row
// of cells (conservative by 1e-7 cells), counted in a first pass and written in a second.
void PointLocation::list_cells(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest) {
  const Eigen::Index nt = tris.rows();
  cell_start_.assign(grid_cells() + 1, 0);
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
        vx[k] = (rest(tris(t, k), 0) - x0_) * inv_cell_;
        vy[k] = (rest(tris(t, k), 1) - y0_) * inv_cell_;
      }
      const double ymin = std::min({vy[0], vy[1], vy[2]}), ymax = std::max({vy[0], vy[1], vy[2]});
      const int j0 = clamped_cell(std::floor(ymin - 1e-7), ny_);
      const int j1 = clamped_cell(std::floor(ymax + 1e-7), ny_);
      for (int j = j0; j <= j1; ++j) {
        // The triangle's x extent within row j: its vertices in the row and its edges at the row's bounds.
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
        const int i0 = clamped_cell(std::floor(xmin - 1e-7), nx_);
        const int i1 = clamped_cell(std::floor(xmax + 1e-7), nx_);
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
  mean_candidates_ = static_cast<double>(cell_tris_.size()) / static_cast<double>(grid_cells());
}

// The number of non-degenerate candidates of cell c; the first kQuad of them in ids (the rest kNoId).
int PointLocation::valid_candidates(size_t c, uint16_t* ids) const {
  std::fill(ids, ids + kQuad, kNoId);
  int k = 0;
  for (int e = cell_start_[c]; e < cell_start_[c + 1]; ++e) {
    const int t = cell_tris_[static_cast<size_t>(e)];
    if (!std::isfinite(tri_[static_cast<size_t>(t)].g1x)) continue;
    if (k < kQuad) ids[k] = static_cast<uint16_t>(t);
    ++k;
  }
  return k;
}

// Compact tables need 16-bit triangle ids (0 … 0xFFFD; kCrowdedId and kNoId are markers) and 16-bit
// record indices (a record per cell with no valid candidate or more than two, at most 0xFFFF).
bool PointLocation::fits_compact(const RigWarpOptions& options) const {
  if (!options.compact_tables || tri_.size() >= kCrowdedId) return false;
  size_t records = 0;
  uint16_t ids[kQuad];
  for (size_t c = 0; c < grid_cells(); ++c) {
    const int k = valid_candidates(c, ids);
    records += (k < 1 || k > 2) ? 1 : 0;
  }
  return records <= 0xFFFF;
}

// Most-covering candidate first (3×3 samples of cell c): the vector path tests candidates in order and
// stops once every lane has found its triangle.
void PointLocation::order_by_coverage(size_t c, double cell_px, uint16_t* ids, int k) const {
  int hits[kQuad] = {};
  const double cx0 = x0_ + static_cast<double>(c % static_cast<size_t>(nx_)) * cell_px;
  const double cy0 = y0_ + static_cast<double>(c / static_cast<size_t>(nx_)) * cell_px;
  for (int sy = 0; sy < 3; ++sy)
    for (int sx = 0; sx < 3; ++sx) {
      const double px = cx0 + (sx + 0.5) / 3.0 * cell_px, py = cy0 + (sy + 0.5) / 3.0 * cell_px;
      for (int a = 0; a < k; ++a) {
        const RigTriangle& T = tri_[ids[a]];
        const double l1 = T.g1x * (px - T.px) + T.g1y * (py - T.py),
                     l2 = T.g2x * (px - T.px) + T.g2y * (py - T.py);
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

// One word per cell (one or two candidates), else a record (3–8 candidates; the sub-cell bytes are
// filled by fill_subcells) or, for a crowded cell, a record pointing into crowded_. Returns the cell
// of each record.
std::vector<size_t> PointLocation::encode_compact(double cell_px) {
  const size_t cells = grid_cells();
  std::vector<size_t> quad_cells;
  pair_.assign(cells, 0xFFFFFFFFu);
  for (size_t c = 0; c < cells; ++c) {
    uint16_t ids[kQuad];
    const int k = valid_candidates(c, ids);
    if (k >= 2 && k <= kQuad) order_by_coverage(c, cell_px, ids, k);
    if (k >= 1 && k <= 2) {
      pair_[c] = uint32_t{ids[0]} | (uint32_t{ids[1]} << 16);
      continue;
    }
    const size_t q = quad_.size() / kQuadStride;  // < 0xFFFF (fits_compact)
    pair_[c] = kNoId | (static_cast<uint32_t>(q) << 16);
    if (k == 0 ||
        k > kQuad) {  // every candidate (slivers too) in crowded_: kCrowdedId, offset (2 × 16 bits), count
      const uint32_t off = static_cast<uint32_t>(crowded_.size());
      const int count = cell_start_[c + 1] - cell_start_[c];
      for (int e = cell_start_[c]; e < cell_start_[c + 1]; ++e)
        crowded_.push_back(cell_tris_[static_cast<size_t>(e)]);
      ids[0] = kCrowdedId;
      ids[1] = static_cast<uint16_t>(off & 0xFFFFu);
      ids[2] = static_cast<uint16_t>(off >> 16);
      ids[3] = static_cast<uint16_t>(std::min(count, 0xFFFF));
    }
    quad_.insert(quad_.end(), ids, ids + kQuad);
    quad_.insert(quad_.end(), kSubWords / 2, kNoId);  // sub-cell bytes: 0xFF until filled
    quad_cells.push_back(c);
  }
  return quad_cells;
}

// The sub-cell bytes of every record (in parallel); the CSR lists are dropped.
void PointLocation::fill_subcells(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest,
                                  const std::vector<size_t>& quad_cells, double cell_px) {
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, quad_cells.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t qi = r.begin(); qi < r.end(); ++qi)
          fill_subcell_bytes(tris, rest, quad_cells[qi], quad_.data() + qi * kQuadStride, cell_px);
      });
  std::vector<int>().swap(cell_start_);
  std::vector<int>().swap(cell_tris_);
  quad_.shrink_to_fit();
  crowded_.shrink_to_fit();
}

// Record rec of cell c: per sub-cell a byte with the positions (4 bits each, in the record's id list;
// the one covering more of the sub-cell first, 0xF for none) of the one or two candidates that overlap
// the sub-cell grown by 1e-4 cells, else 0xFF (the cell's list).
void PointLocation::fill_subcell_bytes(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& rest, size_t c,
                                       uint16_t* rec, double cell_px) const {
  int k = 0;
  while (k < kQuad && rec[k] < kCrowdedId) ++k;
  if (k < 3) return;  // a crowded cell (kCrowdedId): its list only
  const double sub = cell_px / kSub, grow = 1e-4 * cell_px;
  const double cx0 = x0_ + static_cast<double>(c % static_cast<size_t>(nx_)) * cell_px;
  const double cy0 = y0_ + static_cast<double>(c / static_cast<size_t>(nx_)) * cell_px;
  // Separating axes per candidate: its bounding box, and its three edge lines evaluated once at the
  // (kSub + 1)² sub-cell corners (a sub-cell is outside an edge when all its corners are, by more
  // than the growth).
  bool over[kQuad][kSubWords];
  for (int a = 0; a < k; ++a) {
    Eigen::Vector2d v[3];
    for (int i = 0; i < 3; ++i) v[i] = rest.row(tris(rec[a], i)).transpose();
    const double bx0 = std::min({v[0].x(), v[1].x(), v[2].x()}),
                 bx1 = std::max({v[0].x(), v[1].x(), v[2].x()});
    const double by0 = std::min({v[0].y(), v[1].y(), v[2].y()}),
                 by1 = std::max({v[0].y(), v[1].y(), v[2].y()});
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
      const double sx0 = cx0 + i * sub - grow, sx1 = cx0 + (i + 1) * sub + grow;
      const double sy0 = cy0 + j * sub - grow, sy1 = cy0 + (j + 1) * sub + grow;
      bool o = !(bx1 < sx0 || bx0 > sx1 || by1 < sy0 || by0 > sy1);
      for (int e = 0; e < 3 && o; ++e) {
        const double* f = val[e];
        const double most = std::max({f[j * (kSub + 1) + i], f[j * (kSub + 1) + i + 1],
                                      f[(j + 1) * (kSub + 1) + i], f[(j + 1) * (kSub + 1) + i + 1]});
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
      const RigTriangle& T0 = tri_[static_cast<size_t>(rec[hit[0]])];
      for (int sy = 0; sy < 3; ++sy)
        for (int sx = 0; sx < 3; ++sx) {
          const double px = bx + (sx + 0.5) / 3.0 * sub, py = by + (sy + 0.5) / 3.0 * sub;
          const double l1 = T0.g1x * (px - T0.px) + T0.g1y * (py - T0.py),
                       l2 = T0.g2x * (px - T0.px) + T0.g2y * (py - T0.py);
          ++cover[std::min(std::min(l1, l2), 1.0 - l1 - l2) >= 0.0 ? 0 : 1];
        }
      if (cover[1] > cover[0]) std::swap(hit[0], hit[1]);
    }
    bytes[w] = static_cast<uint8_t>(hit[0] | ((nh == 2 ? hit[1] : 0xF) << 4));
  }
}

// Large rigs: the CSR lists stay, plus each cell's only triangle (−1 when it has several).
void PointLocation::keep_general() {
  cell_.resize(grid_cells());
  for (size_t c = 0; c < cell_.size(); ++c)
    cell_[c] =
        cell_start_[c + 1] - cell_start_[c] == 1 ? cell_tris_[static_cast<size_t>(cell_start_[c])] : -1;
}

void PointLocation::set_pose(const Eigen::MatrixX3i& tris, const Eigen::MatrixX2d& deformed,
                             const std::vector<uint8_t>* still) {
  if (still)
    still_ = *still;
  else
    still_.clear();
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    RigTriangle& T = tri_[static_cast<size_t>(t)];
    const Eigen::Vector2d o = deformed.row(tris(t, 0)), a = deformed.row(tris(t, 1)),
                          b = deformed.row(tris(t, 2));
    T.ox = o.x();
    T.oy = o.y();
    T.d1x = a.x() - o.x();
    T.d1y = a.y() - o.y();
    T.d2x = b.x() - o.x();
    T.d2y = b.y() - o.y();
  }
  if (compact()) write_float_records();
}

// Two records of 8 floats per triangle, 32-byte aligned: its affine map, then (in the second half of
// the array) its containment test. Every lookup reads a map; only points in cells with more than one
// candidate read tests, so the maps alone share the cache lines (two triangles per line).
void PointLocation::write_float_records() {
  const size_t nt = tri_.size();
  rec_f_.assign(16 * nt, 0.f);
  for (size_t t = 0; t < nt; ++t) {
    const RigTriangle& T = tri_[t];
    float* a = rec_f_.data() + 8 * t;
    float* b = rec_f_.data() + 8 * (nt + t);
    const bool ok = std::isfinite(T.g1x);  // degenerate skirt slivers: never chosen as containing
    const float nan = std::numeric_limits<float>::quiet_NaN();
    a[0] = static_cast<float>(T.px);
    a[1] = static_cast<float>(T.py);
    b[0] = a[0];
    b[1] = a[1];
    b[2] = ok ? static_cast<float>(T.g1x) : nan;
    b[3] = ok ? static_cast<float>(T.g1y) : nan;
    b[4] = ok ? static_cast<float>(T.g2x) : nan;
    b[5] = ok ? static_cast<float>(T.g2y) : nan;
    if (still(t)) continue;  // the exact identity: a[2..7] stay 0
    a[2] = ok ? static_cast<float>(T.d1x * T.g1x + T.d2x * T.g2x - 1.0) : 0.f;
    a[3] = ok ? static_cast<float>(T.d1x * T.g1y + T.d2x * T.g2y) : 0.f;
    a[4] = ok ? static_cast<float>(T.d1y * T.g1x + T.d2y * T.g2x) : 0.f;
    a[5] = ok ? static_cast<float>(T.d1y * T.g1y + T.d2y * T.g2y - 1.0) : 0.f;
    a[6] = static_cast<float>(T.ox - T.px);
    a[7] = static_cast<float>(T.oy - T.py);
  }
}

FloatTables PointLocation::float_tables() const {
  return {rec_f_.data(),
          rec_f_.data() + 8 * tri_.size(),
          pair_.data(),
          quad_.data(),
          crowded_.data(),
          fx0_,
          fy0_,
          fx1_,
          fy1_,
          finv_cell_,
          nx_,
          ny_};
}

const uint32_t* PointLocation::cell_words() const {
  return compact() ? pair_.data() : reinterpret_cast<const uint32_t*>(cell_.data());
}

size_t PointLocation::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return sizeof(*this) + bytes(tri_) + bytes(cell_start_) + bytes(cell_tris_) + bytes(cell_) + bytes(rec_f_) +
         bytes(pair_) + bytes(quad_) + bytes(crowded_);
}

}  // namespace anamorph::detail
