// Mirrored layers (docs/design.md, "Mirrored layers"): the mirror image of a layer through a plane —
// its view, camera, region and warp reflected — as an ordinary rig layer, so that an edit made from one
// side of a symmetric model holds, mirrored, from the other side. And the model's own reflection plane
// (principal axes of its points refined by reflective ICP).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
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

// The mirror line of `plane` in `camera`'s image (the in-view mirror line of handle scripts): the
// projection of the plane's line through its point nearest `centre` that runs across the viewing
// direction (n × (p0 − eye)), as two image points (px) a tenth of the viewing distance apart on that
// line. Exact for a camera in the plane; close for a plane seen nearly edge on. Throws InputError for
// a plane seen face on (normal within 1° of the viewing direction) or behind the camera.
std::array<Eigen::Vector2d, 2> mirror_line_in_image(const MirrorPlane& plane, const Camera& camera,
                                                    const Eigen::Vector3d& centre);

// "mirror_line": "auto": the model's best reflection plane (fit_mirror_plane of model_points, not
// snapped upright) projected into `camera`'s image through the points' centroid. `fit` gets the fit.
std::array<Eigen::Vector2d, 2> model_mirror_line(const Model& model, const Camera& camera,
                                                 SymmetryFit* fit = nullptr);

// A plane as `edit --plane` takes it: "x", "y", "z" (axis_mirror_plane of the model's points), "auto"
// (fit_mirror_plane, then upright_mirror_plane about the points' centroid; `fit` and `tilt_deg` get
// the fit and the snap) or "nx,ny,nz,d". Throws InputError naming the text.
MirrorPlane parse_mirror_plane(const std::string& text, const Model& model, SymmetryFit* fit = nullptr,
                               double* tilt_deg = nullptr);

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
