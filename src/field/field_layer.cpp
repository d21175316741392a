// Layer validation (see anamorph/field/field_layer.h).
#include "anamorph/field/field_layer.h"

#include <Eigen/LU>
#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

void validate_layer(const FieldLayer& l) {
  const std::string who = "layer '" + l.name + "': ";
  if (!l.warp) throw InputError(who + "has no 2D warp");
  const Camera& c = l.camera;
  if (!(std::isfinite(c.fx) && std::isfinite(c.fy) && c.fx > 0 && c.fy > 0 && std::isfinite(c.cx) &&
        std::isfinite(c.cy)))
    throw InputError(who + "camera intrinsics must be finite with fx, fy > 0 (fx=" + std::to_string(c.fx) +
                     ", fy=" + std::to_string(c.fy) + ")");
  if (!c.R.allFinite() || !c.t.allFinite()) throw InputError(who + "camera pose must be finite");
  if ((c.R.transpose() * c.R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || c.R.determinant() < 0)
    throw InputError(who + "camera R must be a rotation matrix (orthonormal, det +1)");
  if (!std::isfinite(l.view.azimuth) || !std::isfinite(l.view.polar))
    throw InputError(who + "view angles must be finite");
  if (l.target && !l.target->allFinite()) throw InputError(who + "orbit target must be finite");
  if (l.turn) validate_turn(*l.turn, who);
  try {
    validate_basis(l.basis);
    validate_depth(l.depth);
  } catch (const InputError& e) {
    throw InputError(who + e.what());
  }
}

}  // namespace anamorph
