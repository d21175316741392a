// Undoable project edits: each command keeps the state it replaces.
#include "anamorph/studio/commands.h"

#include <cmath>
#include <functional>
#include <utility>

#include "anamorph/core/error.h"
#include "anamorph/field/lift.h"
#include "anamorph/field/view_basis.h"

namespace anamorph::studio {

namespace {

ProjectLayer& layer_at(Project& p, size_t i, const char* what) {
  if (i >= p.layers.size())
    throw InputError(std::string(what) + ": no layer " + std::to_string(i) + " (the project has " +
                     std::to_string(p.layers.size()) + ")");
  return p.layers[i];
}

class AddLayer final : public Command {
 public:
  AddLayer(size_t index, ProjectLayer layer) : index_(index), layer_(std::move(layer)) {}
  Change apply(Project& p) override {
    if (index_ > p.layers.size())
      throw InputError("add layer: position " + std::to_string(index_) + " is past the end (" +
                       std::to_string(p.layers.size()) + " layers)");
    p.layers.insert(p.layers.begin() + static_cast<long>(index_), layer_);
    return {Change::kStructure, index_};
  }
  Change revert(Project& p) override {
    layer_at(p, index_, "undo add layer");
    p.layers.erase(p.layers.begin() + static_cast<long>(index_));
    return {Change::kStructure, index_};
  }
  std::string label() const override { return "add layer '" + layer_.name + "'"; }

 protected:
  size_t index_;
  ProjectLayer layer_;
};

class RemoveLayer final : public Command {
 public:
  explicit RemoveLayer(size_t index) : index_(index) {}
  Change apply(Project& p) override {
    removed_ = layer_at(p, index_, "remove layer");
    p.layers.erase(p.layers.begin() + static_cast<long>(index_));
    return {Change::kStructure, index_};
  }
  Change revert(Project& p) override {
    p.layers.insert(p.layers.begin() + static_cast<long>(index_), removed_);
    return {Change::kStructure, index_};
  }
  std::string label() const override { return "remove layer '" + removed_.name + "'"; }

 private:
  size_t index_;
  ProjectLayer removed_;
};

void move_layer(Project& p, size_t from, size_t to, const char* what) {
  layer_at(p, from, what);
  layer_at(p, to, what);
  ProjectLayer l = std::move(p.layers[from]);
  p.layers.erase(p.layers.begin() + static_cast<long>(from));
  p.layers.insert(p.layers.begin() + static_cast<long>(to), std::move(l));
}

class MoveLayer final : public Command {
 public:
  MoveLayer(size_t from, size_t to) : from_(from), to_(to) {}
  Change apply(Project& p) override {
    move_layer(p, from_, to_, "move layer");
    return {Change::kStructure, to_};
  }
  Change revert(Project& p) override {
    move_layer(p, to_, from_, "undo move layer");
    return {Change::kStructure, from_};
  }
  std::string label() const override { return "move layer"; }

 private:
  size_t from_, to_;
};

class DuplicateLayer final : public Command {
 public:
  explicit DuplicateLayer(size_t index) : index_(index) {}
  Change apply(Project& p) override {
    ProjectLayer copy = layer_at(p, index_, "duplicate layer");
    copy.name += " copy";
    p.layers.insert(p.layers.begin() + static_cast<long>(index_ + 1), std::move(copy));
    return {Change::kStructure, index_ + 1};
  }
  Change revert(Project& p) override {
    layer_at(p, index_ + 1, "undo duplicate layer");
    p.layers.erase(p.layers.begin() + static_cast<long>(index_ + 1));
    return {Change::kStructure, index_};
  }
  std::string label() const override { return "duplicate layer"; }

 private:
  size_t index_;
};

// A command that swaps one value of a layer (name, enabled, basis, depth, a handle's transform).
template <typename T, typename Access>
class SetValue : public Command {
 public:
  SetValue(size_t index, T value, Change::Kind kind, std::string label, Access access, bool mergeable)
      : index_(index),
        value_(std::move(value)),
        kind_(kind),
        label_(std::move(label)),
        access_(access),
        mergeable_(mergeable) {}
  Change apply(Project& p) override {
    T& slot = access_(layer_at(p, index_, label_.c_str()));
    validate(value_);
    old_ = slot;
    slot = value_;
    return {kind_, index_};
  }
  Change revert(Project& p) override {
    access_(layer_at(p, index_, label_.c_str())) = old_;
    return {kind_, index_};
  }
  std::string label() const override { return label_; }
  bool merge(const Command& next) override {
    const auto* n = dynamic_cast<const SetValue*>(&next);
    if (!mergeable_ || !n || n->index_ != index_ || n->label_ != label_ || !same_target(*n)) return false;
    value_ = n->value_;
    return true;
  }

 protected:
  virtual void validate(const T&) const {}
  virtual bool same_target(const SetValue&) const { return true; }
  size_t index_;
  T value_, old_{};
  Change::Kind kind_;
  std::string label_;
  Access access_;
  bool mergeable_;
};

struct NameAccess {
  std::string& operator()(ProjectLayer& l) const { return l.name; }
};
struct EnabledAccess {
  bool& operator()(ProjectLayer& l) const { return l.enabled; }
};
struct BasisAccess {
  ViewBasis& operator()(ProjectLayer& l) const { return l.basis; }
};
struct DepthAccess {
  LayerDepth& operator()(ProjectLayer& l) const { return l.depth; }
};
struct AnchorAccess {
  std::string& operator()(ProjectLayer& l) const { return l.anchor; }
};

class SetBasis final : public SetValue<ViewBasis, BasisAccess> {
 public:
  using SetValue::SetValue;
  void validate(const ViewBasis& b) const override { validate_basis(b); }
};
class SetDepth final : public SetValue<LayerDepth, DepthAccess> {
 public:
  using SetValue::SetValue;
  void validate(const LayerDepth& d) const override { validate_depth(d); }
};

struct HandlePose {
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  double rotation = 0;
};

class MoveHandle final : public Command {
 public:
  MoveHandle(size_t index, size_t handle, HandlePose pose, std::optional<MirrorPartner> mirror)
      : index_(index), handle_(handle), pose_(pose), mirror_(mirror) {}
  Change apply(Project& p) override {
    RigHandle& h = handle_at(p, handle_);
    if (!pose_.translation.allFinite() || !std::isfinite(pose_.rotation))
      throw InputError("move handle: the transform is not finite");
    RigHandle* partner = mirror_ ? &handle_at(p, mirror_->handle) : nullptr;
    old_ = {h.translation, h.rotation};
    h.translation = pose_.translation;
    h.rotation = pose_.rotation;
    if (partner) {
      old_partner_ = {partner->translation, partner->rotation};
      partner->translation = mirror_->reflect * pose_.translation;
      partner->rotation = -pose_.rotation;
    }
    return {Change::kPose, index_};
  }
  Change revert(Project& p) override {
    RigHandle& h = handle_at(p, handle_);
    h.translation = old_.translation;
    h.rotation = old_.rotation;
    if (mirror_) {
      RigHandle& partner = handle_at(p, mirror_->handle);
      partner.translation = old_partner_.translation;
      partner.rotation = old_partner_.rotation;
    }
    return {Change::kPose, index_};
  }
  std::string label() const override { return "move handle"; }
  bool merge(const Command& next) override {
    const auto* n = dynamic_cast<const MoveHandle*>(&next);
    if (!n || n->index_ != index_ || n->handle_ != handle_ || n->mirror_.has_value() != mirror_.has_value() ||
        (mirror_ && (n->mirror_->handle != mirror_->handle || n->mirror_->reflect != mirror_->reflect)))
      return false;
    pose_ = n->pose_;
    return true;
  }

 private:
  RigHandle& handle_at(Project& p, size_t handle) {
    Rig& rig = layer_at(p, index_, "move handle").rig;
    if (handle >= rig.handles.size())
      throw InputError("move handle: layer " + std::to_string(index_) + " has no handle " +
                       std::to_string(handle));
    return rig.handles[handle];
  }
  size_t index_, handle_;
  HandlePose pose_, old_, old_partner_;
  std::optional<MirrorPartner> mirror_;
};

class ReplaceLayer final : public Command {
 public:
  ReplaceLayer(size_t index, ProjectLayer after, std::string label)
      : index_(index), after_(std::move(after)), label_(std::move(label)) {}
  Change apply(Project& p) override {
    ProjectLayer& l = layer_at(p, index_, label_.c_str());
    validate_depth(after_.depth);
    before_ = l;
    l = after_;
    return {Change::kLayer, index_};
  }
  Change revert(Project& p) override {
    layer_at(p, index_, label_.c_str()) = before_;
    return {Change::kLayer, index_};
  }
  std::string label() const override { return label_; }

 private:
  size_t index_;
  ProjectLayer after_, before_;
  std::string label_;
};

class ReplaceRig final : public Command {
 public:
  ReplaceRig(size_t index, std::optional<Rig> after, std::optional<size_t> remove_handle, std::string label)
      : index_(index), after_(std::move(after)), remove_(remove_handle), label_(std::move(label)) {}
  Change apply(Project& p) override {
    Rig& rig = layer_at(p, index_, label_.c_str()).rig;
    if (!after_) {  // remove a handle: computed once, on the first apply
      if (!remove_ || *remove_ >= rig.handles.size())
        throw InputError("remove handle: layer " + std::to_string(index_) + " has no handle " +
                         std::to_string(remove_.value_or(0)));
      Rig next = rig;
      remove_rig_handle(next, *remove_);  // a bone's handle takes its bone, a cage corner its cage
      solve_weights(next);
      after_ = std::move(next);
    }
    before_ = rig;
    rig = *after_;
    return {Change::kLayer, index_};
  }
  Change revert(Project& p) override {
    layer_at(p, index_, label_.c_str()).rig = before_;
    return {Change::kLayer, index_};
  }
  std::string label() const override { return label_; }

 private:
  size_t index_;
  std::optional<Rig> after_;
  std::optional<size_t> remove_;
  std::string label_;
  Rig before_;
};

// Sets one whole field of the project (the layers, the up axis), keeping the value it replaces; `check`
// may refuse the change (it throws) before anything is touched.
template <class T>
class SetProjectField final : public Command {
 public:
  SetProjectField(T Project::*field, T value, Change::Kind kind, std::string label,
                  std::function<void(const Project&, const T&)> check = {})
      : field_(field),
        value_(std::move(value)),
        kind_(kind),
        label_(std::move(label)),
        check_(std::move(check)) {}
  Change apply(Project& p) override {
    if (check_) check_(p, value_);
    before_ = p.*field_;
    p.*field_ = value_;
    return {kind_, 0};
  }
  Change revert(Project& p) override {
    p.*field_ = before_;
    return {kind_, 0};
  }
  std::string label() const override { return label_; }

 private:
  T Project::*field_;
  T value_, before_{};
  Change::Kind kind_;
  std::string label_;
  std::function<void(const Project&, const T&)> check_;
};

class SetShot final : public Command {
 public:
  SetShot(CameraPath after, std::string label, bool mergeable)
      : after_(std::move(after)), label_(std::move(label)), mergeable_(mergeable) {}
  Change apply(Project&) override { return {Change::kShot, 0}; }
  Change revert(Project&) override { return {Change::kShot, 0}; }
  bool edits_shot() const override { return true; }
  void apply_shot(CameraPath& shot) override {
    before_ = shot;
    shot = after_;
  }
  void revert_shot(CameraPath& shot) override { shot = before_; }
  std::string label() const override { return label_; }
  bool merge(const Command& next) override {
    const auto* n = dynamic_cast<const SetShot*>(&next);
    if (!mergeable_ || !n || !n->mergeable_ || n->label_ != label_) return false;
    after_ = n->after_;  // before_ stays this command's
    return true;
  }

 private:
  CameraPath before_, after_;
  std::string label_;
  bool mergeable_;
};

}  // namespace

std::unique_ptr<Command> make_replace_layers(std::vector<ProjectLayer> layers) {
  return std::make_unique<SetProjectField<std::vector<ProjectLayer>>>(&Project::layers, std::move(layers),
                                                                      Change::kStructure, "replace layers");
}

std::unique_ptr<Command> make_add_layer(size_t index, ProjectLayer layer) {
  return std::make_unique<AddLayer>(index, std::move(layer));
}
std::unique_ptr<Command> make_remove_layer(size_t index) { return std::make_unique<RemoveLayer>(index); }
std::unique_ptr<Command> make_move_layer(size_t from, size_t to) {
  return std::make_unique<MoveLayer>(from, to);
}
std::unique_ptr<Command> make_duplicate_layer(size_t index) {
  return std::make_unique<DuplicateLayer>(index);
}
std::unique_ptr<Command> make_rename_layer(size_t index, std::string name) {
  return std::make_unique<SetValue<std::string, NameAccess>>(index, std::move(name), Change::kParams,
                                                             "rename layer", NameAccess{}, false);
}
std::unique_ptr<Command> make_set_layer_enabled(size_t index, bool enabled) {
  return std::make_unique<SetValue<bool, EnabledAccess>>(
      index, enabled, Change::kParams, enabled ? "enable layer" : "disable layer", EnabledAccess{}, false);
}
std::unique_ptr<Command> make_set_basis(size_t index, ViewBasis basis) {
  return std::make_unique<SetBasis>(index, basis, Change::kParams, "set widths", BasisAccess{}, true);
}
std::unique_ptr<Command> make_set_depth(size_t index, LayerDepth depth) {
  return std::make_unique<SetDepth>(index, depth, Change::kParams, "set depth range", DepthAccess{}, true);
}
std::unique_ptr<Command> make_set_anchor(size_t index, std::string anchor) {
  return std::make_unique<SetValue<std::string, AnchorAccess>>(index, std::move(anchor), Change::kParams,
                                                               "set anchor", AnchorAccess{}, false);
}
std::unique_ptr<Command> make_add_handle(size_t index, Rig after, std::string label) {
  return std::make_unique<ReplaceRig>(index, std::move(after), std::nullopt, std::move(label));
}
std::unique_ptr<Command> make_move_handle(size_t index, size_t handle, Eigen::Vector2d translation,
                                          double rotation, std::optional<MirrorPartner> mirror) {
  return std::make_unique<MoveHandle>(index, handle, HandlePose{translation, rotation}, mirror);
}
std::unique_ptr<Command> make_replace_layer(size_t index, ProjectLayer after, std::string label) {
  return std::make_unique<ReplaceLayer>(index, std::move(after), std::move(label));
}
std::unique_ptr<Command> make_remove_handle(size_t index, size_t handle) {
  return std::make_unique<ReplaceRig>(index, std::nullopt, handle, "remove handle");
}

std::unique_ptr<Command> make_set_up_axis(UpAxis up) {
  return std::make_unique<SetProjectField<UpAxis>>(
      &Project::up, up, Change::kModelFrame, "set up axis " + up_axis_name(up),
      [](const Project& p, const UpAxis& to) {
        if (!p.layers.empty())
          throw InputError(
              "the up axis can only change before the first layer (layers are authored on the model "
              "as it stands): remove the layers first, or start a new project with the right axis");
        if (p.up == to) throw InputError("the model's up axis is already " + up_axis_name(to));
      });
}

std::unique_ptr<Command> make_set_shot(CameraPath after, std::string label, bool mergeable) {
  return std::make_unique<SetShot>(std::move(after), std::move(label), mergeable);
}

}  // namespace anamorph::studio
