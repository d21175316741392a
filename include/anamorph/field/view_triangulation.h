// Barycentric weights of key views on the view sphere, for the VDG baseline (Rademacher 1999):
// the key view directions are triangulated by their convex hull (for points on a sphere this is the
// spherical Delaunay triangulation), and a view v gets the weights of the 3 corners of the spherical
// triangle whose cone contains it, v = Σ a_i·p_i, w_i = a_i / Σ a_j (linear on the flat face, so the
// weights are continuous across shared edges and sum to 1).
// Degenerate sets:
//  - 1 distinct direction: weight 1.
//  - 2 directions, or all on one great circle: v is projected onto that circle and weighted linearly
//    by angle between the two key views that bracket it (going round the whole circle).
//  - v outside the spherical hull of the views (all views in one hemisphere): the nearest boundary
//    edge's 2-view weights (clamped to its end points), which agree with the faces on that edge.
// Coinciding directions (closer than 1e-9 rad) share their weight equally.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace anamorph {

class ViewTriangulation {
 public:
  ViewTriangulation() = default;
  // directions: unit (or any non-zero) vectors; throws InputError on zero or non-finite ones.
  // Meant for up to a few hundred views (O(n⁴) build).
  explicit ViewTriangulation(const std::vector<Eigen::Vector3d>& directions);

  size_t size() const { return count_; }
  // Weights for direction v (one per input direction, ≥ 0, summing to 1); all 0 if size() == 0.
  void weights(const Eigen::Vector3d& v, std::vector<double>& out) const;
  std::vector<double> weights(const Eigen::Vector3d& v) const;

  // Triangles (indices into the distinct directions) of the hull that cover the sphere region.
  size_t triangle_count() const { return faces_.size(); }

 private:
  struct Face {
    int v[3];
    Eigen::Matrix3d inv;  // inverse of [p0 p1 p2]
  };
  void distinct_weights(const Eigen::Vector3d& v, double* w) const;
  void edge_weights(int a, int b, const Eigen::Vector3d& v, double* w) const;

  size_t count_ = 0;
  std::vector<Eigen::Vector3d> dirs_;        // distinct unit directions
  std::vector<int> group_of_;                // input index → distinct index
  std::vector<int> group_size_;              // members per distinct direction
  enum class Mode { kEmpty, kSingle, kCircle, kHull } mode_ = Mode::kEmpty;
  Eigen::Vector3d circle_normal_ = Eigen::Vector3d::Zero();
  std::vector<std::pair<double, int>> circle_;  // (angle in the circle's plane, distinct index), sorted
  Eigen::Vector3d circle_e0_ = Eigen::Vector3d::Zero(), circle_e1_ = Eigen::Vector3d::Zero();
  std::vector<Face> faces_;
  std::vector<std::pair<int, int>> boundary_;  // edges of the covered region's border
};

}  // namespace anamorph
