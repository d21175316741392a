#include "anamorph/project/layer_part.h"

#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"

namespace anamorph {

PartSelection select_layer_part(const DeformationField& field, const Model& original,
                                const LayerRequest& request, const PartRenderers& renderers,
                                PartSelectOptions options) {
  if (!renderers.color || !renderers.depth || !renderers.mask)
    throw InputError("a part selection needs a colour, a depth and a mask renderer");
  const Camera camera = make_orbit_camera(request.view, request.camera);
  const Model seen = deform_model(field, FieldView(request.view, request.camera), original);
  const Image rgba = renderers.color(seen, camera);
  const std::vector<float> depth = renderers.depth(seen, camera);
  const Image coverage = render_layer_mask(field, original, request, renderers.mask);
  options.focal_px = camera.fy;
  return select_part(rgba, depth, coverage, request.rig.region, options, request.rig.silhouette);
}

Model layer_scene(const Project& project, const DeformationField& field, const Model& original,
                  const LayerRequest& request) {
  const FieldView v(request.view, request.camera);
  if (original.character.empty()) {
    if (!request.clip.empty() || !request.anchor.empty())
      throw InputError("new layer: a clip, a time or an anchor needs a model with a skeleton; '" +
                       project.model_path + "' has none");
    return deform_model(field, v, original);
  }
  find_joint_or_throw(original.character, request.anchor, "new layer anchor");
  const CharacterField cf(field, original.character, layer_bindings(project, original.character));
  return deform_character_model(cf, v, request_time(request, original.character), original);
}

PartSelection select_layer_part(const Project& project, const DeformationField& field, const Model& original,
                                const LayerRequest& request, const PartRenderers& renderers,
                                PartSelectOptions options) {
  if (original.character.empty()) return select_layer_part(field, original, request, renderers, options);
  if (!renderers.color || !renderers.depth || !renderers.mask)
    throw InputError("a part selection needs a colour, a depth and a mask renderer");
  const Camera camera = make_orbit_camera(request.view, request.camera);
  const Model seen = layer_scene(project, field, original, request);
  const Image rgba = renderers.color(seen, camera);
  const std::vector<float> depth = renderers.depth(seen, camera);
  const CharacterField cf(field, original.character, layer_bindings(project, original.character));
  const Image coverage = render_character_layer_mask(cf, original, request, renderers.mask);
  options.focal_px = camera.fy;
  return select_part(rgba, depth, coverage, request.rig.region, options, request.rig.silhouette);
}

}  // namespace anamorph
