// Binding splats to a skinned mesh's skeleton (see anamorph/apply/bind_splats.h, docs/design.md §28).
#include "anamorph/apply/bind_splats.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/model/splat_skin.h"

namespace anamorph {

namespace {

using Vec3 = Eigen::Vector3d;

// One triangle of a skinned mesh.
struct Tri {
  Vec3 a, b, c;
  int mesh = 0, face = 0;
};

// The closest point of triangle abc to p (Ericson, Real-Time Collision Detection §5.1.5) as barycentric
// weights of a, b, c: a point in a vertex's region gets exactly (1, 0, 0) (or its permutation).
Vec3 closest_barycentric(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return {1, 0, 0};  // a degenerate triangle: its first corner
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

// A bounding-volume hierarchy over triangles (median splits of the centroids, leaves of ≤ 4).
class TriangleTree {
 public:
  explicit TriangleTree(std::vector<Tri> tris) : tris_(std::move(tris)) {
    order_.resize(tris_.size());
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
    if (!tris_.empty()) build(0, static_cast<int>(tris_.size()));
  }

  struct Hit {
    int tri = -1;
    Vec3 bary = Vec3::Zero();
    double distance2 = std::numeric_limits<double>::infinity();
  };

  Hit nearest(const Vec3& p) const {
    Hit best;
    if (nodes_.empty()) return best;
    std::vector<int> stack = {0};
    while (!stack.empty()) {
      const Node& n = nodes_[static_cast<size_t>(stack.back())];
      stack.pop_back();
      if (box_distance2(n, p) >= best.distance2) continue;
      if (n.left < 0) {
        for (int k = n.begin; k < n.end; ++k) {
          const int t = order_[static_cast<size_t>(k)];
          const Tri& tri = tris_[static_cast<size_t>(t)];
          const Vec3 bc = closest_barycentric(p, tri.a, tri.b, tri.c);
          const double d2 = (bc[0] * tri.a + bc[1] * tri.b + bc[2] * tri.c - p).squaredNorm();
          if (d2 < best.distance2) best = {t, bc, d2};
        }
        continue;
      }
      const Node& l = nodes_[static_cast<size_t>(n.left)];
      const Node& r = nodes_[static_cast<size_t>(n.right)];
      const bool left_first = box_distance2(l, p) <= box_distance2(r, p);  // nearer child popped first
      stack.push_back(left_first ? n.right : n.left);
      stack.push_back(left_first ? n.left : n.right);
    }
    return best;
  }

  const Tri& tri(int i) const { return tris_[static_cast<size_t>(i)]; }

 private:
  struct Node {
    Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
    int begin = 0, end = 0, left = -1, right = -1;
  };

  static double box_distance2(const Node& n, const Vec3& p) {
    const Vec3 d = (n.lo - p).cwiseMax(p - n.hi).cwiseMax(0.0);
    return d.squaredNorm();
  }

  int build(int begin, int end) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.push_back({});
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    Vec3 clo = lo, chi = hi;
    for (int k = begin; k < end; ++k) {
      const Tri& t = tris_[static_cast<size_t>(order_[static_cast<size_t>(k)])];
      lo = lo.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
      hi = hi.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
      const Vec3 ctr = (t.a + t.b + t.c) / 3.0;
      clo = clo.cwiseMin(ctr);
      chi = chi.cwiseMax(ctr);
    }
    nodes_[static_cast<size_t>(id)].lo = lo;
    nodes_[static_cast<size_t>(id)].hi = hi;
    nodes_[static_cast<size_t>(id)].begin = begin;
    nodes_[static_cast<size_t>(id)].end = end;
    if (end - begin <= 4) return id;
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](int x, int y) {
      const Tri& s = tris_[static_cast<size_t>(x)];
      const Tri& t = tris_[static_cast<size_t>(y)];
      return s.a[axis] + s.b[axis] + s.c[axis] < t.a[axis] + t.b[axis] + t.c[axis];
    });
    const int left = build(begin, mid);
    const int right = build(mid, end);
    nodes_[static_cast<size_t>(id)].left = left;
    nodes_[static_cast<size_t>(id)].right = right;
    return id;
  }

  std::vector<Tri> tris_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

}  // namespace

SkinWeights splat_weights_from_mesh(const SplatCloud& cloud, const Model& rigged, const SplatBindOptions& o,
                                    SplatBindReport* report) {
  if (o.max_influences < 1 || o.max_influences > 8)
    throw InputError("bind: max influences " + std::to_string(o.max_influences) + " is out of range (1 … 8)");
  if (rigged.character.empty()) throw InputError("the rigged model has no skeleton (no skin to bind to)");
  const auto joints = static_cast<int>(rigged.character.skeleton.joints.size());
  std::vector<Tri> tris;
  std::vector<const TriMesh*> meshes;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const TriMesh& m : rigged.meshes) {
    if (m.skin.empty() || m.faces.rows() == 0) continue;
    const Eigen::Index nv = m.vertices.rows();
    if (m.skin.joints.rows() != nv || m.skin.weights.rows() != nv)
      throw InputError("mesh '" + m.name + "' has skin weights for " + std::to_string(m.skin.joints.rows()) +
                       " vertices, the mesh has " + std::to_string(nv));
    for (Eigen::Index v = 0; v < nv; ++v)
      for (int k = 0; k < 8; ++k)
        if (m.skin.weights(v, k) != 0.f && (m.skin.joints(v, k) < 0 || m.skin.joints(v, k) >= joints))
          throw InputError("mesh '" + m.name + "': vertex " + std::to_string(v) + " has joint index " +
                           std::to_string(m.skin.joints(v, k)) + " out of range (" + std::to_string(joints) +
                           " joints)");
    const int mi = static_cast<int>(meshes.size());
    meshes.push_back(&m);
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
      Tri t;
      for (int c = 0; c < 3; ++c) {
        const int v = m.faces(f, c);
        if (v < 0 || v >= nv)
          throw InputError("mesh '" + m.name + "': face " + std::to_string(f) + " has vertex index " +
                           std::to_string(v) + " out of range");
        const Vec3 p = m.vertices.row(v).transpose().cast<double>();
        (c == 0 ? t.a : c == 1 ? t.b : t.c) = p;
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      t.mesh = mi;
      t.face = static_cast<int>(f);
      tris.push_back(t);
    }
  }
  if (tris.empty())
    throw InputError("the rigged model has no skinned mesh with triangles (no skin to bind to)");
  const double limit = o.max_distance >= 0 ? o.max_distance : 0.05 * (hi - lo).norm();
  const size_t triangle_count = tris.size();
  const TriangleTree tree(std::move(tris));

  const size_t n = cloud.size();
  SkinWeights skin;
  skin.joints.setZero(static_cast<Eigen::Index>(n), 8);
  skin.weights.setZero(static_cast<Eigen::Index>(n), 8);
  std::vector<double> dist(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<std::pair<double, int>> acc;  // (weight, joint)
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      const Vec3 p = cloud.positions.row(row).transpose().cast<double>();
      const TriangleTree::Hit hit = tree.nearest(p);
      dist[i] = std::sqrt(hit.distance2);
      const Tri& t = tree.tri(hit.tri);
      const TriMesh& m = *meshes[static_cast<size_t>(t.mesh)];
      acc.clear();
      for (int c = 0; c < 3; ++c) {
        const double b = hit.bary[c];
        if (b == 0) continue;
        const int v = m.faces(t.face, c);
        for (int k = 0; k < 8; ++k) {
          const float w = m.skin.weights(v, k);
          if (w == 0.f) continue;
          const int j = m.skin.joints(v, k);
          auto it = std::find_if(acc.begin(), acc.end(), [j](const auto& e) { return e.second == j; });
          if (it == acc.end())
            acc.emplace_back(b * w, j);
          else
            it->first += b * w;
        }
      }
      std::stable_sort(acc.begin(), acc.end(), [](const auto& x, const auto& y) {
        return x.first > y.first || (x.first == y.first && x.second < y.second);
      });
      const size_t keep = std::min(acc.size(), static_cast<size_t>(o.max_influences));
      double sum = 0;
      for (size_t k = 0; k < keep; ++k) sum += acc[k].first;
      // One vertex's own row (a splat at a vertex) is kept as stored; any blend or cut is renormalised.
      const bool as_stored = keep == acc.size() && std::abs(sum - 1.0) <= 1e-6;
      for (size_t k = 0; k < keep; ++k) {
        skin.joints(row, static_cast<Eigen::Index>(k)) = acc[k].second;
        skin.weights(row, static_cast<Eigen::Index>(k)) =
            static_cast<float>(as_stored || !(sum > 0) ? acc[k].first : acc[k].first / sum);
      }
      if (keep == 0) skin.weights(row, 0) = 1.f;  // a vertex without weights: follow joint 0 (glTF's default)
    }
  });
  SplatBindReport rep;
  rep.splats = n;
  rep.triangles = triangle_count;
  rep.limit = limit;
  for (size_t i = 0; i < n; ++i) {
    if (dist[i] > limit) ++rep.beyond;
    if (dist[i] > rep.max_distance) {
      rep.max_distance = dist[i];
      rep.farthest = i;
    }
  }
  if (n > 0) {
    std::vector<double> sorted = dist;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(n / 2), sorted.end());
    rep.median_distance = sorted[n / 2];
  }
  if (report) *report = rep;
  if (2 * rep.beyond > n)
    throw InputError("the cloud is not on the mesh: " + std::to_string(rep.beyond) + " of " +
                     std::to_string(n) + " splats are farther than " + std::to_string(limit) +
                     " from its surface (median distance " + std::to_string(rep.median_distance) +
                     "); align them first, or raise --max-distance");
  return skin;
}

Model bind_splats_to_skeleton(const SplatCloud& cloud, const Model& rigged, const SplatBindOptions& options,
                              SplatBindReport* report) {
  const SkinWeights skin = splat_weights_from_mesh(cloud, rigged, options, report);
  Model out;
  out.splats = cloud;
  set_splat_skin_weights(out.splats, skin);
  out.character = rigged.character;
  if (options.keep_mesh) out.meshes = rigged.meshes;
  return out;
}

}  // namespace anamorph
