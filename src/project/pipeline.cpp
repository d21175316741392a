// Framing, deforming whole models, and authoring layers on the deformed render.
#include "anamorph/project/pipeline.h"

#include <cmath>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"

namespace anamorph {

void deform_model(const DeformationField& field, const FieldView& v, const Model& model, Model& out) {
  out.source_path = model.source_path;
  out.character = model.character;  // the field acts in bind space; the rig is the model's
  if (model.has_splats())
    deform_splats(field, v, model.splats, out.splats);
  else
    out.splats = SplatCloud{};
  out.meshes.resize(model.meshes.size());
  for (size_t i = 0; i < model.meshes.size(); ++i) deform_mesh(field, v, model.meshes[i], out.meshes[i]);
}

Model deform_model(const DeformationField& field, const FieldView& v, const Model& model) {
  Model out;
  deform_model(field, v, model, out);
  return out;
}

std::string layer_name(const LayerRequest& request, size_t layer_count) {
  return request.name.empty() ? "layer " + std::to_string(layer_count + 1) : request.name;
}

// A new layer's camera clip in units of its orbit radius: the identity up to r/3000 in front of the
// camera, fully acting from r/3000 + r/300 on (1e-3 and 1e-2 world units at the default r = 3), so
// the gate is the same at any scene scale (docs/design.md §2).
constexpr double kMinDepthPerRadius = 1.0 / 3000.0;
constexpr double kMinDepthFalloffPerRadius = 1.0 / 300.0;

LayerDepth layer_depth(const LayerRequest& req) {
  LayerDepth d;
  // A capture in millimetres gets the gate a metre-scale one gets (with fixed world units its ramp
  // would be 1000× too steep there, and g' enters J).
  if (std::isfinite(req.camera.radius) && req.camera.radius > 0.0) {
    d.min_depth = kMinDepthPerRadius * req.camera.radius;
    d.min_depth_falloff = kMinDepthFalloffPerRadius * req.camera.radius;
  }
  if (req.depth_range) {
    d.use_range = true;
    d.near = (*req.depth_range)[0];
    d.far = (*req.depth_range)[1];
    d.falloff = req.depth_falloff;
  }
  validate_depth(d);
  return d;
}

size_t count_faint_splats(const Model& model, double min_opacity) {
  size_t n = 0;
  for (size_t i = 0; i < model.splats.size(); ++i) n += model.splats.opacity(i) < min_opacity;
  return n;
}

Model without_faint_splats(const Model& model, double min_opacity) {
  Model out = model;
  for (size_t i = 0; i < out.splats.size(); ++i)
    if (out.splats.opacity(i) < min_opacity) out.splats.opacity_logits[static_cast<Eigen::Index>(i)] = -1e4f;
  return out;
}

Model deform_scene(const DeformationField& field, const CharacterField* character_field, const FieldView& v,
                   const CharacterTime& now, const Model& model) {
  if (model.character.empty()) return deform_model(field, v, model);
  if (!character_field) throw InputError("a model with a character needs the field on its character");
  return deform_character_model(*character_field, v, now, model);
}

CharacterTime request_time(const LayerRequest& req, const Character& character) {
  CharacterTime t;
  t.clip = find_clip_or_throw(character, req.clip, "new layer");
  if (t.clip >= 0) {
    if (!std::isfinite(req.time)) throw InputError("new layer: the time is not finite");
    t.time = req.time;
  }
  return t;
}

namespace {

// Checks the mask's size and channels against the request's camera.
void check_mask(const Image& mask, const Camera& camera) {
  if (mask.channels != 1 || mask.width != camera.width || mask.height != camera.height)
    throw InputError("new layer: the mask renderer returned a " + std::to_string(mask.width) + "x" +
                     std::to_string(mask.height) + "x" + std::to_string(mask.channels) + " image for a " +
                     std::to_string(camera.width) + "x" + std::to_string(camera.height) + " view");
}

void check_min_opacity(const LayerRequest& req) {
  if (!(req.min_opacity >= 0.0 && req.min_opacity <= 1.0))
    throw InputError("new layer: the minimum opacity must be in [0, 1], got " +
                     std::to_string(req.min_opacity));
}

}  // namespace

Image render_character_layer_mask(const CharacterField& field, const Model& original, const LayerRequest& req,
                                  const MaskRenderer& render_mask) {
  if (!render_mask) throw InputError("a new layer needs a mask renderer");
  check_min_opacity(req);
  const Camera camera = make_orbit_camera(req.view, req.camera);
  std::optional<Eigen::Vector2f> range;
  if (req.depth_range) range = req.depth_range->cast<float>();
  const CharacterTime now = request_time(req, field.character());
  Model seen = deform_character_model(field, FieldView(req.view, req.camera), now, original);
  if (req.min_opacity > 0.0 && count_faint_splats(seen, req.min_opacity) > 0)
    seen = without_faint_splats(seen, req.min_opacity);
  Image mask = render_mask(seen, camera, range);
  check_mask(mask, camera);
  return mask;
}

Image render_layer_mask(const DeformationField& field, const Model& original, const LayerRequest& req,
                        const MaskRenderer& render_mask) {
  if (!render_mask) throw InputError("a new layer needs a mask renderer");
  const Camera camera = make_orbit_camera(req.view, req.camera);
  std::optional<Eigen::Vector2f> range;
  if (req.depth_range) range = req.depth_range->cast<float>();
  const FieldView seen_from(req.view, req.camera);  // the layers before, weighed from this camera
  if (!(req.min_opacity >= 0.0 && req.min_opacity <= 1.0))
    throw InputError("new layer: the minimum opacity must be in [0, 1], got " +
                     std::to_string(req.min_opacity));
  const bool faint = req.min_opacity > 0.0 && count_faint_splats(original, req.min_opacity) > 0;
  Image mask;
  if (field.is_identity(seen_from))
    mask = faint ? render_mask(without_faint_splats(original, req.min_opacity), camera, range)
                 : render_mask(original, camera, range);
  else
    mask = render_mask(faint ? without_faint_splats(deform_model(field, seen_from, original), req.min_opacity)
                             : deform_model(field, seen_from, original),
                       camera, range);
  if (mask.channels != 1 || mask.width != camera.width || mask.height != camera.height)
    throw InputError("new layer: the mask renderer returned a " + std::to_string(mask.width) + "x" +
                     std::to_string(mask.height) + "x" + std::to_string(mask.channels) + " image for a " +
                     std::to_string(camera.width) + "x" + std::to_string(camera.height) + " view");
  return mask;
}

ProjectLayer layer_from_mask(const LayerRequest& req, const Image& mask,
                             const std::vector<Eigen::Vector2d>& handle_points, const RigShapes& shapes) {
  ProjectLayer layer;
  layer.name = req.name;
  layer.basis = req.basis;
  validate_basis(layer.basis);
  layer.depth = layer_depth(req);
  layer.rig = build_rig(mask, req.view, req.camera, handle_points, req.rig, shapes);
  if (layer.rig.mesh.vertices.rows() == 0)
    throw InputError("the model covers nothing from this view: no silhouette to rig");
  return layer;
}

ProjectLayer author_layer(const Project& project, const Model& original, const LayerRequest& req,
                          const HandleScript& script, const MaskRenderer& render_mask) {
  if (script.handle_count() == 0) throw InputError("the handle script places no handles");
  LayerRequest named = req;
  named.name = layer_name(req, project.layers.size());
  Image mask;
  if (original.character.empty()) {
    if (!req.clip.empty() || !req.anchor.empty())
      throw InputError("new layer: --clip, --time and --anchor need a model with a skeleton; '" +
                       project.model_path + "' has none");
    mask = render_layer_mask(build_field(project), original, named, render_mask);
  } else {
    find_joint_or_throw(original.character, req.anchor, "new layer anchor");  // named before any render
    mask = render_character_layer_mask(build_character_field(project, original.character), original, named,
                                       render_mask);
  }
  std::vector<Eigen::Vector2d> points;
  for (const auto& h : script.handles) points.push_back(h.at);
  ProjectLayer layer = layer_from_mask(named, mask, points, script_shapes(script));
  layer.clip = req.clip;
  layer.time = req.clip.empty() ? 0.0 : req.time;
  layer.anchor = req.anchor;
  set_script_transforms(layer.rig, script);
  return layer;
}

}  // namespace anamorph
