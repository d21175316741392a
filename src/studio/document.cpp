// The studio document: project + model + field in step, undo/redo over commands.
#include "anamorph/studio/document.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <utility>

#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/mirror.h"
#include "anamorph/rig/region.h"
#include "anamorph/rig/rig_warp.h"

namespace anamorph::studio {

namespace fs = std::filesystem;

namespace {

fs::path untitled_base() { return fs::current_path() / "untitled.anamorph.json"; }

}  // namespace

Model load_studio_model(const std::string& name, const ModelLoadOptions& o) {
  DemoOptions d;
  d.splat_count = o.demo_splats;
  d.mesh_resolution = o.demo_mesh_resolution;
  return load_model_or_builtin(name, d);
}

Model preview_model(const Model& model, size_t max_splats) {
  if (max_splats == 0) throw InputError("preview_model: max_splats must be at least 1");
  const SplatCloud& s = model.splats;
  if (s.size() <= max_splats) return model;
  const size_t k = (s.size() + max_splats - 1) / max_splats, n = (s.size() + k - 1) / k;
  Model out;
  out.source_path = model.source_path;
  out.meshes = model.meshes;
  SplatCloud& p = out.splats;
  p.resize(n, s.sh_degree, s.normals.rows() > 0);
  const float grow = 0.5f * std::log(static_cast<float>(k));
  for (size_t i = 0; i < n; ++i) {
    const long src = static_cast<long>(i * k), dst = static_cast<long>(i);
    p.positions.row(dst) = s.positions.row(src);
    p.log_scales.row(dst) = s.log_scales.row(src).array() + grow;
    p.rotations.row(dst) = s.rotations.row(src);
    p.opacity_logits[dst] = s.opacity_logits[src];
    p.sh_dc.row(dst) = s.sh_dc.row(src);
    if (s.sh_rest.cols() > 0) p.sh_rest.row(dst) = s.sh_rest.row(src);
    if (s.normals.rows() > 0) p.normals.row(dst) = s.normals.row(src);
  }
  return out;
}

FramingOptions framing_options(int size) {
  FramingOptions o;
  o.width = o.height = size;
  return o;
}

bool is_project_file(const fs::path& path) {
  const std::string s = path.filename().string();
  auto ends = [&](const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends(".anamorph.json")) return true;
  if (!ends(".json")) return false;
  std::ifstream in(path);
  std::string head(256, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  return head.find("anamorph-project") != std::string::npos;
}

ProjectLayer build_layer(const LayerSeed& seed) { return layer_from_mask(seed.request, seed.mask); }

Rig rig_with_handle(const Rig& rig, const Eigen::Vector2d& point, const BbwOptions& bbw) {
  Rig out = rig;
  const std::vector<int> added = add_handles(out, {point}, bbw);
  const bool posed = std::any_of(rig.handles.begin(), rig.handles.end(), [](const RigHandle& h) {
    return h.translation.squaredNorm() > 0 || h.rotation != 0;
  });
  if (posed && rig.mesh.skirt_triangles.rows() > 0) {
    const RigWarp before(rig);  // the pose as it was, at the new handle's (snapped) rest position
    for (int k : added) {
      RigHandle& h = out.handles[static_cast<size_t>(k)];
      Eigen::Matrix2d J;
      h.translation = before.map(h.rest, &J) - h.rest;
      h.rotation = std::atan2(J(1, 0) - J(0, 1), J(0, 0) + J(1, 1));  // closest rotation's angle
    }
  }
  return out;
}

Rig rig_with_shapes(const Rig& rig, const RigShapes& shapes, const BbwOptions& bbw) {
  Rig out = rig;
  add_shapes(out, {}, shapes, bbw);
  return out;
}

Document::Document(Model model, Project project, MaskRenderer render_mask)
    : model_(std::move(model)),
      project_(std::move(project)),
      render_mask_(std::move(render_mask)),
      model_up_(project_.up) {
  rebuild_field();
}

Document Document::open(const std::string& path_or_name, const ModelLoadOptions& options,
                        MaskRenderer render_mask) {
  if (!is_builtin_model(path_or_name) && is_project_file(path_or_name)) {
    Project p = load_project(path_or_name);
    Model m = load_studio_model(resolve_model_path(p, path_or_name), options);
    to_y_up(m, p.up);  // the project works Y-up
    Document d(std::move(m), std::move(p), std::move(render_mask));
    d.path_ = fs::absolute(path_or_name);
    return d;
  }
  Model m = load_studio_model(path_or_name, options);
  Project p = new_project(path_or_name, untitled_base());
  p.up = options.up;
  to_y_up(m, p.up);
  return Document(std::move(m), std::move(p), std::move(render_mask));
}

bool Document::dirty() const { return !saved_pos_ || *saved_pos_ != undo_pos_; }

void Document::save(const fs::path& path) {
  if (path.empty() && path_.empty())
    throw InputError("the project is untitled: give a file name to save it to");
  const fs::path target = path.empty() ? path_ : fs::absolute(path);
  Project p = project_;
  if (target != path_) {
    // Store the model path relative to the new location (and refresh its checksum).
    const std::string model = resolve_model_path(project_, path_.empty() ? untitled_base() : path_);
    const Project fresh = new_project(model, target);
    p.model_path = fresh.model_path;
    p.model_checksum = fresh.model_checksum;
  }
  save_project(target, p);
  project_.model_path = p.model_path;
  project_.model_checksum = p.model_checksum;
  path_ = target;
  saved_pos_ = undo_pos_;
}

Change Document::apply(Command& command) {
  if (!command.edits_shot()) return command.apply(project_);
  command.apply_shot(shot_);
  return {Change::kShot, 0};
}

Change Document::revert(Command& command) {
  if (!command.edits_shot()) return command.revert(project_);
  command.revert_shot(shot_);
  return {Change::kShot, 0};
}

void Document::execute(std::unique_ptr<Command> command, bool merge) {
  const Change change = apply(*command);  // throws: nothing changed
  if (merge && undo_pos_ > 0 && undo_pos_ == history_.size() && history_[undo_pos_ - 1]->merge(*command)) {
    if (saved_pos_ && *saved_pos_ == undo_pos_) saved_pos_.reset();  // the saved step itself changed
  } else {
    history_.resize(undo_pos_);
    if (saved_pos_ && *saved_pos_ > undo_pos_) saved_pos_.reset();
    history_.push_back(std::move(command));
    ++undo_pos_;
  }
  sync(change);
}

void Document::undo() {
  if (!can_undo()) return;
  const Change change = revert(*history_[undo_pos_ - 1]);
  --undo_pos_;
  sync(change);
}

void Document::redo() {
  if (!can_redo()) return;
  const Change change = apply(*history_[undo_pos_]);
  ++undo_pos_;
  sync(change);
}

std::string Document::undo_label() const { return can_undo() ? history_[undo_pos_ - 1]->label() : ""; }
std::string Document::redo_label() const { return can_redo() ? history_[undo_pos_]->label() : ""; }

LayerSeed Document::seed_layer(const LayerRequest& r) const {
  if (!render_mask_) throw InputError("new layer: the document has no mask renderer");
  LayerSeed s;
  s.request = r;
  s.request.name = layer_name(r, project_.layers.size());
  layer_depth(r);  // a bad range is reported before the (slow) render
  s.mask = render_layer_mask(field_, model_, s.request, render_mask_);
  return s;
}

size_t Document::new_layer(const LayerRequest& request) {
  ProjectLayer layer = build_layer(seed_layer(request));
  const size_t index = project_.layers.size();
  execute(make_add_layer(index, std::move(layer)));
  selection_ = {index, std::nullopt};
  return index;
}

size_t Document::new_turn_layer(size_t layer, TurnRequest r) {
  if (layer >= project_.layers.size()) throw InputError("turn layer: no layer " + std::to_string(layer));
  if (!render_mask_) throw InputError("turn layer: the document has no mask renderer");
  const ProjectLayer& l = project_.layers[layer];
  const SilhouetteRegion& region = l.rig.silhouette.region;
  if (region.empty())
    throw InputError("turn layer: layer '" + l.name + "' has no region: pick a part or draw a lasso first");
  r.view = l.rig.view;
  r.camera = l.rig.camera;
  LayerRequest req;
  req.view = r.view;
  req.camera = r.camera;
  const Image coverage = render_layer_mask(field_, model_, req, render_mask_);
  Image mask(coverage.width, coverage.height, 1, 0);
  for (int y = 0; y < mask.height; ++y)
    for (int x = 0; x < mask.width; ++x) {
      const size_t k = static_cast<size_t>(y) * static_cast<size_t>(mask.width) + static_cast<size_t>(x);
      if (coverage.data[k * static_cast<size_t>(coverage.channels)] > 127 &&
          region_contains(region, {x + 0.5, y + 0.5}))
        mask.data[k] = 255;
    }
  const Camera camera = make_orbit_camera(r.view, r.camera);
  Model seen;
  deform_model(field_, FieldView(r.view, r.camera), model_, seen);
  const Eigen::Vector2d range =
      l.depth.use_range ? Eigen::Vector2d(l.depth.near - l.depth.falloff, l.depth.far + l.depth.falloff)
                        : Eigen::Vector2d(0, std::numeric_limits<double>::max());
  const std::vector<Eigen::Vector3d> part = part_points(seen, camera, mask, range, {});
  const std::vector<Eigen::Vector3d> all = model_points(seen);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& q : all) centroid += q;
  if (!all.empty()) centroid /= static_cast<double>(all.size());
  ProjectLayer t = turn_project_layer(r, make_turn(r, camera, part, centroid), project_.layers.size());
  const size_t index = project_.layers.size();
  execute(make_add_layer(index, std::move(t)));
  selection_ = {index, std::nullopt};
  return index;
}

void Document::set_region(size_t layer, const RegionRequest& region) {
  if (layer >= project_.layers.size()) throw InputError("set region: no layer " + std::to_string(layer));
  if (!render_mask_) throw InputError("set region: the document has no mask renderer");
  const ProjectLayer& l = project_.layers[layer];
  // The layer was rigged on the model as the layers below it deform it.
  Project below = project_;
  below.layers.resize(layer);
  LayerRequest req;
  req.view = l.rig.view;
  req.camera = l.rig.camera;
  if (l.depth.use_range) req.depth_range = Eigen::Vector2d(l.depth.near, l.depth.far);
  const Image mask = render_layer_mask(build_field(below), model_, req, render_mask_);
  RigOptions options;
  options.mesh = l.rig.mesh_options;
  options.region = region;
  // The same handles, bones, cages and cuts; build_rig orders the handles points, bones, cage corners.
  std::vector<uint8_t> shaped(l.rig.handles.size(), 0);
  for (const RigBone& b : l.rig.bones) shaped[static_cast<size_t>(b.handle)] = 1;
  for (const RigCage& c : l.rig.cages)
    for (int h : c.handles) shaped[static_cast<size_t>(h)] = 1;
  std::vector<Eigen::Vector2d> points;
  std::vector<size_t> old_of;  // new handle index -> old one
  for (size_t j = 0; j < l.rig.handles.size(); ++j)
    if (!shaped[j]) points.push_back(l.rig.handles[j].rest), old_of.push_back(j);
  RigShapes shapes;
  shapes.bones = l.rig.bones;
  shapes.cages = l.rig.cages;
  shapes.cuts = l.rig.cuts;
  for (const RigBone& b : l.rig.bones) old_of.push_back(static_cast<size_t>(b.handle));
  for (const RigCage& c : l.rig.cages)
    for (int h : c.handles) old_of.push_back(static_cast<size_t>(h));
  Rig rig = build_rig(mask, l.rig.view, l.rig.camera, points, options, shapes);
  for (size_t j = 0; j < rig.handles.size() && j < old_of.size(); ++j) {
    rig.handles[j].translation = l.rig.handles[old_of[j]].translation;
    rig.handles[j].rotation = l.rig.handles[old_of[j]].rotation;
  }
  execute(make_add_handle(layer, std::move(rig), region.empty() ? "clear region" : "set region"));
}

OrbitParams Document::frame_layer_region(size_t layer, const FramingOptions& options) const {
  if (layer >= project_.layers.size()) throw InputError("frame region: no layer " + std::to_string(layer));
  const ProjectLayer& l = project_.layers[layer];
  const Rig& rig = l.rig;
  // What the layer was rigged on: the model as the layers below it deform it at the layer's view.
  Project below = project_;
  below.layers.resize(layer);
  const Model seen = deform_model(build_field(below), FieldView(rig.view, rig.camera), model_);
  const Camera cam = make_orbit_camera(rig.view, rig.camera);
  auto acts_on = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d c = cam.to_camera(p);
    if (!(c.z() > 0) || (l.depth.use_range && (c.z() < l.depth.near || c.z() > l.depth.far))) return false;
    const Eigen::Vector2d px = cam.project_camera(c);
    return px.allFinite() && silhouette_contains(rig.silhouette, px) &&
           region_contains(rig.silhouette.region, px);
  };
  // The points inside (splat centres with their opacities, mesh vertices), framed by the bulk rule.
  Model inside;
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = 0; i < seen.splats.positions.rows(); ++i)
    if (acts_on(seen.splats.positions.row(i).transpose().cast<double>())) rows.push_back(i);
  inside.splats.resize(rows.size(), 0);
  for (size_t k = 0; k < rows.size(); ++k) {
    const auto r = static_cast<Eigen::Index>(k);
    inside.splats.positions.row(r) = seen.splats.positions.row(rows[k]);
    inside.splats.opacity_logits[r] = seen.splats.opacity_logits[rows[k]];
    inside.splats.log_scales.row(r).setZero();
    inside.splats.rotations.row(r) << 1, 0, 0, 0;
    inside.splats.sh_dc.row(r).setZero();
  }
  TriMesh vertices;
  std::vector<Eigen::Vector3f> kept;
  for (const TriMesh& m : seen.meshes)
    for (Eigen::Index v = 0; v < m.vertices.rows(); ++v)
      if (acts_on(m.vertices.row(v).transpose().cast<double>()))
        kept.push_back(m.vertices.row(v).transpose());
  if (!kept.empty()) {
    vertices.vertices.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (size_t k = 0; k < kept.size(); ++k) vertices.vertices.row(static_cast<Eigen::Index>(k)) = kept[k];
    inside.meshes.push_back(std::move(vertices));
  }
  const Bounds box = model_bulk_bounds(inside, options.bulk);
  if (!box.valid)
    throw InputError("frame region: nothing of the model lies inside layer '" + l.name + "'" +
                     (rig.silhouette.region.empty() ? "'s silhouette" : "'s region") + " at its view");
  return frame_bounds(box, options);
}

size_t Document::handle_at(const Rig& rig, const Eigen::Vector2d& point) {
  size_t best = rig.handles.size();
  double best_d = 1e300;
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const double d = (rig.handles[j].rest - point).norm();
    if (d < best_d) best_d = d, best = j;
  }
  if (best == rig.handles.size() || best_d > 0.5)
    throw InputError("no handle at (" + std::to_string(point.x()) + ", " + std::to_string(point.y()) + ")");
  return best;
}

size_t Document::add_handle(size_t layer, const Eigen::Vector2d& point) {
  if (layer >= project_.layers.size()) throw InputError("add handle: no layer " + std::to_string(layer));
  Rig after = rig_with_handle(project_.layers[layer].rig, point);
  const size_t h = handle_at(after, point);
  execute(make_add_handle(layer, std::move(after)));
  selection_ = {layer, h};
  return h;
}

void Document::add_shapes(size_t layer, const RigShapes& shapes) {
  if (layer >= project_.layers.size()) throw InputError("add shapes: no layer " + std::to_string(layer));
  execute(make_add_handle(layer, rig_with_shapes(project_.layers[layer].rig, shapes),
                          !shapes.bones.empty()   ? "add bone"
                          : !shapes.cages.empty() ? "add cage"
                                                  : "add cut"));
}

void Document::deformed(const FieldView& v, Model& out) const { deform_model(field_, v, model_, out); }

void Document::rebuild_field() {
  FieldOptions o = field_.options();
  o.mode = project_.blend;
  field_ = DeformationField(o);
  apply_vdg_settings(project_, field_);  // identity views, as build_field sets them
  warps_.clear();
  for (const ProjectLayer& l : project_.layers) {
    // A turn layer has no rig to warp with (design §27): its field layer makes its own identity warp.
    std::shared_ptr<const RigWarp> warp = l.turn ? nullptr : std::make_shared<RigWarp>(l.rig);
    warps_.push_back(warp);
    field_.add_layer(field_layer(l, warp));
  }
}

void Document::sync(const Change& c) {
  if (c.kind == Change::kShot) {
    ++shot_revision_;
    return;
  }
  ++field_revision_;
  if (c.kind == Change::kModelFrame && project_.up != model_up_) {
    // Back to the file's frame, then up from the new axis (−y ↔ +y only flips signs: exact).
    from_y_up(model_, model_up_);
    to_y_up(model_, project_.up);
    model_up_ = project_.up;
    ++model_revision_;
  }
  if (c.kind == Change::kStructure || c.kind == Change::kModelFrame || c.layer >= warps_.size() ||
      warps_.size() != project_.layers.size()) {
    rebuild_field();
  } else {
    const ProjectLayer& l = project_.layers[c.layer];
    if (l.turn) {
      warps_[c.layer] = nullptr;
    } else if (c.kind == Change::kPose) {
      // A re-posed copy goes to the field: a warp the field holds is never changed under it (a view
      // may be deforming with it). The copy keeps the location tables; only the pose is recomputed.
      auto posed = std::make_shared<RigWarp>(*warps_[c.layer]);
      posed->set_pose(l.rig);
      warps_[c.layer] = std::move(posed);
    } else if (c.kind == Change::kLayer) {
      warps_[c.layer] = std::make_shared<RigWarp>(l.rig);
    }
    field_.replace_layer(c.layer, field_layer(l, warps_[c.layer]));
  }
  clamp_selection();
}

void Document::clamp_selection() {
  if (selection_.layer && *selection_.layer >= project_.layers.size()) selection_ = {};
  if (selection_.layer && selection_.handle &&
      *selection_.handle >= project_.layers[*selection_.layer].rig.handles.size())
    selection_.handle.reset();
}

}  // namespace anamorph::studio
