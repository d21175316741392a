// The authoring pipeline without a window: frame a model, deform it for a view, and author a new
// layer on the render of the model as already deformed at that view (docs/design.md §1, step 1). The GL
// renderer is passed in as a callback so that this library stays free of GL.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/model.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/rig.h"

namespace anamorph {

struct FramingOptions {
  std::optional<double> radius = std::nullopt;  // orbit radius, world units; default: the model fits
  double fov_deg = 50.0;         // vertical field of view, degrees, in (0, 180)
  int width = 800, height = 800; // image size, px
};

// Orbit parameters that look at the model's bounding-box centre from far enough to see all of it
// (or from `radius`). Throws InputError for an empty model, a bad field of view or size, and for a
// radius that puts the camera inside the model's bounding sphere.
OrbitParams frame_model(const Model& model, const FramingOptions& options = {});

// The model as the field deforms it when seen from v (splats: means, covariances, SH; meshes:
// vertices and normals). `out` is reused across calls (no reallocation when sizes match).
void deform_model(const DeformationField& field, const OrbitView& v, const Model& model, Model& out);
Model deform_model(const DeformationField& field, const OrbitView& v, const Model& model);

// Renders a model's coverage mask (1 channel) for a camera, drawing only camera depths in
// depth_range when it is set. The CLI and the studio pass the GL renderer here.
using MaskRenderer = std::function<Image(const Model& model, const Camera& camera,
                                         const std::optional<Eigen::Vector2f>& depth_range)>;

struct LayerRequest {
  std::string name;                       // "" → "layer N"
  OrbitView view;                         // where the layer is authored (radians)
  OrbitParams camera;                     // its orbit camera (see frame_model); size = rig size
  ViewBasis basis;                        // angular widths, degrees
  std::optional<Eigen::Vector2d> depth_range;  // camera depths [near, far] the layer acts on
  double depth_falloff = 0.05;            // soft edge of the depth range, world units
  RigOptions rig;                         // silhouette, mesh and weight options
};

// Builds a layer: renders the model deformed by the project's current layers at request.view,
// extracts the silhouette, meshes it with the script's handles inserted, solves the weights and sets
// the handles' transforms from the script. The project is not modified.
ProjectLayer author_layer(const Project& project, const Model& original, const LayerRequest& request,
                          const HandleScript& script, const MaskRenderer& render_mask);

}  // namespace anamorph
