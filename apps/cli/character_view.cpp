// --clip / --time and drawing characters at a time (see character_view.h).
#include "character_view.h"

#include <CLI/CLI.hpp>
#include <cmath>

#include "anamorph/core/error.h"
#include "anamorph/field/field_gpu_data.h"
#include "anamorph/render/gpu_field.h"

namespace anamorph::cli {

void add_time_options(CLI::App& cmd, TimeArgs& args, const std::string& what) {
  cmd.add_option("--clip", args.clip,
                 "Skinned characters: the animation clip " + what +
                     " (default: the rest pose; with --time, "
                     "the first clip)");
  cmd.add_option("--time", args.time, "Skinned characters: the time in the clip, seconds, " + what);
}

CharacterTime time_arg(const Model& model, const TimeArgs& a, const std::string& model_name) {
  CharacterTime t;
  if (!a.given()) return t;
  const Character& c = model.character;
  const char* option = a.time ? "--time" : "--clip";
  if (c.empty())
    throw InputError(std::string(option) + ": model '" + model_name +
                     "' has no skeleton (only a skinned character has clips)");
  if (a.time && !std::isfinite(*a.time)) throw InputError("--time: not a finite number of seconds");
  if (a.clip.empty()) {
    if (c.clips.empty()) throw InputError("--time: model '" + model_name + "' has no animation clips");
    t.clip = 0;
  } else {
    t.clip = find_clip_or_throw(c, a.clip, "--clip");
  }
  t.time = a.time.value_or(0.0);
  return t;
}

CharacterTime time_at_frame(const Character& character, const CharacterTime& start, int frame, double fps) {
  if (start.is_rest()) return start;
  CharacterTime t = start;
  const double duration = character.clips[static_cast<size_t>(start.clip)].duration();
  t.time = start.time + frame / fps;
  if (duration > 0.0) {
    t.time = std::fmod(t.time, duration);
    if (t.time < 0.0) t.time += duration;
  } else {
    t.time = start.time;
  }
  return t;
}

std::unique_ptr<CharacterField> session_character_field(const ProjectSession& s) {
  if (s.model.character.empty()) return nullptr;
  return std::make_unique<CharacterField>(s.field, s.model.character,
                                          layer_bindings(s.project, s.model.character));
}

SceneRenderer::SceneRenderer(Gl& gl, const Model& model, const DeformationField* field,
                             const CharacterField* character_field, FieldPath path)
    : gl_(gl), model_(model), field_(field), character_field_(character_field), path_(path) {
  if (model.character.empty()) {
    deformed_ = gl.deformed(model, path);
    return;
  }
  rest_field_ =
      std::make_unique<CharacterField>(DeformationField{}, model.character, std::vector<LayerBinding>{});
  if (field && !character_field)
    throw InputError("a model with a character needs the field on its character");
}

SceneRenderer::~SceneRenderer() = default;

bool SceneRenderer::gpu_for(const CharacterField& field) const {
  if (path_ == FieldPath::kCpu) return false;
  if (path_ == FieldPath::kAuto)
    return !model_.has_splats() && !gl_.renderer().software_gl() && field_gpu_supported(field.field()) &&
           field.group_count() <= static_cast<size_t>(kGpuCharacterMaxGroups);
  if (model_.has_splats())
    throw InputError(
        "--field gpu: the GPU character pass deforms meshes only; this character has splats (use --field "
        "cpu)");
  return true;
}

RenderResult SceneRenderer::draw_character(const CharacterField& field, Deformers& d,
                                           std::unique_ptr<GpuCharacterDeformer>& gpu, const FieldView& v,
                                           const Camera& cam, const CharacterTime& now,
                                           const RenderOptions& options) {
  Renderer& r = gl_.renderer();
  const FieldView seen = v.eye ? v : FieldView(v.view, cam.eye());
  const bool on_gpu = gpu_for(field);
  if (model_.has_splats()) return r.render(deform_character_model(field, seen, now, model_), cam, options);
  const CharacterPose pose = pose_character(field.character(), now);
  if (on_gpu) {  // deformed and skinned in one GPU pass
    if (!gpu) gpu = std::make_unique<GpuCharacterDeformer>(field, model_.meshes);
    gpu->update(seen, pose, posed_);
  } else {
    if (d.empty())
      for (const TriMesh& m : model_.meshes) d.push_back(std::make_unique<CharacterMeshDeformer>(field, m));
    posed_.resize(model_.meshes.size());
    for (size_t i = 0; i < model_.meshes.size(); ++i) d[i]->update(seen, pose, posed_[i]);
  }
  if (!uploaded_) {
    r.upload_meshes(posed_);
    uploaded_ = true;
  } else {
    r.update_mesh_vertices(posed_);
  }
  r.draw(cam, options);
  return r.read_back();
}

RenderResult SceneRenderer::render(const FieldView& v, const Camera& cam, const CharacterTime& now,
                                   const RenderOptions& options) {
  if (deformed_)
    return field_ ? deformed_->render(*field_, v, cam, options) : deformed_->render_rest(cam, options);
  if (field_)
    return draw_character(*character_field_, field_meshes_, gpu_field_meshes_, v, cam, now, options);
  return draw_character(*rest_field_, rest_meshes_, gpu_rest_meshes_, v, cam, now, options);
}

RenderResult SceneRenderer::render_rest(const Camera& cam, const CharacterTime& now,
                                        const RenderOptions& options) {
  if (deformed_) return deformed_->render_rest(cam, options);
  return draw_character(*rest_field_, rest_meshes_, gpu_rest_meshes_, FieldView(OrbitView{}, cam.eye()), cam,
                        now, options);
}

}  // namespace anamorph::cli
