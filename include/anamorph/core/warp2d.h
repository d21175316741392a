// The interface between a 2D deformation (a rig's φ, in pixels of its view) and the 3D field that
// lifts it. The field needs nothing else of a rig, so any 2D map can drive a layer (the paper's
// "agnosticism to the representation of the 2D deformations").
#pragma once

#include <Eigen/Core>
#include <cstddef>

namespace anamorph {

class Warp2D {
 public:
  virtual ~Warp2D() = default;
  // φ(q) and its 2×2 Jacobian Dφ(q) at pixel q (image coordinates of the rig's view, px).
  // jacobian may be null. Must be defined (and continuous) everywhere in R², also outside the rig.
  virtual Eigen::Vector2d map(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const = 0;
  // Batch form: q, out are n × 2 interleaved (x, y); jac is n × 4 row-major (J00 J01 J10 J11) or null.
  // The default loops over map(); implementations override it for speed.
  virtual void map_batch(const double* q, size_t n, double* out, double* jac) const;
};

}  // namespace anamorph
