// The point of a model under a pixel ("frame this": double-click a point to orbit about it), found on
// the CPU with the renderer's own splat footprints (project_splat), so that it is the point the user
// sees there. GL-free.
//
// Along the pixel's ray the splats are composited front to back as drawn (α = o·exp(−½ dᵀΣ₂⁻¹d),
// clamped to 0.99, cut below 1/255); the picked depth is the camera depth of the splat at which the
// accumulated opacity first reaches `opacity` (default ½: the median depth of what the pixel shows), so
// that a faint floater in front of a surface or a few splats behind it do not decide the depth. A mesh
// triangle hit by the ray in front of that depth wins (meshes are opaque and occlude the splats behind).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/model/model.h"

namespace anamorph {

struct SurfacePick {
  Eigen::Vector3d point;  // world: the ray through the pixel at `depth`
  double depth = 0;       // camera z, world units
  bool on_mesh = false;   // a mesh triangle was hit first
};

// The surface of `model` seen at pixel px (image px of camera, e.g. (i + 0.5, j + 0.5) for pixel
// (i, j)); nullopt when the pixel shows the background there (the splats' accumulated opacity stays
// below `opacity` and no triangle is hit) or px lies outside the image. Throws InputError for a camera
// without a valid image size or an opacity outside (0, 1).
std::optional<SurfacePick> pick_surface(const Model& model, const Camera& camera, const Eigen::Vector2d& px,
                                        double opacity = 0.5);

}  // namespace anamorph

namespace anamorph {

// The same half-opacity depth for every pixel centre of the camera's image at once (what a selection
// uses as its depth cue, docs/design.md "Selections that separate parts"): width·height floats, row
// major, camera z in world units, NaN where the pixel shows the background. Splats are rasterised
// once each with their drawn footprints (cost O(Σ footprint area), not O(pixels · splats)); mesh
// triangles by a z-buffer (perspective-correct depth), nearer than the splats' depth wins. Same
// errors as pick_surface.
std::vector<float> surface_depth_image(const Model& model, const Camera& camera, double opacity = 0.5);

}  // namespace anamorph
