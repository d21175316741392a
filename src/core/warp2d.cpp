// Default batch evaluation of a 2D warp.
#include "anamorph/core/warp2d.h"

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

}  // namespace anamorph
