// Key-view triangulation on the view sphere (see anamorph/field/view_triangulation.h).
#include "anamorph/field/view_triangulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {
constexpr double kPlaneEps = 1e-10;
}

ViewTriangulation::ViewTriangulation(const std::vector<Eigen::Vector3d>& directions) {
  count_ = directions.size();
  for (size_t i = 0; i < directions.size(); ++i) {
    const Eigen::Vector3d& d = directions[i];
    if (!d.allFinite() || !(d.norm() > 0.0))
      throw InputError("view triangulation: direction " + std::to_string(i) + " is zero or not finite");
    const Eigen::Vector3d u = d.normalized();
    int g = -1;
    for (size_t k = 0; k < dirs_.size(); ++k)
      if (std::atan2(dirs_[k].cross(u).norm(), dirs_[k].dot(u)) < 1e-9) g = static_cast<int>(k);
    if (g < 0) {
      g = static_cast<int>(dirs_.size());
      dirs_.push_back(u);
      group_size_.push_back(0);
    }
    group_of_.push_back(g);
    ++group_size_[g];
  }
  const int m = static_cast<int>(dirs_.size());
  if (m == 0) return;
  if (m == 1) {
    mode_ = Mode::kSingle;
    return;
  }
  // All on one great circle? (the directions span a plane through the origin)
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& d : dirs_) scatter += d * d.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter);
  if (m == 2 || es.eigenvalues()(0) < 1e-12 * es.eigenvalues()(2)) {
    mode_ = Mode::kCircle;
    Eigen::Vector3d n = es.eigenvectors().col(0);
    if (m == 2) {
      const Eigen::Vector3d c = dirs_[0].cross(dirs_[1]);
      if (c.norm() > 1e-9) n = c.normalized();
      else n = Eigen::Vector3d::Zero();  // antipodal pair: the circle through v is used at query time
    }
    circle_normal_ = n;
    if (n.squaredNorm() > 0) {
      circle_e0_ = dirs_[0];
      circle_e1_ = n.cross(circle_e0_).normalized();
      for (int k = 0; k < m; ++k)
        circle_.push_back({std::atan2(dirs_[k].dot(circle_e1_), dirs_[k].dot(circle_e0_)), k});
      std::sort(circle_.begin(), circle_.end());
    }
    return;
  }
  // Convex hull by brute force: a plane through 3 directions with every direction on one side is a
  // hull plane; the directions on it (cocircular ones) are fan-triangulated once, in angular order.
  mode_ = Mode::kHull;
  std::set<std::vector<int>> seen;
  std::vector<std::array<int, 3>> tris;
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b)
      for (int c = b + 1; c < m; ++c) {
        Eigen::Vector3d nrm = (dirs_[b] - dirs_[a]).cross(dirs_[c] - dirs_[a]);
        if (nrm.norm() < 1e-12) continue;
        nrm.normalize();
        int pos = 0, neg = 0;
        std::vector<int> on;
        for (int k = 0; k < m; ++k) {
          const double s = nrm.dot(dirs_[k] - dirs_[a]);
          if (s > kPlaneEps) ++pos;
          else if (s < -kPlaneEps) ++neg;
          else on.push_back(k);
        }
        if (pos > 0 && neg > 0) continue;
        if (pos > 0) nrm = -nrm;  // outward normal
        if (!seen.insert(on).second) continue;
        // Only faces with the origin strictly inside cover part of the sphere.
        if (!(nrm.dot(dirs_[a]) > kPlaneEps)) continue;
        // Order the coplanar set by angle around its centroid (counter-clockwise about nrm).
        Eigen::Vector3d cen = Eigen::Vector3d::Zero();
        for (int k : on) cen += dirs_[k];
        cen /= static_cast<double>(on.size());
        const Eigen::Vector3d e0 = (dirs_[on[0]] - cen).normalized();
        const Eigen::Vector3d e1 = nrm.cross(e0);
        std::vector<std::pair<double, int>> ring;
        for (int k : on) ring.push_back({std::atan2((dirs_[k] - cen).dot(e1), (dirs_[k] - cen).dot(e0)), k});
        std::sort(ring.begin(), ring.end());
        for (size_t t = 1; t + 1 < ring.size(); ++t) tris.push_back({ring[0].second, ring[t].second, ring[t + 1].second});
      }
  std::map<std::pair<int, int>, int> edge_count;
  for (const auto& t : tris) {
    Face f;
    Eigen::Matrix3d p;
    for (int i = 0; i < 3; ++i) {
      f.v[i] = t[i];
      p.col(i) = dirs_[t[i]];
    }
    f.inv = p.inverse();
    faces_.push_back(f);
    for (int i = 0; i < 3; ++i) {
      const int x = t[i], y = t[(i + 1) % 3];
      ++edge_count[{std::min(x, y), std::max(x, y)}];
    }
  }
  for (const auto& [e, cnt] : edge_count)
    if (cnt == 1) boundary_.push_back(e);
}

void ViewTriangulation::edge_weights(int a, int b, const Eigen::Vector3d& v, double* w) const {
  // Cone coefficients of v's projection onto span(p_a, p_b), clamped to the arc's end points.
  const Eigen::Vector3d& pa = dirs_[a];
  const Eigen::Vector3d& pb = dirs_[b];
  const double g = pa.dot(pb), va = v.dot(pa), vb = v.dot(pb);
  const double det = 1.0 - g * g;
  double ca = (va - g * vb) / det, cb = (vb - g * va) / det;
  if (ca < 0) ca = 0;
  if (cb < 0) cb = 0;
  if (ca + cb <= 0) ca = 1;  // v opposite the arc: the nearer end point is undefined, take a
  w[a] += ca / (ca + cb);
  w[b] += cb / (ca + cb);
}

void ViewTriangulation::distinct_weights(const Eigen::Vector3d& v, double* w) const {
  const int m = static_cast<int>(dirs_.size());
  std::fill(w, w + m, 0.0);
  switch (mode_) {
    case Mode::kEmpty:
      return;
    case Mode::kSingle:
      w[0] = 1.0;
      return;
    case Mode::kCircle: {
      if (circle_.empty()) {  // antipodal pair: weight by angle from the first direction
        const double ang = std::acos(std::clamp(v.dot(dirs_[0]), -1.0, 1.0));
        w[1] = ang / std::numbers::pi;
        w[0] = 1.0 - w[1];
        return;
      }
      const double a = std::atan2(v.dot(circle_e1_), v.dot(circle_e0_));
      // Bracketing pair, cyclically.
      size_t hi = 0;
      while (hi < circle_.size() && circle_[hi].first < a) ++hi;
      const size_t lo_i = (hi + circle_.size() - 1) % circle_.size();
      const size_t hi_i = hi % circle_.size();
      double a0 = circle_[lo_i].first, a1 = circle_[hi_i].first;
      const double two_pi = 2.0 * std::numbers::pi;
      double x = a;
      if (a1 <= a0) a1 += two_pi;
      if (x < a0) x += two_pi;
      const double t = (a1 > a0) ? std::clamp((x - a0) / (a1 - a0), 0.0, 1.0) : 0.0;
      w[circle_[lo_i].second] += 1.0 - t;
      w[circle_[hi_i].second] += t;
      return;
    }
    case Mode::kHull: {
      for (const Face& f : faces_) {
        const Eigen::Vector3d c = f.inv * v;
        if (c.minCoeff() >= -1e-12) {
          const double s = c.cwiseMax(0.0).sum();
          for (int i = 0; i < 3; ++i) w[f.v[i]] = std::max(c[i], 0.0) / s;
          return;
        }
      }
      // Outside the covered region: nearest boundary arc.
      int best = -1;
      double best_dot = -2.0;
      std::vector<double> tmp(static_cast<size_t>(m));
      for (size_t e = 0; e < boundary_.size(); ++e) {
        std::fill(tmp.begin(), tmp.end(), 0.0);
        edge_weights(boundary_[e].first, boundary_[e].second, v, tmp.data());
        const Eigen::Vector3d p = (tmp[boundary_[e].first] * dirs_[boundary_[e].first] +
                                   tmp[boundary_[e].second] * dirs_[boundary_[e].second]).normalized();
        const double d = p.dot(v);
        if (d > best_dot) {
          best_dot = d;
          best = static_cast<int>(e);
        }
      }
      if (best >= 0) edge_weights(boundary_[best].first, boundary_[best].second, v, w);
      return;
    }
  }
}

void ViewTriangulation::weights(const Eigen::Vector3d& v_in, std::vector<double>& out) const {
  out.assign(count_, 0.0);
  if (count_ == 0) return;
  const Eigen::Vector3d v = v_in.normalized();
  std::vector<double> w(dirs_.size());
  distinct_weights(v, w.data());
  for (size_t i = 0; i < count_; ++i) out[i] = w[group_of_[i]] / group_size_[group_of_[i]];
}

std::vector<double> ViewTriangulation::weights(const Eigen::Vector3d& v) const {
  std::vector<double> out;
  weights(v, out);
  return out;
}

}  // namespace anamorph
