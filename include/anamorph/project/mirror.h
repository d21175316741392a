// Mirrored layers (docs/design.md, "Mirrored layers"): the mirror image of a layer through a plane —
// its view, camera, region and warp reflected — as an ordinary rig layer, so that an edit made from one
// side of a symmetric model holds, mirrored, from the other side. And the model's own reflection plane
// (principal axes of its points refined by reflective ICP).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "anamorph/model/model.h"
#include "anamorph/project/project.h"

namespace anamorph {

// The plane n·x = d (|n| = 1), world units. Its reflection is S(x) = x − 2(n·x − d) n.
struct MirrorPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double d = 0.0;
  Eigen::Vector3d reflect(const Eigen::Vector3d& p) const { return p - 2.0 * (normal.dot(p) - d) * normal; }
};

// Normalises (nx, ny, nz, d): the normal to unit length (d divided by the same length). Throws
// InputError for a non-finite value or a zero normal.
MirrorPlane make_mirror_plane(const Eigen::Vector4d& nd);

// The model's points the plane is fitted to: splat centres and mesh vertices (world, as loaded).
std::vector<Eigen::Vector3d> model_points(const Model& model);

// The plane through the centre of the points' bounding box, normal to world axis 0 (x), 1 (y) or 2 (z).
// Throws InputError for no points.
MirrorPlane axis_mirror_plane(const std::vector<Eigen::Vector3d>& points, int axis);

struct SymmetryFit {
  MirrorPlane plane;
  // RMS distance from each reflected point to its nearest point (the best 90% of the points), world
  // units; `relative` is that over the bounding box's diagonal.
  double residual = 0.0;
  double relative = 0.0;
  int iterations = 0;
};

// The points' best reflection plane: the three planes through the centroid normal to the principal
// axes, each refined by reflective ICP (nearest neighbours of the reflected points by a k-d tree; the
// normal the principal direction of the point-to-neighbour differences, the plane through their
// midpoints; the worst 10% of pairs trimmed), the one with the smallest residual. At most
// `max_points` points are used (an even subsample). Throws InputError for fewer than 4 points or
// non-finite points.
SymmetryFit fit_mirror_plane(const std::vector<Eigen::Vector3d>& points, int max_points = 20000,
                             int max_iterations = 50);

// The plane nearest to `plane` that a mirrored layer takes (a vertical plane, i.e. a horizontal normal,
// or a horizontal one), through the point of `plane` nearest to `centre`; `tilt_deg` gets the angle
// between the two normals. A plane more than 45° from vertical becomes horizontal.
MirrorPlane upright_mirror_plane(const MirrorPlane& plane, const Eigen::Vector3d& centre, double* tilt_deg);

// The mirror image of `layer` through `plane`: the orbit target and the eye reflected (so the view is
// the reflected one), the camera composed with the image reflection that makes it proper again (R' =
// F·R·S, F = diag(−1, 1, 1) in camera axes; for a horizontal plane the equivalent flip is the image's
// y), and the rig — mesh, skirt, silhouette, region, handles — mapped by that image reflection M, so its
// warp is M∘φ∘M. Weights, depth settings and basis widths are kept; the name gets " (mirror)".
// Throws InputError when the plane's reflection in the layer's image is not along an image axis (the
// plane is neither vertical nor horizontal: only those keep the orbit camera's up) or the reflected
// view looks straight up or down.
ProjectLayer mirror_layer(const ProjectLayer& layer, const MirrorPlane& plane);

}  // namespace anamorph
