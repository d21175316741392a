// A plain CPU splat rasteriser: the reference that the GL renderer is tested against, and a
// GL-free fallback for small images. Same model as the GL path (project_splat() footprints,
// back-to-front "over" with premultiplied colour, α clamped to 0.99 and cut below 1/255), splats only.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "anamorph/core/camera.h"
#include "anamorph/model/splat_cloud.h"
#include "anamorph/render/renderer.h"

namespace anamorph {

// Renders the splats into camera.width × camera.height images like Renderer::render (rgba over
// background, A = coverage; mask = coverage). Cost O(Σ footprint area): meant for tests and small
// images. Throws InputError for image sizes outside [1, 16384].
// sh_rotation_wxyz: null, or splats.size() × 4 quaternions (w, x, y, z), the SH frame rotations of
// Renderer::update_splat_geometry (colour along Rᵀd; project_splat with a rotation).
RenderResult render_splats_reference(const SplatCloud& splats, const Camera& camera,
                                     const Eigen::Vector3f& background = Eigen::Vector3f::Ones(),
                                     std::optional<Eigen::Vector2f> depth_range = std::nullopt,
                                     const float* sh_rotation_wxyz = nullptr);

}  // namespace anamorph
