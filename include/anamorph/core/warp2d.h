// The interface between a 2D deformation (a rig's φ, in pixels of its view) and the 3D field that
// lifts it. The field needs nothing else of a rig, so any 2D map can drive a layer (the paper's
// "agnosticism to the representation of the 2D deformations").
#pragma once

#include <Eigen/Core>
#include <cstddef>

namespace anamorph {

// A piecewise-affine 2D warp as triangles: the rest mesh, where its vertices go, the box it covers
// (px). Inside the box φ is the affine map of the triangle containing q; beyond it
// φ(q) = φ(p) + (q − p), p the closest box point. This is what the GPU field evaluates
// (anamorph/field/field_gpu_data.h packs it into a shader's tables).
struct AffineTriangulation {
  Eigen::MatrixX3i triangles;                     // #T × 3 indices into rest / deformed
  Eigen::MatrixX2d rest;                          // #P × 2 rest positions, px
  Eigen::MatrixX2d deformed;                      // #P × 2 deformed positions, px
  Eigen::Vector4d box = Eigen::Vector4d::Zero();  // x0, y0, x1, y1: the triangles cover it
};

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
  virtual void displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy,
                                  float* jac, size_t jac_stride) const;
  // The GPU capability: a warp that is exactly an AffineTriangulation (RigWarp) writes it to *out
  // (when out is non-null) and returns true; the default returns false — such a warp runs on the CPU
  // only (the field's GPU path refuses it with an error naming the layer).
  virtual bool affine_triangulation(AffineTriangulation* out) const;

 protected:
  // map() through a one-point map_batch, for warps whose batch form is the implementation.
  Eigen::Vector2d map_via_batch(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const;
};

}  // namespace anamorph
