// Undoable edits of a Project (command pattern), the building blocks of the studio's undo/redo.
// Every command keeps what it needs to restore the project exactly (compare project_to_json before
// and after an undo), and says which part of the project it touched so that the document can update
// only that part of its deformation field.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/anim/camera_path.h"
#include "anamorph/model/up_axis.h"
#include "anamorph/project/project.h"

namespace anamorph::studio {

// What an apply/revert changed, so the document refreshes only what it must.
struct Change {
  enum Kind {
    kPose,        // handle transforms of `layer` (same mesh): re-pose its warp
    kParams,      // name / enabled / basis / depth of `layer`: same warp, new field record
    kLayer,       // the rig of `layer` (mesh, handles, weights): new warp
    kStructure,   // layers inserted, removed or reordered: rebuild everything
    kModelFrame,  // the model's up axis: turn the model, rebuild everything
    kShot,        // the document's shot (its camera path): the field is untouched
  };
  Kind kind = kStructure;
  size_t layer = 0;
};

class Command {
 public:
  virtual ~Command() = default;
  // Apply (first time and redo) and revert (undo). Throw InputError when the project does not fit
  // (e.g. a layer index out of range); the project is then unchanged.
  virtual Change apply(Project& project) = 0;
  virtual Change revert(Project& project) = 0;
  virtual std::string label() const = 0;  // for the Edit menu: "Undo move handle"
  // Continuous edits (a drag, a slider) merge into one undo step: returns true when `next` (already
  // applied) was folded into this command, which then reverts to this command's original state.
  virtual bool merge(const Command& next) { return false; }
  // A command on the document's shot (the Shot panel's camera path) instead of the project says so
  // here; the document then calls apply_shot / revert_shot with its shot (apply / revert, which such a
  // command implements as doing nothing, are not called).
  virtual bool edits_shot() const { return false; }
  virtual void apply_shot(CameraPath& shot) {}
  virtual void revert_shot(CameraPath& shot) {}
};

// Inserts `layer` at `index` (index = layer count appends).
std::unique_ptr<Command> make_add_layer(size_t index, ProjectLayer layer);
std::unique_ptr<Command> make_remove_layer(size_t index);
// Moves layer `from` so that it ends up at position `to` (stacking order = composition order).
std::unique_ptr<Command> make_move_layer(size_t from, size_t to);
std::unique_ptr<Command> make_duplicate_layer(size_t index);  // the copy goes right after it
std::unique_ptr<Command> make_rename_layer(size_t index, std::string name);
std::unique_ptr<Command> make_set_layer_enabled(size_t index, bool enabled);
// Widths in degrees (validated on apply: InputError for w ≤ 0); consecutive calls on the same layer merge.
std::unique_ptr<Command> make_set_basis(size_t index, ViewBasis basis);
// Depth settings (validated on apply); consecutive calls on the same layer merge.
std::unique_ptr<Command> make_set_depth(size_t index, LayerDepth depth);
// Sets the layer's anchor joint on a skinned character ("" = the skeleton's root; docs/design.md §23). The
// name is not checked here (the project knows no skeleton): Document::set_anchor checks it first.
std::unique_ptr<Command> make_set_anchor(size_t index, std::string anchor);
// Replaces the layer's rig by `after` (the rig with the new handle, re-meshed and re-solved: see
// rig_with_handle in document.h); undo restores the rig as it was before.
std::unique_ptr<Command> make_add_handle(size_t index, Rig after, std::string label = "add handle");
// Sets handle `handle`'s transform (absolute: translation px, rotation radians); consecutive moves
// of the same handle merge (one drag = one undo step). With `mirror`, handle mirror->handle takes the
// mirror image of the move (translation mirror->reflect · t, rotation −r) in the same step.
struct MirrorPartner {
  size_t handle = 0;
  Eigen::Matrix2d reflect = Eigen::Matrix2d::Identity();  // the mirror line's linear reflection
};
std::unique_ptr<Command> make_move_handle(size_t index, size_t handle, Eigen::Vector2d translation,
                                          double rotation,
                                          std::optional<MirrorPartner> mirror = std::nullopt);
// Replaces layer `index` as a whole by `after` (its rig and depth settings together, e.g. a picked
// region with the part's depth range); undo restores it.
std::unique_ptr<Command> make_replace_layer(size_t index, ProjectLayer after, std::string label);
// Replaces all layers (e.g. by those of a recovered autosave).
std::unique_ptr<Command> make_replace_layers(std::vector<ProjectLayer> layers);
// Removes a handle and re-solves the weights of the others (the mesh keeps its vertex).
std::unique_ptr<Command> make_remove_handle(size_t index, size_t handle);
// Sets the up axis of the project's model file (the document turns the model). Only before the first
// layer: layers are authored on the model as it stands, so with layers apply throws InputError.
std::unique_ptr<Command> make_set_up_axis(UpAxis up);
// Replaces the document's shot by `after` (a key added, moved or deleted, a path loaded, the
// interpolation changed: see anamorph/studio/shot_edit.h); undo restores the shot as it was. With
// `mergeable`, consecutive calls with the same label merge (dragging a key's time is one undo step).
std::unique_ptr<Command> make_set_shot(CameraPath after, std::string label, bool mergeable = false);

}  // namespace anamorph::studio
