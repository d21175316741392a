// The time axis of skinned characters in the commands that show a model (render, edit, bake, turntable,
// shot): the --clip / --time options, and drawing a model at a time of its clip with the project's field
// on the moving character (anamorph/apply/character_field.h, docs/design.md §23). A model without a
// character takes the paths it always took (DeformedRenderer, deform_model), bit for bit.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/apply/character_field.h"
#include "anamorph/view/deformed_renderer.h"
#include "anamorph/view/gpu_character.h"
#include "cli_util.h"

namespace anamorph::cli {

struct TimeArgs {
  std::string clip;            // "" = the character's first clip when --time is given, else the rest pose
  std::optional<double> time;  // seconds
  bool given() const { return !clip.empty() || time.has_value(); }
};
// Registers --clip NAME and --time SECONDS on cmd; `what` ends the help texts ("the pose drawn", ...).
void add_time_options(CLI::App& cmd, TimeArgs& args, const std::string& what);

// The time the options name on `model`'s character: the rest pose when neither is given; --time alone
// takes the first clip. InputError for either on a model without a skeleton, an unknown clip (listing
// the clips), a character without clips, a non-finite time.
CharacterTime time_arg(const Model& model, const TimeArgs& args, const std::string& model_name);

// Frame i of an animation started at `start`: start.time + i / fps, looping over the clip's duration
// (a clip of duration 0, and the rest pose, stay where they are).
CharacterTime time_at_frame(const Character& character, const CharacterTime& start, int frame, double fps);

// The project's field on its model's character (after any --blend override of session.field); null for
// a model without a character.
std::unique_ptr<CharacterField> session_character_field(const ProjectSession& session);

// Draws a model frame after frame: a model without a character through a DeformedRenderer (one upload,
// the field per frame, as render -p always did); a character posed at each frame's time and deformed by
// the field on it (CharacterMeshDeformer per mesh, the vertices handed to the renderer per frame). With
// FieldPath::kGpu (or kAuto on a hardware GL with rig warps) a character's meshes are deformed and skinned
// on the GPU in one pass (GpuCharacterDeformer); kGpu on a character with splats is an InputError.
class SceneRenderer {
 public:
  // field null: the model undeformed (posed, for a character). The session (or model) and field must
  // outlive this object.
  SceneRenderer(Gl& gl, const Model& model, const DeformationField* field,
                const CharacterField* character_field, FieldPath path = FieldPath::kAuto);
  ~SceneRenderer();
  RenderResult render(const FieldView& v, const Camera& cam, const CharacterTime& now,
                      const RenderOptions& options = {});
  // The model without the field (posed at `now` for a character).
  RenderResult render_rest(const Camera& cam, const CharacterTime& now, const RenderOptions& options = {});

 private:
  using Deformers = std::vector<std::unique_ptr<CharacterMeshDeformer>>;  // one per mesh, made on first use
  RenderResult draw_character(const CharacterField& field, Deformers& deformers,
                              std::unique_ptr<GpuCharacterDeformer>& gpu, const FieldView& v,
                              const Camera& cam, const CharacterTime& now, const RenderOptions& options);
  bool gpu_for(const CharacterField& field) const;
  Gl& gl_;
  const Model& model_;
  const DeformationField* field_;
  const CharacterField* character_field_;
  std::unique_ptr<CharacterField> rest_field_;  // no layers: the character only posed
  std::unique_ptr<DeformedRenderer> deformed_;
  Deformers field_meshes_, rest_meshes_;
  std::unique_ptr<GpuCharacterDeformer> gpu_field_meshes_, gpu_rest_meshes_;  // made on first use
  FieldPath path_ = FieldPath::kAuto;
  std::vector<TriMesh> posed_;
  bool uploaded_ = false;
};

}  // namespace anamorph::cli
