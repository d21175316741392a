// The view a deformation field is evaluated at: the camera's orbit direction and, when known, where the
// camera stands. A layer's weight B_k follows the direction of the camera about the LAYER's own orbit
// target (FieldLayer::target), so that a layer authored about one point (a statue's head) fades as the
// camera turns about that point, whatever the camera orbits itself.
//
// With no eye (a bare OrbitView, implicitly converted), or for a layer without a target, B_k takes the
// orbit view as given: the behaviour of every field before targets existed. When the eye lies on the
// ray from the layer's target along the orbit view (the camera orbits the layer's own target), the
// orbit view is used as given too, so that no round-off creeps in.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "anamorph/core/camera.h"

namespace anamorph {

struct FieldView {
  OrbitView view;                      // the camera's orbit view, radians
  std::optional<Eigen::Vector3d> eye;  // the camera centre, world units, when known

  FieldView(const OrbitView& v)
      : view(v) {}  // NOLINT(google-explicit-constructor): an orbit view is a field view
  FieldView(double azimuth, double polar) : view{azimuth, polar} {}  // {θ, η} where an OrbitView is taken
  FieldView(const OrbitView& v, const Eigen::Vector3d& eye_world) : view(v), eye(eye_world) {}
  // The orbit camera's eye: params.target + params.radius · orbit_direction(v).
  FieldView(const OrbitView& v, const OrbitParams& params);

  // The direction of the eye about `target` as an orbit view (see above for when it is `view` itself;
  // also when the eye stands on the target, where no direction is defined).
  OrbitView about(const std::optional<Eigen::Vector3d>& target) const;
};

// The orbit view whose direction (from the target towards the eye) is d; d ≠ 0. At the poles the
// azimuth is 0.
OrbitView orbit_view_of(const Eigen::Vector3d& d);

}  // namespace anamorph
