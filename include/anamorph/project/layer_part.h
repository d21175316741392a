// The part a pick or a lasso selects on a new layer's view (docs/design.md "Selections that separate
// parts"), the one place the CLI (`edit --select grabcut`), the Python module (add_layer) and the
// studio (pick part) segment it: the model as deformed by the layers below rendered at the layer's
// view, its half-opacity depth, the layer's coverage mask, and select_part on the three. The renderers
// are callbacks so that this library stays free of GL.
#pragma once

#include <functional>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/rig/part_select.h"

namespace anamorph {

// Renders a model's colours for a camera (RGBA or RGB, the camera's size).
using ColorRenderer = std::function<Image(const Model& model, const Camera& camera)>;
// A model's per-pixel camera depth for a camera (width·height, NaN: background), e.g.
// surface_depth_image of anamorph/render/surface_pick.h.
using DepthRenderer = std::function<std::vector<float>(const Model& model, const Camera& camera)>;

struct PartRenderers {
  ColorRenderer color;
  DepthRenderer depth;
  MaskRenderer mask;  // the coverage mask, as render_layer_mask takes it
};

// select_part of request.rig.region (a pick or a polygon, px of the request's view) on the model as
// `field` deforms it at request.view, seen from the request's camera: its colours and depth, and the
// coverage render_layer_mask gives (request's depth range and minimum opacity), with
// request.rig.silhouette. options.focal_px is set from the camera. Throws InputError for a missing
// renderer and as select_part does.
PartSelection select_layer_part(const DeformationField& field, const Model& original,
                                const LayerRequest& request, const PartRenderers& renderers,
                                PartSelectOptions options = {});

// The model a new layer at `request` is authored on: as `field` (the project's layers) deforms it at the
// request's view; on a skinned character (original.character set), the character posed at the request's
// clip and time and deformed there by the project's layers on it (`project` gives their poses and
// anchors), as render_character_layer_mask renders it. InputError for an unknown clip or joint.
Model layer_scene(const Project& project, const DeformationField& field, const Model& original,
                  const LayerRequest& request);

// select_layer_part on layer_scene: on a skinned character the part is segmented on the character as
// posed at the request's time, with render_character_layer_mask's coverage; other models as above.
PartSelection select_layer_part(const Project& project, const DeformationField& field, const Model& original,
                                const LayerRequest& request, const PartRenderers& renderers,
                                PartSelectOptions options = {});

}  // namespace anamorph
