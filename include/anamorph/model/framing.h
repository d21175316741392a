// Framing a model: the orbit camera that looks at it whole. The one framing rule of the library,
// used by the CLI, the studio, the pipeline and the renderer's tests.
#pragma once

#include <optional>

#include "anamorph/core/camera.h"
#include "anamorph/model/model.h"

namespace anamorph {

struct FramingOptions {
  std::optional<double> radius = std::nullopt;  // orbit radius, world units; default: the model fits
  double fov_deg = 50.0;                        // vertical field of view, degrees, in (0, 180)
  int width = 800, height = 800;                // image size, px, each in [1, 16384]
};

// Orbit parameters that look at the model's bounding-box centre from `radius`, or by default from
// 1.05× the distance at which its bounding sphere just fits the narrower field of view. Throws
// InputError for an empty model, a bad field of view or size, and for a radius that puts the camera
// inside the model's bounding sphere.
OrbitParams frame_model(const Model& model, const FramingOptions& options = {});

}  // namespace anamorph
