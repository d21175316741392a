// Framing a model: the orbit camera that looks at it. The one framing rule of the library, used by the
// CLI, the studio, the pipeline and the renderer's tests.
//
// The rule frames the model's BULK, not its bounding box, so that the floaters of a real capture (a few
// faint splats far from the subject) do not make the subject small:
//  1. Splat centres are weighted by their opacity; per axis the weighted `quantile` and 1 − `quantile`
//     (default 2 % and 98 %) bound the bulk box (estimated on at most `max_samples` evenly strided
//     splats, so that a 50M-splat scene frames in milliseconds).
//  2. The bulk box is grown by `margin` (default 0.1) times its diagonal on every side, and the framed
//     box is the bounding box of the splat centres inside that grown box: a clean object's own
//     extremities lie close to its bulk, so it is framed as by its bounding box; splats further out
//     (floaters) are left out.
//  3. Mesh vertices always count, all of them (meshes have no floaters; a thin antenna is part of the
//     model): the framed box is the union of the splats' framed box and the meshes' bounding box.
// The orbit target is the framed box's centre (or FramingOptions::target), and the default radius the
// distance at which the box's bounding sphere about the target fits the narrower field of view, × 1.05.
// The camera may stand anywhere, inside the model included (a room, a courtyard): what is behind or too
// near the camera is clipped by the renderer's near plane, and the field is the identity there.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "anamorph/core/camera.h"
#include "anamorph/model/model.h"

namespace anamorph {

struct BulkOptions {
  double quantile = 0.02;         // per-axis weighted quantile of the bulk box, in [0, 0.5)
  double margin = 0.1;            // growth of the bulk box, × its diagonal, per side, ≥ 0
  size_t max_samples = 1u << 20;  // splats the quantiles are estimated on (evenly strided), ≥ 1
};

// The box the framing rule looks at (steps 1–3 above); invalid when the model has no finite point.
// Non-finite points and splats of non-finite opacity are ignored. Throws InputError for bad options.
Bounds model_bulk_bounds(const Model& model, const BulkOptions& options = {});

struct FramingOptions {
  std::optional<double> radius = std::nullopt;  // orbit radius, world units, > 0; default: the bulk fits
  double fov_deg = 50.0;                        // vertical field of view, degrees, in (0, 180)
  int width = 800, height = 800;                // image size, px, each in [1, 16384]
  std::optional<Eigen::Vector3d> target = std::nullopt;  // orbit target, world; default: the bulk's centre
  BulkOptions bulk = {};
};

// Orbit parameters that look at the target (default: the centre of model_bulk_bounds) from `radius`,
// or by default from 1.05× the distance at which the bulk box's bounding sphere about the target just
// fits the narrower field of view. Throws InputError for an empty model, a bad field of view or size,
// a radius that is not positive and finite, and a non-finite target.
OrbitParams frame_model(const Model& model, const FramingOptions& options = {});

// The same for a box (e.g. a selection's or a region's bounds): its centre, or `options.target`, and
// the radius at which it fits. Throws InputError for an invalid box and the errors above.
OrbitParams frame_bounds(const Bounds& box, const FramingOptions& options = {});

}  // namespace anamorph
