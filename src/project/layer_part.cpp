#include "anamorph/project/layer_part.h"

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

}  // namespace anamorph
