// The rig's warp φ (see rig_warp.h): the rest and skirt geometry, the pose, and the double-precision
// map. The point-location tables are rig/point_location.{h,cpp}; the float path (displacement_batch)
// is rig/rig_warp_float.cpp.
#include "anamorph/rig/rig_warp.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "rig/point_location.h"

namespace anamorph {

namespace {

// Skirt points follow their nearest boundary vertex (a mesh vertex of a skirt triangle).
std::vector<int> skirt_anchors(const RigMesh& m) {
  const Eigen::Index nv = m.vertices.rows(), ns = m.skirt_points.rows();
  std::vector<int> boundary;
  std::vector<bool> on(static_cast<size_t>(nv), false);
  for (Eigen::Index i = 0; i < m.skirt_triangles.size(); ++i) {
    const int v = m.skirt_triangles.data()[i];
    if (v < nv) on[static_cast<size_t>(v)] = true;
  }
  for (Eigen::Index v = 0; v < nv; ++v)
    if (on[static_cast<size_t>(v)]) boundary.push_back(static_cast<int>(v));
  if (boundary.empty()) boundary.push_back(0);
  std::vector<int> anchor(static_cast<size_t>(ns));
  for (Eigen::Index s = 0; s < ns; ++s) {
    double best = std::numeric_limits<double>::infinity();
    for (int v : boundary) {
      const double d = (m.vertices.row(v) - m.skirt_points.row(s)).squaredNorm();
      if (d < best) {
        best = d;
        anchor[static_cast<size_t>(s)] = v;
      }
    }
  }
  return anchor;
}

}  // namespace

RigWarp::RigWarp(const Rig& rig, const RigWarpOptions& options) : options_(options) {
  const RigMesh& m = rig.mesh;
  if (!(options.cell_px > 0.0) || !std::isfinite(options.cell_px))
    throw InputError("RigWarp: cell_px must be > 0, got " + std::to_string(options.cell_px));
  if (m.skirt_triangles.rows() == 0 || m.triangles.rows() == 0)
    throw InputError("RigWarp: the rig mesh has no triangles or no skirt");
  if (!(m.skirt_box[2] > m.skirt_box[0] && m.skirt_box[3] > m.skirt_box[1]))
    throw InputError("RigWarp: empty skirt box");
  num_rig_ = static_cast<int>(m.triangles.rows());
  tris_.resize(m.triangles.rows() + m.skirt_triangles.rows(), 3);
  tris_ << m.triangles, m.skirt_triangles;
  rest_.resize(m.vertices.rows() + m.skirt_points.rows(), 2);
  rest_ << m.vertices, m.skirt_points;
  skirt_anchor_ = skirt_anchors(m);
  // Cut to a region: every skirt point lies on the region's border or outside it (the box, the
  // border's own vertices, outlines outside the region), so it stays at rest: the map is the identity
  // outside the region.
  fixed_skirt_ = !rig.silhouette.region.empty();
  if (fixed_skirt_) std::fill(skirt_anchor_.begin(), skirt_anchor_.end(), -1);
  loc_ = std::make_unique<detail::PointLocation>(tris_, rest_, m.skirt_box, options);
  set_pose(rig);
}

RigWarp::RigWarp(const RigWarp& o)
    : options_(o.options_),
      num_rig_(o.num_rig_),
      tris_(o.tris_),
      rest_(o.rest_),
      deformed_(o.deformed_),
      skirt_anchor_(o.skirt_anchor_),
      fixed_skirt_(o.fixed_skirt_),
      loc_(o.loc_ ? std::make_unique<detail::PointLocation>(*o.loc_) : nullptr) {}
RigWarp::RigWarp(RigWarp&& o) noexcept = default;
RigWarp& RigWarp::operator=(const RigWarp& o) {
  if (this != &o) *this = RigWarp(o);
  return *this;
}
RigWarp& RigWarp::operator=(RigWarp&& o) noexcept = default;
RigWarp::~RigWarp() = default;

void RigWarp::set_pose(const Rig& rig) {
  const Eigen::Index nv = rig.mesh.vertices.rows();
  if (nv + static_cast<Eigen::Index>(skirt_anchor_.size()) != rest_.rows())
    throw InputError("RigWarp::set_pose: the rig's mesh differs from the one the warp was built for");
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  Eigen::MatrixX2d D(rest_.rows(), 2);
  D.topRows(nv) = X;
  for (size_t s = 0; s < skirt_anchor_.size(); ++s) {
    const int a = skirt_anchor_[s];
    const Eigen::Index r = nv + static_cast<Eigen::Index>(s);
    D.row(r) = a < 0 ? Eigen::RowVector2d(rest_.row(r))
                     : Eigen::RowVector2d(rest_.row(r) + (X.row(a) - rest_.row(a)));
  }
  deformed_ = D;
  if (!fixed_skirt_) {
    loc_->set_pose(tris_, D);
    return;
  }
  // Triangles whose vertices are all exactly at rest map exactly as the identity (no rounding of a
  // nearly-identity affine map), so that what lies outside the region keeps its bits.
  std::vector<uint8_t> at_rest(static_cast<size_t>(D.rows())), still(static_cast<size_t>(tris_.rows()));
  for (Eigen::Index i = 0; i < D.rows(); ++i)
    at_rest[static_cast<size_t>(i)] = D(i, 0) == rest_(i, 0) && D(i, 1) == rest_(i, 1);
  for (Eigen::Index t = 0; t < tris_.rows(); ++t)
    still[static_cast<size_t>(t)] = at_rest[static_cast<size_t>(tris_(t, 0))] &&
                                    at_rest[static_cast<size_t>(tris_(t, 1))] &&
                                    at_rest[static_cast<size_t>(tris_(t, 2))];
  loc_->set_pose(tris_, D, &still);
}

inline int RigWarp::eval_inside(double x, double y, double* out, double* jac) const {
  double l1 = 0, l2 = 0;
  const int t = loc_->find(x, y, l1, l2);
  if (t < 0 || loc_->still(static_cast<size_t>(t))) {  // t < 0 cannot happen for a box fully covered
    out[0] = x;                                        // by the skirt; stay defined anyway
    out[1] = y;
    if (jac) jac[0] = 1, jac[1] = 0, jac[2] = 0, jac[3] = 1;
    return t;
  }
  const detail::RigTriangle& T = loc_->triangle(static_cast<size_t>(t));
  out[0] = T.ox + l1 * T.d1x + l2 * T.d2x;
  out[1] = T.oy + l1 * T.d1y + l2 * T.d2y;
  if (jac) {  // A = [d1 d2] [∇λ1ᵀ; ∇λ2ᵀ]
    jac[0] = T.d1x * T.g1x + T.d2x * T.g2x;
    jac[1] = T.d1x * T.g1y + T.d2x * T.g2y;
    jac[2] = T.d1y * T.g1x + T.d2y * T.g2x;
    jac[3] = T.d1y * T.g1y + T.d2y * T.g2y;
  }
  return t;
}

inline void RigWarp::eval(double x, double y, double* out, double* jac) const {
  const double x0 = loc_->x0(), y0 = loc_->y0(), x1 = loc_->x1(), y1 = loc_->y1();
  const bool in_x = x >= x0 && x <= x1, in_y = y >= y0 && y <= y1;
  if (in_x && in_y) {
    eval_inside(x, y, out, jac);
    return;
  }
  // Beyond the box: φ(p) + (q − p), p the closest box point; Dφ = A·P + (I − P), P = diag(in_x, in_y).
  const double cx = std::clamp(x, x0, x1), cy = std::clamp(y, y0, y1);
  double j[4];
  const int t = eval_inside(cx, cy, out, jac ? j : nullptr);
  if (t >= 0 && loc_->still(static_cast<size_t>(t))) {  // identity there: exactly q beyond it too
    out[0] = x;
    out[1] = y;
    if (jac) jac[0] = 1, jac[1] = 0, jac[2] = 0, jac[3] = 1;
    return;
  }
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
  const detail::PointLocation& L = *loc_;
  const uint32_t* words = L.cell_words();
  const uint32_t first_id = L.cell_word_mask();
  auto range = [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) {
      if (i + 16 < e) __builtin_prefetch(&words[L.cell_of(q[2 * i + 32], q[2 * i + 33])]);
      if (i + 8 < e) {
        const uint32_t t = words[L.cell_of(q[2 * i + 16], q[2 * i + 17])] & first_id;
        if (t < L.num_triangles()) __builtin_prefetch(&L.triangle(t));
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

bool RigWarp::affine_triangulation(AffineTriangulation* out) const {
  if (out) {
    out->triangles = tris_;
    out->rest = rest_;
    out->deformed = deformed_;
    const Eigen::Vector2d lo = rest_.colwise().minCoeff(), hi = rest_.colwise().maxCoeff();
    out->box << lo.x(), lo.y(), hi.x(), hi.y();
  }
  return true;
}

int RigWarp::locate(const Eigen::Vector2d& q) const {
  const detail::PointLocation& L = *loc_;
  if (!(q.x() >= L.x0() && q.x() <= L.x1() && q.y() >= L.y0() && q.y() <= L.y1())) return -1;
  double l1, l2;
  return L.find(q.x(), q.y(), l1, l2);
}

size_t RigWarp::memory_bytes() const {
  return sizeof(*this) + skirt_anchor_.capacity() * sizeof(int) + loc_->memory_bytes() +
         static_cast<size_t>(tris_.size() * sizeof(int) + (rest_.size() + deformed_.size()) * sizeof(double));
}

double RigWarp::mean_candidates() const { return loc_->mean_candidates(); }

size_t RigWarp::grid_cells() const { return loc_->grid_cells(); }

}  // namespace anamorph
