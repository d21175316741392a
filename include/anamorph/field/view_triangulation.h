// Barycentric weights of key views on the view sphere, for the VDG baseline (Rademacher 1999).
//
// The key view directions are triangulated by their convex hull (for points on a sphere this is the
// spherical Delaunay triangulation); a view v gets the weights of the corners of the hull face whose
// cone contains it, i.e. the barycentric coordinates of the point where the ray v meets that face's
// plane. Faces are convex polygons: cocircular views (a ring of views at one elevation, a cube's corners)
// make one face with more than 3 corners, weighted by its Wachspress coordinates (linear along edges,
// symmetric, the triangle's barycentric coordinates for 3 corners), so no arbitrary diagonal decides.
// Weights are ≥ 0, sum to 1, are continuous on the whole sphere, are exactly 1 at a view's own
// direction, and depend only on the SET of directions (never on their order: the directions are put in
// a canonical order before anything is built).
//
// Covering the whole sphere: the hull covers the sphere only if it contains the origin strictly. When it
// does not (all views in one hemisphere, 2 or 3 views, views on one circle), virtual directions are added
// until it does: the two poles of the great circle when all views lie on one, and −c, c the normalised
// sum of the views, when they lie in a closed hemisphere (c then lies strictly inside their cone, so
// −c closes the hull). The faces between the views are the views' own; the faces that reach a virtual
// direction span the rest of the sphere. A virtual direction's weight goes, in equal shares, to the real
// views it shares a face with: so away from all views the blend tends to the average of the outermost
// views around them (for one ring of views: all of them), continuously.
// Special sets: no direction: size() == 0 and no weight; 1 distinct direction: weight 1 everywhere;
// 2 antipodal directions: weights linear in the angle to each.
// Coinciding directions (closer than 1e-9 rad) share their weight equally.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace anamorph {

class ViewTriangulation {
 public:
  ViewTriangulation() = default;
  // directions: any non-zero vectors (normalised here); throws InputError on zero or non-finite ones.
  // Build cost: O(m²) for m distinct directions (gift wrapping).
  explicit ViewTriangulation(const std::vector<Eigen::Vector3d>& directions);

  size_t size() const { return count_; }
  // Weights for direction v (any non-zero vector; one weight per input direction, ≥ 0, summing to 1);
  // empty-sized if size() == 0. Throws InputError for a zero or non-finite v.
  void weights(const Eigen::Vector3d& v, std::vector<double>& out) const;
  std::vector<double> weights(const Eigen::Vector3d& v) const;

  // Number of distinct input directions, and of the virtual directions added to close the hull.
  size_t distinct_count() const { return real_count_; }
  size_t virtual_count() const { return dirs_.size() - real_count_; }
  // Hull faces (convex polygons over real and virtual directions) that cover the sphere.
  size_t face_count() const { return faces_.size(); }
  // Corners of face f as indices into the distinct directions followed by the virtual ones, counter-
  // clockwise seen from outside; the distinct directions are in canonical (sorted) order.
  const std::vector<int>& face(size_t f) const { return faces_[f].corners; }
  const Eigen::Vector3d& direction(size_t i) const { return dirs_[i]; }

 private:
  struct Face {
    std::vector<int> corners;            // counter-clockwise about the outward normal
    std::vector<Eigen::Vector3d> edges;  // q_i × q_{i+1}: e_i·v ≥ 0 on the face's side of edge i
    std::vector<double> edge_norm;       // |e_i|
    std::vector<double> corner_det;      // det(q_{i−1}, q_i, q_{i+1}) > 0 (∝ the corner triangle's area)
  };
  bool build_hull();                           // true when every face passes strictly outside the origin
  bool add_virtual(const Eigen::Vector3d& u);  // false when u coincides with a direction
  void face_weights(const Face& f, const Eigen::Vector3d& v, double* w) const;
  void distinct_weights(const Eigen::Vector3d& v, double* w) const;

  size_t count_ = 0;                   // input directions
  size_t real_count_ = 0;              // distinct directions
  std::vector<Eigen::Vector3d> dirs_;  // distinct unit directions (canonical order), then virtual ones
  std::vector<int> group_of_;          // input index → distinct index
  std::vector<int> group_size_;        // members per distinct direction
  enum class Mode { kEmpty, kSingle, kAntipodal, kFaces } mode_ = Mode::kEmpty;
  std::vector<Face> faces_;
  // Per virtual direction: (distinct index, share) of the real views its weight goes to.
  std::vector<std::vector<std::pair<int, double>>> shares_;
};

}  // namespace anamorph
