// Framing a model (anamorph/model/framing.h).
#include "anamorph/model/framing.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

OrbitParams frame_model(const Model& model, const FramingOptions& o) {
  if (!(o.fov_deg > 0 && o.fov_deg < 180))
    throw InputError("field of view must lie in (0, 180) degrees, got " + std::to_string(o.fov_deg));
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
    throw InputError("image size must lie in [1, 16384] px, got " + std::to_string(o.width) + "x" +
                     std::to_string(o.height));
  const Bounds b = model.bounds();
  if (!b.valid) throw InputError("the model has no finite points to frame");
  OrbitParams p;
  p.target = b.center().cast<double>();
  p.fov_y = deg_to_rad(o.fov_deg);
  p.width = o.width;
  p.height = o.height;
  const double half_v = 0.5 * p.fov_y;
  const double half_h = std::atan(std::tan(half_v) * o.width / o.height);
  const double r = std::max(1e-6, static_cast<double>(b.radius()));
  if (o.radius) {
    if (!(*o.radius > 0) || !std::isfinite(*o.radius))
      throw InputError("orbit radius must be positive, got " + std::to_string(*o.radius));
    if (*o.radius <= r)
      throw InputError("orbit radius " + std::to_string(*o.radius) +
                       " puts the camera inside the model (its bounding sphere has radius " + std::to_string(r) + ")");
    p.radius = *o.radius;
  } else {
    p.radius = 1.05 * r / std::sin(std::min(half_v, half_h));
  }
  return p;
}

}  // namespace anamorph
