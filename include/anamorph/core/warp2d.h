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
  // The field's float hot path, structure of arrays: for i < n and q_i = (qx[i], qy[i]) px, writes the
  // displacement φ(q_i) − q_i to (dx[i], dy[i]) and, when jac is non-null, Dφ(q_i) to the four arrays
  // jac[i], jac[jac_stride + i], jac[2·jac_stride + i], jac[3·jac_stride + i] (J00 J01 J10 J11).
  // A displacement keeps float's precision for the (small) motion rather than for the pixel position.
  // The default converts through map_batch in double, in chunks; RigWarp and GridAffineWarp override it.
  virtual void displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                                  size_t jac_stride) const;

 protected:
  // map() through a one-point map_batch, for warps whose batch form is the implementation.
  Eigen::Vector2d map_via_batch(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const;
};

}  // namespace anamorph
