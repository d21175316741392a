// Key-view triangulation on the view sphere (see anamorph/field/view_triangulation.h).
#include "anamorph/field/view_triangulation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <set>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

constexpr double kSameDirection = 1e-9;  // rad: closer directions are one
constexpr double kPlaneEps = 1e-10;      // distance to a plane still counted as on it
constexpr double kOriginEps = 1e-12;     // a covering face's plane passes at least this far from 0
constexpr double kOnEdge = 1e-14;        // v·e/|e| below this: v is on the edge (Wachspress limit)

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

bool lexicographic_less(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

// Cone coefficients of v on the arc (a, b), clamped to it and normalised: the weights a face gives
// on its edge (a, b).
std::pair<double, double> arc_weights(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                      const Eigen::Vector3d& v) {
  const double g = a.dot(b), va = v.dot(a), vb = v.dot(b);
  double ca = std::max(va - g * vb, 0.0), cb = std::max(vb - g * va, 0.0);  // × (1 − g²) > 0
  if (ca + cb <= 0.0) ca = 1.0;
  return {ca / (ca + cb), cb / (ca + cb)};
}

}  // namespace

ViewTriangulation::ViewTriangulation(const std::vector<Eigen::Vector3d>& directions) {
  count_ = directions.size();
  std::vector<Eigen::Vector3d> unit(count_);
  for (size_t i = 0; i < count_; ++i) {
    const Eigen::Vector3d& d = directions[i];
    if (!d.allFinite() || !(d.norm() > 0.0))
      throw InputError("view triangulation: direction " + std::to_string(i) + " is zero or not finite");
    unit[i] = d.normalized();
  }
  // Canonical order: everything below depends on the set of directions only, not on their order.
  std::vector<size_t> order(count_);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return lexicographic_less(unit[a], unit[b]); });
  group_of_.assign(count_, -1);
  for (size_t i : order) {
    int g = -1;
    for (size_t k = 0; k < dirs_.size() && g < 0; ++k)
      if (angle_between(dirs_[k], unit[i]) < kSameDirection) g = static_cast<int>(k);
    if (g < 0) {
      g = static_cast<int>(dirs_.size());
      dirs_.push_back(unit[i]);
      group_size_.push_back(0);
    }
    group_of_[i] = g;
    ++group_size_[static_cast<size_t>(g)];
  }
  real_count_ = dirs_.size();
  const size_t m = real_count_;
  if (m == 0) return;
  if (m == 1) {
    mode_ = Mode::kSingle;
    return;
  }
  if (m == 2 && angle_between(dirs_[0], dirs_[1]) > std::numbers::pi - kSameDirection) {
    mode_ = Mode::kAntipodal;  // every plane through them is alike: weight by angle
    return;
  }
  mode_ = Mode::kFaces;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < m; ++k) sum += dirs_[k];

  // A flat set (all views on one circle) has no solid hull: close it first. The plane through the
  // views: p0, the view farthest from it, and the view farthest from their line.
  size_t far = 1;
  for (size_t k = 2; k < m; ++k)
    if ((dirs_[k] - dirs_[0]).squaredNorm() > (dirs_[far] - dirs_[0]).squaredNorm()) far = k;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (size_t k = 1; k < m; ++k) {
    const Eigen::Vector3d c = (dirs_[far] - dirs_[0]).cross(dirs_[k] - dirs_[0]);
    if (c.squaredNorm() > normal.squaredNorm()) normal = c;
  }
  bool flat = true;
  if (normal.norm() > 1e-12) {
    normal.normalize();
    for (size_t k = 0; k < m && flat; ++k) flat = std::abs(normal.dot(dirs_[k] - dirs_[0])) <= kPlaneEps;
  } else {
    normal = dirs_[0].cross(dirs_[far]).normalized();  // two views (or a tiny cluster): their great circle
  }
  if (flat) {
    if (std::abs(normal.dot(dirs_[0])) <= kPlaneEps) {  // a great circle: its poles
      add_virtual(normal);
      add_virtual(-normal);
    } else {  // a small circle (views at one elevation): −c lies on the plane's other side
      add_virtual(-sum.normalized());
    }
  }
  // c = sum/|sum| is a positive combination of all views, so inside their cone, and the hull with −c
  // contains the origin strictly. (sum = 0 means the origin is inside already.)
  if (!build_hull() && sum.norm() > 1e-12 && add_virtual(-sum.normalized())) build_hull();

  // Each virtual direction's weight goes to the real views it shares a face with, in equal shares.
  shares_.assign(dirs_.size() - m, {});
  for (size_t j = m; j < dirs_.size(); ++j) {
    std::set<int> near;
    for (const Face& f : faces_)
      if (std::find(f.corners.begin(), f.corners.end(), static_cast<int>(j)) != f.corners.end())
        for (int c : f.corners)
          if (c < static_cast<int>(m)) near.insert(c);
    if (near.empty())
      for (size_t k = 0; k < m; ++k) near.insert(static_cast<int>(k));
    for (int c : near) shares_[j - m].push_back({c, 1.0 / static_cast<double>(near.size())});
  }
}

bool ViewTriangulation::add_virtual(const Eigen::Vector3d& u) {
  for (const auto& d : dirs_)
    if (angle_between(d, u) < kSameDirection) return false;
  dirs_.push_back(u);
  return true;
}

bool ViewTriangulation::build_hull() {
  // Gift wrapping: from a hull edge, the plane through it is turned about it until every direction lies
  // on its inner side; all the directions on that plane (cocircular ones) make one polygon face, whose
  // edges lead to the next faces. O(faces × directions). The set is not flat (flat sets are closed
  // first), and points on a sphere are all hull vertices.
  faces_.clear();
  const int n = static_cast<int>(dirs_.size());
  const auto& p = dirs_;
  // A first edge: a = the smallest x (direction 0: they are sorted), b such that every direction lies
  // on one side of the vertical plane through a and b (a 2D hull edge of the xy projection).
  const int a = 0;
  int b = -1;
  for (int k = 1; k < n; ++k) {
    const Eigen::Vector2d dk = (p[k] - p[a]).head<2>();
    if (dk.squaredNorm() < 1e-24) continue;
    if (b < 0) {
      b = k;
      continue;
    }
    const Eigen::Vector2d db = (p[b] - p[a]).head<2>();
    const double cr = db.x() * dk.y() - db.y() * dk.x();
    if (cr < -kPlaneEps * db.norm() * dk.norm() ||
        (std::abs(cr) <= kPlaneEps * db.norm() * dk.norm() && dk.squaredNorm() > db.squaredNorm()))
      b = k;
  }
  if (b < 0) return false;

  bool origin_inside = true;
  std::set<std::pair<int, int>> done;  // directed edges of the faces made
  std::set<std::vector<int>> seen;
  std::vector<std::pair<int, int>> open_edges = {{a, b}};  // the next face has u → v among its corners
  while (!open_edges.empty()) {
    const auto [u, v] = open_edges.back();
    open_edges.pop_back();
    if (done.count({u, v})) continue;
    // Turn the plane about u → v: a direction outside the candidate plane becomes the candidate.
    int c = -1;
    Eigen::Vector3d nrm = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) {
      if (k == u || k == v) continue;
      if (c >= 0 && nrm.dot(p[k] - p[u]) <= kPlaneEps) continue;
      const Eigen::Vector3d cand = (p[v] - p[u]).cross(p[k] - p[u]);
      if (!(cand.norm() > 1e-300)) continue;
      c = k;
      nrm = cand.normalized();
    }
    if (c < 0) continue;
    const double off = nrm.dot(p[u]);
    std::vector<int> on;
    for (int k = 0; k < n; ++k)
      if (std::abs(nrm.dot(p[k]) - off) <= kPlaneEps || k == u || k == v || k == c) on.push_back(k);
    // Corners counter-clockwise about the outward normal, by angle around their centroid.
    Eigen::Vector3d cen = Eigen::Vector3d::Zero();
    for (int k : on) cen += p[k];
    cen /= static_cast<double>(on.size());
    const Eigen::Vector3d e0 = (p[on[0]] - cen).normalized();
    const Eigen::Vector3d e1 = nrm.cross(e0);
    std::vector<std::pair<double, int>> ring;
    for (int k : on) ring.push_back({std::atan2((p[k] - cen).dot(e1), (p[k] - cen).dot(e0)), k});
    std::sort(ring.begin(), ring.end());
    std::vector<int> corners;
    for (const auto& r : ring) corners.push_back(r.second);
    const size_t k = corners.size();
    for (size_t i = 0; i < k; ++i) {
      const int x = corners[i], y = corners[(i + 1) % k];
      done.insert({x, y});
      if (!done.count({y, x})) open_edges.push_back({y, x});
    }
    done.insert({u, v});
    if (!seen.insert(on).second) continue;  // `on` is sorted
    if (!(off > kOriginEps)) {              // faces the origin or passes through it: covers nothing
      origin_inside = false;
      continue;
    }
    Face f;
    f.corners = std::move(corners);
    for (size_t i = 0; i < k; ++i) {
      const Eigen::Vector3d& q0 = p[static_cast<size_t>(f.corners[(i + k - 1) % k])];
      const Eigen::Vector3d& q1 = p[static_cast<size_t>(f.corners[i])];
      const Eigen::Vector3d& q2 = p[static_cast<size_t>(f.corners[(i + 1) % k])];
      f.edges.push_back(q1.cross(q2));
      f.edge_norm.push_back(f.edges.back().norm());
      f.corner_det.push_back(q0.dot(q1.cross(q2)));
    }
    faces_.push_back(std::move(f));
  }
  return origin_inside;
}

void ViewTriangulation::face_weights(const Face& f, const Eigen::Vector3d& v, double* w) const {
  const size_t k = f.corners.size();
  // a_j = det(v, q_j, q_{j+1}) ∝ the area of (x, q_j, q_{j+1}), x = where the ray v meets the face's
  // plane (the factor is the same for every j and cancels).
  double a[64];
  std::vector<double> big;
  double* av = a;
  if (k > 64) {
    big.resize(k);
    av = big.data();
  }
  size_t nearest = 0;
  double nearest_dist = std::numeric_limits<double>::infinity();
  for (size_t j = 0; j < k; ++j) {
    av[j] = std::max(f.edges[j].dot(v), 0.0);
    const double d = av[j] / f.edge_norm[j];
    if (d < nearest_dist) {
      nearest_dist = d;
      nearest = j;
    }
  }
  if (k == 3) {  // barycentric: corner i ∝ the area opposite it
    const double s = av[0] + av[1] + av[2];
    if (s > 0.0) {
      for (size_t i = 0; i < 3; ++i) w[f.corners[i]] += av[(i + 1) % 3] / s;
      return;
    }
  }
  if (nearest_dist < kOnEdge || k == 3) {  // on an edge: linear along it
    const int ca = f.corners[nearest], cb = f.corners[(nearest + 1) % k];
    const auto [wa, wb] = arc_weights(dirs_[static_cast<size_t>(ca)], dirs_[static_cast<size_t>(cb)], v);
    w[ca] += wa;
    w[cb] += wb;
    return;
  }
  // Wachspress: w_i ∝ C_i / (a_{i−1}·a_i), in logarithms so that large rings neither overflow nor
  // underflow.
  double lmax = -std::numeric_limits<double>::infinity();
  std::vector<double> l(k);
  for (size_t i = 0; i < k; ++i) {
    l[i] = std::log(f.corner_det[i]) - std::log(av[(i + k - 1) % k]) - std::log(av[i]);
    lmax = std::max(lmax, l[i]);
  }
  double s = 0.0;
  for (size_t i = 0; i < k; ++i) s += (l[i] = std::exp(l[i] - lmax));
  for (size_t i = 0; i < k; ++i) w[f.corners[i]] += l[i] / s;
}

void ViewTriangulation::distinct_weights(const Eigen::Vector3d& v, double* w) const {
  std::fill(w, w + dirs_.size(), 0.0);
  switch (mode_) {
    case Mode::kEmpty:
      return;
    case Mode::kSingle:
      w[0] = 1.0;
      return;
    case Mode::kAntipodal:
      w[1] = angle_between(v, dirs_[0]) / std::numbers::pi;
      w[0] = 1.0 - w[1];
      return;
    case Mode::kFaces:
      break;
  }
  // At a view's own direction its weight is exactly 1.
  size_t at = dirs_.size();
  for (size_t i = 0; i < dirs_.size() && at == dirs_.size(); ++i)
    if ((v - dirs_[i]).squaredNorm() < kSameDirection * kSameDirection) at = i;
  if (at < dirs_.size()) {
    w[at] = 1.0;
  } else {
    // The face whose cone holds v: the one where v is farthest inside (on a shared edge either gives the
    // same weights; in a gap left by rounding the least outside one).
    const Face* best = nullptr;
    double best_inside = -std::numeric_limits<double>::infinity();
    for (const Face& f : faces_) {
      double inside = std::numeric_limits<double>::infinity();
      for (size_t j = 0; j < f.edges.size() && inside > best_inside; ++j)
        inside = std::min(inside, f.edges[j].dot(v) / f.edge_norm[j]);
      if (inside > best_inside) {
        best_inside = inside;
        best = &f;
      }
    }
    if (!best) {  // no face at all (cannot happen for a closed hull): the views share equally
      for (size_t i = 0; i < real_count_; ++i) w[i] = 1.0 / static_cast<double>(real_count_);
      return;
    }
    face_weights(*best, v, w);
  }
  for (size_t j = real_count_; j < dirs_.size(); ++j) {
    if (w[j] == 0.0) continue;
    for (const auto& [r, share] : shares_[j - real_count_]) w[r] += w[j] * share;
    w[j] = 0.0;
  }
}

void ViewTriangulation::weights(const Eigen::Vector3d& v_in, std::vector<double>& out) const {
  if (!v_in.allFinite() || !(v_in.norm() > 0.0))
    throw InputError("view triangulation: the query direction is zero or not finite");
  out.assign(count_, 0.0);
  if (count_ == 0) return;
  const Eigen::Vector3d v = v_in.normalized();
  double local[64];
  std::vector<double> big;
  double* w = local;
  if (dirs_.size() > 64) {
    big.resize(dirs_.size());
    w = big.data();
  }
  distinct_weights(v, w);
  double total = 0.0;
  for (size_t i = 0; i < real_count_; ++i) total += w[i];
  for (size_t i = 0; i < count_; ++i) {
    const auto g = static_cast<size_t>(group_of_[i]);
    out[i] = w[g] / (total * group_size_[g]);
  }
}

std::vector<double> ViewTriangulation::weights(const Eigen::Vector3d& v) const {
  std::vector<double> out;
  weights(v, out);
  return out;
}

}  // namespace anamorph
