// The authoring pipeline without a window: frame a model, deform it for a view, and author a new
// layer on the render of the model as already deformed at that view (docs/design.md §1, step 1). The GL
// renderer is passed in as a callback so that this library stays free of GL.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/framing.h"
#include "anamorph/model/model.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/rig.h"

namespace anamorph {

// The model as the field deforms it when seen from v (splats: means, covariances, SH; meshes:
// vertices and normals). `out` is reused across calls (no reallocation when sizes match).
void deform_model(const DeformationField& field, const FieldView& v, const Model& model, Model& out);
Model deform_model(const DeformationField& field, const FieldView& v, const Model& model);

// Renders a model's coverage mask (1 channel) for a camera, drawing only camera depths in
// depth_range when it is set. The CLI and the studio pass the GL renderer here.
using MaskRenderer = std::function<Image(const Model& model, const Camera& camera,
                                         const std::optional<Eigen::Vector2f>& depth_range)>;

// The default opacity below which splats do not make a layer's silhouette. One splat this faint
// never passes the mask threshold (32/255) on its own; the option removes piles of them (floaters).
constexpr double kDefaultMinOpacity = 0.1;

// The number of splats of `model` with opacity < min_opacity (what the silhouette leaves out).
size_t count_faint_splats(const Model& model, double min_opacity);

// A copy of the model for a coverage mask: splats with opacity < min_opacity made fully transparent.
Model without_faint_splats(const Model& model, double min_opacity);

struct LayerRequest {
  std::string name;                            // "" → "layer N"
  OrbitView view;                              // where the layer is authored (radians)
  OrbitParams camera;                          // its orbit camera (see frame_model); size = rig size
  ViewBasis basis;                             // angular widths, degrees
  std::optional<Eigen::Vector2d> depth_range;  // camera depths [near, far] the layer acts on
  double depth_falloff = 0.05;                 // soft edge of the depth range, world units
  RigOptions rig;                              // silhouette, mesh, weight and region options
  // Splats with a lower opacity do not make the silhouette (faint floaters of real captures; they are
  // still deformed like the rest). 0 keeps every splat.
  double min_opacity = kDefaultMinOpacity;
  // On a skinned character (docs/design.md §23): the clip and time the layer is authored at ("" = the
  // rest pose) and its anchor joint ("" = the root). The model must have a character when set.
  std::string clip;
  double time = 0.0;
  std::string anchor;
};

// The name a new layer gets: request.name, or "layer N" for the N-th layer when it is empty.
std::string layer_name(const LayerRequest& request, size_t layer_count);

// The layer's depth gate from the request's range and falloff; InputError for a bad range.
LayerDepth layer_depth(const LayerRequest& request);

// The mask a new layer is rigged on: the model as deformed by `field` at request.view (the
// undeformed model where the field is the identity there), seen from the request's camera, only the
// depths in its depth range, without the splats fainter than request.min_opacity. Throws InputError without a
// mask renderer or when the renderer returns an image of another size or channel count.
Image render_layer_mask(const DeformationField& field, const Model& original, const LayerRequest& request,
                        const MaskRenderer& render_mask);

// The model as seen from v at time `now`: deform_model(field, v, model) itself for a model without a
// character (bit for bit, `now` ignored), else the character posed at `now` and deformed by
// `character_field` (deform_character_model). character_field may be null only for a model without a
// character.
Model deform_scene(const DeformationField& field, const CharacterField* character_field, const FieldView& v,
                   const CharacterTime& now, const Model& model);

// The time a request names on the model's character (InputError for an unknown clip, listing the clips;
// a clip on a model without a character; a non-finite time).
CharacterTime request_time(const LayerRequest& request, const Character& character);

// render_layer_mask for a model with a character: the character posed at the request's time and deformed
// by the project's layers there, seen from the request's camera.
Image render_character_layer_mask(const CharacterField& field, const Model& original,
                                  const LayerRequest& request, const MaskRenderer& render_mask);

// A layer from its mask: the basis and depth validated, the silhouette meshed with `handle_points`
// inserted as vertices (px) and the shapes' bones, cages and cuts (build_rig), the weights solved,
// every handle at rest; named request.name as it is. Throws InputError for bad options and for a mask
// that covers nothing.
ProjectLayer layer_from_mask(const LayerRequest& request, const Image& mask,
                             const std::vector<Eigen::Vector2d>& handle_points = {},
                             const RigShapes& shapes = {});

// Builds a layer: renders the model deformed by the project's current layers at request.view,
// extracts the silhouette, meshes it with the script's handles, bones, cages and cuts, solves the
// weights and sets the handles' transforms from the script (render_layer_mask + layer_from_mask). The project
// is not modified.
ProjectLayer author_layer(const Project& project, const Model& original, const LayerRequest& request,
                          const HandleScript& script, const MaskRenderer& render_mask);

}  // namespace anamorph
