// Default batch evaluation of a 2D warp, map() through map_batch, no GPU form.
#include "anamorph/core/warp2d.h"

#include <algorithm>

namespace anamorph {

void Warp2D::map_batch(const double* q, size_t n, double* out, double* jac) const {
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix2d j;
    const Eigen::Vector2d r = map({q[2 * i], q[2 * i + 1]}, jac ? &j : nullptr);
    out[2 * i] = r.x();
    out[2 * i + 1] = r.y();
    if (jac) {
      jac[4 * i + 0] = j(0, 0);
      jac[4 * i + 1] = j(0, 1);
      jac[4 * i + 2] = j(1, 0);
      jac[4 * i + 3] = j(1, 1);
    }
  }
}

void Warp2D::displacement_batch(const float* qx, const float* qy, size_t n, float* dx, float* dy, float* jac,
                                size_t stride) const {
  constexpr size_t kChunk = 256;
  double q[2 * kChunk], out[2 * kChunk], j[4 * kChunk];
  for (size_t b = 0; b < n; b += kChunk) {
    const size_t m = std::min(kChunk, n - b);
    for (size_t i = 0; i < m; ++i) {
      q[2 * i] = qx[b + i];
      q[2 * i + 1] = qy[b + i];
    }
    map_batch(q, m, out, jac ? j : nullptr);
    for (size_t i = 0; i < m; ++i) {
      dx[b + i] = static_cast<float>(out[2 * i] - q[2 * i]);
      dy[b + i] = static_cast<float>(out[2 * i + 1] - q[2 * i + 1]);
      if (jac)
        for (int e = 0; e < 4; ++e) jac[e * stride + b + i] = static_cast<float>(j[4 * i + e]);
    }
  }
}

bool Warp2D::affine_triangulation(AffineTriangulation* /*out*/) const { return false; }

Eigen::Vector2d Warp2D::map_via_batch(const Eigen::Vector2d& q, Eigen::Matrix2d* jacobian) const {
  Eigen::Vector2d out;
  double j[4];
  map_batch(q.data(), 1, out.data(), jacobian ? j : nullptr);
  if (jacobian) *jacobian << j[0], j[1], j[2], j[3];
  return out;
}

}  // namespace anamorph
