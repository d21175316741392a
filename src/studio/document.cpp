// The studio document: project + model + field in step, undo/redo over commands.
#include "anamorph/studio/document.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <utility>

#include "anamorph/core/error.h"
#include "anamorph/field/lift.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/layer_part.h"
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
  out.meshes = model.meshes;        // with their skin weights
  out.character = model.character;  // the rig: skeleton, inverse binds and clips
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

ProjectLayer build_layer(const LayerSeed& seed) {
  ProjectLayer layer = layer_from_mask(seed.request, seed.mask);
  layer.clip = seed.request.clip;  // where it sits on a character (as author_layer records it)
  layer.time = seed.request.clip.empty() ? 0.0 : seed.request.time;
  layer.anchor = seed.request.anchor;
  return layer;
}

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
  if (!model_.character.empty() && !model_.character.clips.empty()) timeline_.clip = 0;
  rebuild_field();
}

std::string Document::clip_name() const {
  const auto& clips = model_.character.clips;
  return timeline_.clip >= 0 && static_cast<size_t>(timeline_.clip) < clips.size()
             ? clips[static_cast<size_t>(timeline_.clip)].name
             : std::string();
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
  try {
    sync(change);
  } catch (const Error&) {
    // The field does not take the new state (e.g. VDG on a character with layers at several poses):
    // back to the old one, which it took before.
    sync(revert(*command));
    throw;
  }
  if (merge && undo_pos_ > 0 && undo_pos_ == history_.size() && history_[undo_pos_ - 1]->merge(*command)) {
    if (saved_pos_ && *saved_pos_ == undo_pos_) saved_pos_.reset();  // the saved step itself changed
  } else {
    history_.resize(undo_pos_);
    if (saved_pos_ && *saved_pos_ > undo_pos_) saved_pos_.reset();
    history_.push_back(std::move(command));
    ++undo_pos_;
  }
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
  if (!character_field_) {
    if (!r.clip.empty() || !r.anchor.empty())
      throw InputError("new layer: a pose or an anchor needs a model with a skeleton; '" +
                       project_.model_path + "' has none");
    s.mask = render_layer_mask(field_, model_, s.request, render_mask_);
  } else {
    find_joint_or_throw(model_.character, r.anchor, "new layer anchor");  // named before the render
    s.mask = render_character_layer_mask(*character_field_, model_, s.request, render_mask_);
  }
  return s;
}

void Document::set_anchor(size_t layer, const std::string& joint) {
  if (layer >= project_.layers.size()) throw InputError("set anchor: no layer " + std::to_string(layer));
  if (model_.character.empty())
    throw InputError("set anchor: model '" + project_.model_path + "' has no skeleton");
  find_joint_or_throw(model_.character, joint, "set anchor");
  if (project_.layers[layer].anchor == joint) return;
  execute(make_set_anchor(layer, joint));  // VDG with anchors that differ: InputError, reverted
}

std::vector<double> Document::weights(const FieldView& v) const {
  if (!character_field_) return field_.weights(v);
  return character_field_->weights(v, pose_character(model_.character, now()));
}

OrbitView Document::layer_sees(size_t layer, const FieldView& v) const {
  if (layer >= project_.layers.size()) throw InputError("no layer " + std::to_string(layer));
  const Eigen::Vector3d& target = project_.layers[layer].rig.camera.target;
  if (!character_field_) return v.about(target);
  return character_field_->layer_view(layer, v, pose_character(model_.character, now())).about(target);
}

Model Document::scene(const FieldView& v) const {
  return deform_scene(field_, character_field_.get(), v, now(), model_);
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
  // On a character: at the layer's pose with its anchor, the part taken from the posed render its region
  // was drawn on (design §30).
  r.clip = l.clip;
  r.time = l.time;
  r.anchor = l.anchor;
  const LayerRequest req = turn_layer_place(r);
  const Image coverage = character_field_
                             ? render_character_layer_mask(*character_field_, model_, req, render_mask_)
                             : render_layer_mask(field_, model_, req, render_mask_);
  Image mask(coverage.width, coverage.height, 1, 0);
  for (int y = 0; y < mask.height; ++y)
    for (int x = 0; x < mask.width; ++x) {
      const size_t k = static_cast<size_t>(y) * static_cast<size_t>(mask.width) + static_cast<size_t>(x);
      if (coverage.data[k * static_cast<size_t>(coverage.channels)] > 127 &&
          region_contains(region, {x + 0.5, y + 0.5}))
        mask.data[k] = 255;
    }
  const Model seen = layer_scene(project_, field_, model_, req);
  const Eigen::Vector2d range =
      l.depth.use_range ? Eigen::Vector2d(l.depth.near - l.depth.falloff, l.depth.far + l.depth.falloff)
                        : Eigen::Vector2d(0, std::numeric_limits<double>::max());
  ProjectLayer t = author_turn_layer(r, seen, mask, range, {}, project_.layers.size());
  const size_t index = project_.layers.size();
  execute(make_add_layer(index, std::move(t)));
  selection_ = {index, std::nullopt};
  return index;
}

void Document::set_region(size_t layer, const RegionRequest& region, const std::optional<LayerDepth>& depth) {
  if (layer >= project_.layers.size()) throw InputError("set region: no layer " + std::to_string(layer));
  if (!render_mask_) throw InputError("set region: the document has no mask renderer");
  const ProjectLayer& l = project_.layers[layer];
  // The layer was rigged on the model as the layers below it deform it.
  Project below = project_;
  below.layers.resize(layer);
  LayerRequest req;
  req.view = l.rig.view;
  req.camera = l.rig.camera;
  req.clip = l.clip, req.time = l.time, req.anchor = l.anchor;  // on a character: the pose it was rigged on
  const LayerDepth& d = depth ? *depth : l.depth;
  if (depth) validate_depth(*depth);
  if (d.use_range) req.depth_range = Eigen::Vector2d(d.near, d.far);
  const Image mask = model_.character.empty()
                         ? render_layer_mask(build_field(below), model_, req, render_mask_)
                         : render_character_layer_mask(build_character_field(below, model_.character), model_,
                                                       req, render_mask_);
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
  const std::string label = region.empty() ? "clear region" : "set region";
  if (!depth) {
    execute(make_add_handle(layer, std::move(rig), label));
    return;
  }
  ProjectLayer after = l;
  after.rig = std::move(rig);
  after.depth = *depth;
  execute(make_replace_layer(layer, std::move(after), label + " and depth range"));
}

size_t Document::mirror_handle(size_t layer, size_t handle, const std::array<Eigen::Vector2d, 2>& line) {
  if (layer >= project_.layers.size()) throw InputError("mirror handle: no layer " + std::to_string(layer));
  const Rig& rig = project_.layers[layer].rig;
  if (handle >= rig.handles.size())
    throw InputError("mirror handle: layer " + std::to_string(layer) + " has no handle " +
                     std::to_string(handle));
  for (const RigBone& b : rig.bones)
    if (static_cast<size_t>(b.handle) == handle)
      throw InputError("mirror handle: a bone is not a point handle");
  for (const RigCage& c : rig.cages)
    for (int h : c.handles)
      if (static_cast<size_t>(h) == handle)
        throw InputError("mirror handle: a cage corner is not a point handle");
  const Eigen::Vector2d dir = line[1] - line[0];
  if (!line[0].allFinite() || !dir.allFinite() || !(dir.norm() > 1e-9))
    throw InputError("mirror handle: the mirror line needs two distinct finite points");
  const Eigen::Vector2d u = dir.normalized();
  const Eigen::Matrix2d reflect = 2.0 * u * u.transpose() - Eigen::Matrix2d::Identity();
  const RigHandle& h = rig.handles[handle];
  const Eigen::Vector2d at = line[0] + reflect * (h.rest - line[0]);
  if (!(at.x() >= 0 && at.y() >= 0 && at.x() <= rig.camera.width && at.y() <= rig.camera.height))
    throw InputError("mirror handle: the mirror image of handle " + std::to_string(handle) +
                     " lies outside the layer's image");
  Rig after = rig_with_handle(rig, at);
  const size_t b = handle_at(after, at);
  after.handles[b].translation = reflect * h.translation;
  after.handles[b].rotation = -h.rotation;
  execute(make_add_handle(layer, std::move(after), "mirror handle"));
  mirror_pairs_.push_back({layer, handle, b, line[0], reflect});
  selection_ = {layer, b};
  return b;
}

std::optional<MirrorPartner> Document::mirror_partner(size_t layer, size_t handle) const {
  if (layer >= project_.layers.size()) return std::nullopt;
  const Rig& rig = project_.layers[layer].rig;
  for (auto it = mirror_pairs_.rbegin(); it != mirror_pairs_.rend(); ++it) {
    if (it->layer != layer || (it->a != handle && it->b != handle)) continue;
    if (it->a >= rig.handles.size() || it->b >= rig.handles.size()) continue;
    // Still each other's reflection (the handles were not removed, re-ordered or undone away).
    const Eigen::Vector2d ra = rig.handles[it->a].rest, rb = rig.handles[it->b].rest;
    if ((it->origin + it->reflect * (ra - it->origin) - rb).norm() > 1.0) continue;
    return MirrorPartner{it->a == handle ? it->b : it->a, it->reflect};
  }
  return std::nullopt;
}

std::array<Eigen::Vector2d, 2> Document::auto_mirror_line(size_t layer) const {
  if (layer >= project_.layers.size()) throw InputError("mirror line: no layer " + std::to_string(layer));
  const Rig& rig = project_.layers[layer].rig;
  return model_mirror_line(model_, make_orbit_camera(rig.view, rig.camera));
}

size_t Document::add_mirror_layer(size_t layer, const MirrorPlane& plane) {
  if (layer >= project_.layers.size()) throw InputError("mirror layer: no layer " + std::to_string(layer));
  const size_t at = project_.layers.size();
  execute(make_add_layer(at, mirror_layer(project_.layers[layer], plane)));
  selection_ = {at, std::nullopt};
  return at;
}

OrbitParams Document::frame_layer_region(size_t layer, const FramingOptions& options) const {
  if (layer >= project_.layers.size()) throw InputError("frame region: no layer " + std::to_string(layer));
  const ProjectLayer& l = project_.layers[layer];
  const Rig& rig = l.rig;
  // What the layer was rigged on: the model as the layers below it deform it at the layer's view.
  Project below = project_;
  below.layers.resize(layer);
  const DeformationField below_field = build_field(below);
  Model seen;
  if (model_.character.empty()) {
    seen = deform_model(below_field, FieldView(rig.view, rig.camera), model_);
  } else {  // the character posed as the layer was authored
    const CharacterField cf(below_field, model_.character, layer_bindings(below, model_.character));
    LayerRequest at;
    at.clip = l.clip, at.time = l.time;
    seen = deform_character_model(cf, FieldView(rig.view, rig.camera), request_time(at, model_.character),
                                  model_);
  }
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

void Document::deformed(const FieldView& v, Model& out) const {
  if (character_field_)
    out = deform_character_bind(*character_field_, v, now(), model_);
  else
    deform_model(field_, v, model_, out);
}

void Document::rebuild_character() {
  if (model_.character.empty()) {
    character_field_.reset(), rest_character_field_.reset();
    return;
  }
  character_field_ =
      std::make_unique<CharacterField>(field_, model_.character, layer_bindings(project_, model_.character));
  if (!rest_character_field_ || model_revision_ != rest_revision_)
    rest_character_field_ =
        std::make_unique<CharacterField>(DeformationField{}, model_.character, std::vector<LayerBinding>{});
  rest_revision_ = model_revision_;
}

void Document::rebuild_field() {
  FieldOptions o = field_.options();
  o.mode = project_.blend;
  field_ = DeformationField(o);
  apply_vdg_settings(project_, field_);  // identity views, as build_field sets them
  warps_.clear();
  for (const ProjectLayer& l : project_.layers) {
    // A turn layer has no rig to warp with (design §29): its field layer makes its own identity warp.
    std::shared_ptr<const RigWarp> warp = l.turn ? nullptr : std::make_shared<RigWarp>(l.rig);
    warps_.push_back(warp);
    field_.add_layer(field_layer(l, warp));
  }
  rebuild_character();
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
    rebuild_character();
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
