// Framing, deforming whole models, and authoring layers on the deformed render.
#include "anamorph/project/pipeline.h"

#include <cmath>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"

namespace anamorph {

OrbitParams frame_model(const Model& model, const FramingOptions& o) {
  if (!(o.fov_deg > 0 && o.fov_deg < 180))
    throw InputError("field of view must lie in (0, 180) degrees, got " + std::to_string(o.fov_deg));
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
    throw InputError("image size must lie in [1, 16384] px, got " + std::to_string(o.width) + "x" +
                     std::to_string(o.height));
  const Bounds b = model.bounds();
  if (!b.valid) throw InputError("the model has no finite points to frame");
  OrbitParams p;
  p.target = b.center().cast<double>();
  p.fov_y = deg_to_rad(o.fov_deg);
  p.width = o.width;
  p.height = o.height;
  const double half_v = 0.5 * p.fov_y;
  const double half_h = std::atan(std::tan(half_v) * o.width / o.height);
  const double r = std::max(1e-6, static_cast<double>(b.radius()));
  if (o.radius) {
    if (!(*o.radius > 0) || !std::isfinite(*o.radius))
      throw InputError("orbit radius must be positive, got " + std::to_string(*o.radius));
    if (*o.radius <= r)
      throw InputError("orbit radius " + std::to_string(*o.radius) +
                       " puts the camera inside the model (its bounding sphere has radius " + std::to_string(r) + ")");
    p.radius = *o.radius;
  } else {
    p.radius = 1.05 * r / std::sin(std::min(half_v, half_h));
  }
  return p;
}

void deform_model(const DeformationField& field, const OrbitView& v, const Model& model, Model& out) {
  out.source_path = model.source_path;
  if (model.has_splats()) deform_splats(field, v, model.splats, out.splats);
  else out.splats = SplatCloud{};
  out.meshes.resize(model.meshes.size());
  for (size_t i = 0; i < model.meshes.size(); ++i) deform_mesh(field, v, model.meshes[i], out.meshes[i]);
}

Model deform_model(const DeformationField& field, const OrbitView& v, const Model& model) {
  Model out;
  deform_model(field, v, model, out);
  return out;
}

ProjectLayer author_layer(const Project& project, const Model& original, const LayerRequest& req,
                          const HandleScript& script, const MaskRenderer& render_mask) {
  if (script.handles.empty()) throw InputError("the handle script places no handles");
  if (!render_mask) throw InputError("author_layer needs a mask renderer");
  const Camera camera = make_orbit_camera(req.view, req.camera);
  const DeformationField field = build_field(project);
  const Model deformed = field.is_identity(req.view) ? Model{} : deform_model(field, req.view, original);
  const Model& seen = field.is_identity(req.view) ? original : deformed;
  std::optional<Eigen::Vector2f> range;
  if (req.depth_range) range = req.depth_range->cast<float>();
  const Image mask = render_mask(seen, camera, range);

  std::vector<Eigen::Vector2d> points;
  for (const auto& h : script.handles) points.push_back(h.at);
  ProjectLayer layer;
  layer.name = req.name.empty() ? "layer " + std::to_string(project.layers.size() + 1) : req.name;
  layer.basis = req.basis;
  validate_basis(layer.basis);
  if (req.depth_range) {
    layer.depth.use_range = true;
    layer.depth.near = (*req.depth_range)[0];
    layer.depth.far = (*req.depth_range)[1];
    layer.depth.falloff = req.depth_falloff;
  }
  validate_depth(layer.depth);
  layer.rig = build_rig(mask, req.view, req.camera, points, req.rig);
  if (layer.rig.handles.size() != script.handles.size())
    throw InputError("the rig has " + std::to_string(layer.rig.handles.size()) + " handles for " +
                     std::to_string(script.handles.size()) + " script entries");
  for (size_t i = 0; i < script.handles.size(); ++i) {
    layer.rig.handles[i].translation = script.handles[i].translate;
    layer.rig.handles[i].rotation = deg_to_rad(script.handles[i].rotate_deg);
  }
  return layer;
}

}  // namespace anamorph
