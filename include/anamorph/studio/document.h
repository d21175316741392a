// The studio's document: a project, the model it deforms, the deformation field kept in step with the
// project, the selection, and undo/redo over Commands. No GL: the mask of a new layer comes from a
// MaskRenderer callback (the studio passes its GL renderer, tests a CPU rasteriser).
//
// Threading: a Document is used from one thread (the UI's). The slow parts of an edit (building a
// rig, re-meshing for a new handle) are free functions on plain values (build_layer, rig_with_handle)
// that may run on a worker; their result is applied with a command on the document's thread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/framing.h"
#include "anamorph/model/model.h"
#include "anamorph/project/mirror.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/project/turn.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "anamorph/studio/commands.h"
#include "anamorph/studio/timeline.h"

namespace anamorph::studio {

struct ModelLoadOptions {
  size_t demo_splats = 300000;  // Gaussians of the built-in "demo" model (1..50,000,000)
  int demo_mesh_resolution = 48;
  UpAxis up = UpAxis::kPlusY;  // up axis of a model opened on its own (a project has its own)
};

// A model by file name or built-in name ("demo" / "demo-splats": the splat bunny, "demo-mesh").
// Throws IoError / FormatError / InputError (empty model).
Model load_studio_model(const std::string& name, const ModelLoadOptions& options = {});

// A lighter stand-in for interaction (the studio draws it while a handle or the camera moves): every
// k-th splat, k = ceil(#splats / max_splats), each one's axes scaled by √k so that the surface stays
// covered; meshes unchanged. Returns a copy of the model when it has at most max_splats splats.
// Throws InputError for max_splats = 0.
Model preview_model(const Model& model, size_t max_splats);

// Framing (anamorph/model/framing.h) for a size × size image with the other options at their defaults.
FramingOptions framing_options(int size);

// Whether `path` names a project file (ends with .anamorph.json, or .json holding a project).
bool is_project_file(const std::filesystem::path& path);

// Inputs of a new layer whose mask has been rendered (on the UI thread). On a skinned character the
// request's clip, time and anchor say where the layer sits (build_layer records them in the layer).
struct LayerSeed {
  LayerRequest request;  // its name resolved ("layer N" when it was empty)
  Image mask;            // 1 channel, request.camera.width × request.camera.height
};

// The slow half of "new layer here" (any thread): silhouette, quality mesh, no handles yet
// (layer_from_mask), the request's clip, time (0 on the rest pose) and anchor recorded as the layer's
// pose and anchor. Throws InputError (empty mask, bad options).
ProjectLayer build_layer(const LayerSeed& seed);

// The slow half of "add handle" (any thread): a copy of `rig` with a handle at `point` (px; inserted
// as a mesh vertex), re-meshed with every handle, weights re-solved, old transforms kept. The new
// handle starts where the current pose already carries its point — translation φ(p) − p, rotation the
// angle of Dφ(p)'s rotation part — so adding a handle to a posed rig does not pull that part back to
// rest. Throws InputError for a point outside the image or within 0.5 px of a handle.
Rig rig_with_handle(const Rig& rig, const Eigen::Vector2d& point, const BbwOptions& bbw = {});

// The slow half of "add bone / cage / cut" (any thread): a copy of `rig` with the shapes added
// (add_shapes: re-meshed, weights re-solved, old transforms kept; the new handles at rest). Throws
// InputError as add_shapes does.
Rig rig_with_shapes(const Rig& rig, const RigShapes& shapes, const BbwOptions& bbw = {});

struct Selection {
  std::optional<size_t> layer;
  std::optional<size_t> handle;  // in the selected layer
};

class Document {
 public:
  // A new project on a model (model_name as stored in the project: a built-in name or a path).
  Document(Model model, Project project, MaskRenderer render_mask = {});

  // Opens a project file (its model resolved beside it) or a model file / built-in name (a new,
  // untitled project). Throws as load_project / load_studio_model do.
  static Document open(const std::string& path_or_name, const ModelLoadOptions& options = {},
                       MaskRenderer render_mask = {});

  const Project& project() const { return project_; }
  const Model& model() const { return model_; }
  // The field of the project (equal to build_field(project()) at every point), kept in step.
  const DeformationField& field() const { return field_; }
  // A model with a skeleton (Model::character): the project's field on it (build_character_field of
  // project() at every point, rebuilt with the field), and the character with no layers (posed only).
  // Both null for a model without a character, which never takes the character paths.
  bool has_character() const { return !model_.character.empty(); }
  const CharacterField* character_field() const { return character_field_.get(); }
  const CharacterField* rest_character_field() const { return rest_character_field_.get(); }
  // The timeline (clip, time, playback, frame rate): view state like the selection, not undone, not
  // saved. It starts on the character's first clip at 0 s (the rest pose without clips or character).
  Timeline& timeline() { return timeline_; }
  const Timeline& timeline() const { return timeline_; }
  CharacterTime now() const { return timeline_time(timeline_); }  // where the timeline is
  // The clip the timeline plays ("" on the rest pose).
  std::string clip_name() const;
  // Bumped whenever the field changes (for the views to know when to re-deform).
  uint64_t field_revision() const { return field_revision_; }
  // Bumped whenever the model itself changes (its up axis: the views upload it again).
  uint64_t model_revision() const { return model_revision_; }

  const std::filesystem::path& path() const { return path_; }  // "" while untitled
  bool dirty() const;
  // Saves (atomically) to `path` (or the current path when empty); clears the dirty flag. Throws
  // InputError when untitled and no path is given, IoError when writing fails. The model path is
  // stored relative to the new location.
  void save(const std::filesystem::path& path = {});

  void set_mask_renderer(MaskRenderer render_mask) { render_mask_ = std::move(render_mask); }

  // Commands. execute applies and pushes (clearing redo); with `merge` a command that continues the
  // previous one (same handle, same slider) folds into it. Exceptions from apply leave everything as
  // it was, and so does a state the field refuses (VDG on a character whose layers differ in pose or
  // anchor: InputError, the command reverted).
  void execute(std::unique_ptr<Command> command, bool merge = false);
  bool can_undo() const { return undo_pos_ > 0; }
  bool can_redo() const { return undo_pos_ < history_.size(); }
  void undo();
  void redo();
  std::string undo_label() const;  // "" when nothing to undo
  std::string redo_label() const;
  size_t history_size() const { return history_.size(); }

  // Renders the mask for a new layer at request.view of the model as deformed by the current layers
  // (UI thread: the mask renderer may use GL). Throws InputError without a mask renderer.
  LayerSeed seed_layer(const LayerRequest& request) const;
  // On a character seed_layer renders the character posed at the request's clip and time (and deformed
  // there by the layers before), as `anamorph edit --add-layer --clip --time` does; InputError for an
  // unknown clip or anchor joint (listing those there are) and for a pose or anchor without a skeleton.
  // Synchronous "new layer here": seed_layer + build_layer + AddLayer; returns the new layer's index.
  size_t new_layer(const LayerRequest& request);
  // Synchronous "add handle": rig_with_handle + AddHandle; returns the new handle's index.
  size_t add_handle(size_t layer, const Eigen::Vector2d& point);
  // Synchronous "add bone / cage / cut": rig_with_shapes + AddHandle (one undoable step).
  void add_shapes(size_t layer, const RigShapes& shapes);
  // Restricts layer `layer` to a region of its view (a lasso polygon, a mask or a picked part; an empty
  // request lifts the restriction): re-renders the mask it was rigged on (the model as deformed by the
  // layers below it), rebuilds its rig cut to the region with the same handles and transforms, and
  // executes it as one undoable step ("set region" / "clear region"). Throws InputError (bad region,
  // a handle outside it, no mask renderer); the project is then unchanged.
  // With `depth`, the layer takes these depth settings too (the mask is rendered with them), in the
  // same undoable step (a GrabCut pick: the part's depth span becomes the depth range).
  void set_region(size_t layer, const RegionRequest& region,
                  const std::optional<LayerDepth>& depth = std::nullopt);
  // "Mirror handle": a partner for point handle `handle` of layer `layer` across the image line through
  // line[0] and line[1] (layer px): a new handle at the handle's rest position reflected, with the
  // reflected transform (translation reflected, rotation negated), one undoable step; from then on a
  // drag of either moves the other mirrored (mirror_partner). The pair lives with the document, not in
  // the project file (there the two are plain handles). Returns the partner's index. Throws InputError
  // (no such point handle, a reflected point outside the image or on a handle, a degenerate line).
  size_t mirror_handle(size_t layer, size_t handle, const std::array<Eigen::Vector2d, 2>& line);
  // The mirror partner of a handle (made by mirror_handle; still each other's reflection), if any.
  std::optional<MirrorPartner> mirror_partner(size_t layer, size_t handle) const;
  // The in-view mirror line of "auto": the model's symmetry plane projected into layer `layer`'s image
  // (model_mirror_line). Throws InputError as that does.
  std::array<Eigen::Vector2d, 2> auto_mirror_line(size_t layer) const;
  // "Mirror layer": adds mirror_layer(layer, plane) on top (one undoable step); returns its index.
  size_t add_mirror_layer(size_t layer, const MirrorPlane& plane);
  // "Turn toward the camera" (docs/design.md §29): a turn layer, added on top as one undoable step, of
  // the part of layer `layer`'s view inside its region (the pick or the lasso set on it) and coverage,
  // measured from that layer's view and camera; request's view and camera are replaced by the layer's.
  // Returns the new layer's index. Throws InputError (no such layer, no region, bad values, a part
  // with no point of the model); the project is then unchanged.
  size_t new_turn_layer(size_t layer, TurnRequest request);
  // "Frame region": orbit parameters (options' size, field of view and bulk rule; the target the box's
  // centre unless options.target) that fit what layer `layer` acts on — the model as the layers below
  // it deform it at the layer's view, the splat centres and mesh vertices that project inside the
  // layer's silhouette and region and lie in its depth range — framed by the bulk rule
  // (anamorph/model/framing.h), so a few stray splats do not count. Throws InputError for no such layer
  // or when nothing lies inside.
  OrbitParams frame_layer_region(size_t layer, const FramingOptions& options) const;
  // The layer panel's anchor: sets layer `layer`'s anchor joint ("" = the root) as one undoable step
  // ("set anchor"). InputError for no such layer, no skeleton, or no joint of that name (listing them).
  void set_anchor(size_t layer, const std::string& joint);
  // Every layer's B_k (or VDG weight) as the panes see it at v: the plain field's weights without a
  // character, else the character field's at the timeline's time (each layer as its anchor sees v).
  std::vector<double> weights(const FieldView& v) const;
  // Where the camera of v stands as layer `layer` sees it, an orbit view about the layer's own target:
  // on a character the view carried from the anchor joint's frame now into its frame at the layer's
  // authoring pose (CharacterField::layer_view); without one v's own direction about that target.
  // InputError for no such layer.
  OrbitView layer_sees(size_t layer, const FieldView& v) const;
  // The model as the panes draw it from v at the timeline's time: deform_scene (the character posed
  // and deformed; a still model, no rig) or deform_model without a character.
  Model scene(const FieldView& v) const;
  // The index of the handle whose rest position is within 0.5 px of `point` after add.
  static size_t handle_at(const Rig& rig, const Eigen::Vector2d& point);

  // The shot the Shot panel edits: a camera path (no keys at first), changed only through commands
  // (make_set_shot), so undo/redo cover it. It lives with the document, not in the project file (the
  // Shot panel saves it as a path file).
  const CameraPath& shot() const { return shot_; }
  uint64_t shot_revision() const { return shot_revision_; }  // bumped whenever the shot changes

  Selection& selection() { return selection_; }
  const Selection& selection() const { return selection_; }

  // The model deformed at view v into `out` (reused), what Bake writes. Same as deform_model(field(), v,
  // model(), out); on a character its bind-space meshes corrected as seen from v with the character at
  // the timeline's time, skeleton, weights and clips kept (deform_character_bind: `anamorph bake`
  // without --time), so the baked file still plays its clips.
  void deformed(const FieldView& v, Model& out) const;

 private:
  Change apply(Command& command);  // on the project, or on the shot for a shot command
  Change revert(Command& command);
  void sync(const Change& change);
  void rebuild_field();
  void rebuild_character();  // character_field_ from field_ and the layers' bindings
  void clamp_selection();

  Model model_;
  Project project_;
  std::filesystem::path path_;
  MaskRenderer render_mask_;
  DeformationField field_;
  // One per project layer, shared with field_ and never changed once handed to it (a re-pose hands
  // it a re-posed copy).
  std::vector<std::shared_ptr<const RigWarp>> warps_;
  std::unique_ptr<CharacterField> character_field_, rest_character_field_;  // null without a character
  Timeline timeline_;
  uint64_t rest_revision_ = 0;  // model_revision_ that rest_character_field_ was made at
  uint64_t field_revision_ = 0;
  UpAxis model_up_ = UpAxis::kPlusY;  // the up axis model_ was turned from (follows project_.up)
  uint64_t model_revision_ = 0;
  CameraPath shot_;
  uint64_t shot_revision_ = 0;
  std::vector<std::unique_ptr<Command>> history_;
  size_t undo_pos_ = 0;                  // commands [0, undo_pos_) are applied
  std::optional<size_t> saved_pos_ = 0;  // undo_pos_ at the last save; nullopt: unreachable
  Selection selection_;
  struct MirrorPair {
    size_t layer = 0, a = 0, b = 0;
    Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // a point of the line
    Eigen::Matrix2d reflect = Eigen::Matrix2d::Identity();
  };
  std::vector<MirrorPair> mirror_pairs_;
};

}  // namespace anamorph::studio
