// `anamorph shot PROJECT --path PATH -o OUT.mp4|OUT.gif|DIR/ [--frames A:B] [--bake DIR/]`: the
// deformed model rendered (and baked) along a camera path, every frame with the field evaluated for
// that frame's camera (project/shot.h). See docs/shots.md.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "anamorph/anim/camera_path_io.h"
#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/shot_gltf.h"
#include "anamorph/io/video_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/shot.h"
#include "anamorph/view/deformed_renderer.h"
#include "character_view.h"
#include "cli_util.h"
#include "commands.h"
#include "turntable.h"

namespace anamorph::cli {

namespace {

namespace fs = std::filesystem;

struct ShotArgs {
  std::string project, path, out, frames, size, blend, field = "auto", up, bake, bake_format;
  std::string background = "1,1,1";
  std::optional<double> fps;
  bool side_by_side = false;
  TimeArgs time;
};

std::string bake_extension(const ShotArgs& a, const Model& model) {
  std::string f = a.bake_format;
  if (f.empty()) f = model.splats.empty() ? "obj" : "ply";
  const bool splats = !model.splats.empty();
  if (splats && f != "ply" && f != "spz" && f != "splat" && f != "sog")
    throw InputError("--bake-format " + f + ": a splat model bakes to ply, spz, splat or sog");
  if (!splats && f != "obj" && f != "ply" && f != "glb" && f != "gltf" && f != "off")
    throw InputError("--bake-format " + f + ": a mesh model bakes to obj, ply, glb, gltf or off");
  return "." + f;
}

void ensure_folder(const std::string& dir, const char* option) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw IoError(std::string(option) + ": cannot create folder '" + dir + "'");
}

void run_shot(const ShotArgs& a) {
  if (a.out.empty() && a.bake.empty())
    throw InputError("shot: give -o OUT (.mp4, .gif or DIR/) or --bake DIR/");
  ProjectSession s = load_project_session(a.project);
  if (!a.up.empty() && parse_up_axis(a.up) != s.project.up)
    throw InputError("--up " + a.up + " contradicts the project's up axis " + up_axis_name(s.project.up) +
                     " (the project's layers were authored in that frame)");
  if (s.model.empty()) throw InputError("the project's model is empty");
  if (!a.blend.empty()) {
    FieldOptions fo = s.field.options();
    fo.mode = a.blend == "vdg" ? BlendMode::kVdg : BlendMode::kComposition;
    s.field.set_options(fo);
  }
  if (!a.out.empty()) video_kind_for(a.out);  // a bad output name is refused before any work
  RenderOptions ro;
  ro.background = parse_color(a.background);  // and a bad colour
  ShotPathOptions po{.up = s.project.up, .fps = a.fps};
  if (!a.size.empty()) std::tie(po.width, po.height) = parse_size(a.size);
  const ShotSetup setup = read_shot_path(a.path, s.model, po);
  const CameraPath& path = setup.path;
  const int width = setup.width, height = setup.height;
  const int count = path.frame_count();
  const FrameRange range = parse_frame_range(a.frames, count);
  const std::vector<ShotFrame> frames = shot_frames(path, range, width, height, setup.framed.target);
  const int digits = shot_frame_digits(count);
  // A skinned character plays its clip in time with the path: frame i at TIME + i / fps (looping).
  const CharacterTime start = time_arg(s.model, a.time, s.project.model_path);
  const std::unique_ptr<CharacterField> character = session_character_field(s);
  auto time_of = [&](const ShotFrame& f) {
    return time_at_frame(s.model.character, start, f.number, path.fps);
  };

  if (!a.bake.empty()) {
    const std::string ext = bake_extension(a, s.model);
    ensure_folder(a.bake, "--bake");
    // A mesh model's shot also goes into one animated DIR/shot.glb (the camera and its animation, the
    // deformation as a per-frame vertex cache; io/shot_gltf.h), with the shot's own frame numbers.
    const bool glb = s.model.has_meshes() && frames.size() <= kMaxShotGlbFrames;
    if (s.model.has_meshes() && !glb)
      std::fprintf(stderr, "anamorph: note: shot.glb holds at most %zu frames; not written\n",
                   kMaxShotGlbFrames);
    const std::string drops = save_model_drops(fs::path(a.bake) / ("frame*" + ext), s.model);  // once
    if (!drops.empty()) std::fprintf(stderr, "anamorph: warning: %s\n", drops.c_str());
    std::unique_ptr<ShotGlbWriter> glb_writer;
    std::vector<TriMesh> base = s.model.meshes;  // a character's vertex cache: on its first frame's pose
    if (character)
      base = deform_character_model(*character, frames[0].view, time_of(frames[0]), s.model).meshes;
    if (glb)
      glb_writer = std::make_unique<ShotGlbWriter>(
          fs::path(a.bake) / "shot.glb", base,
          ShotGlbOptions{.fps = path.fps, .first_frame = static_cast<size_t>(range.first)});
    Progress progress("bake", frames.size());
    for (size_t i = 0; i < frames.size(); ++i) {
      Model deformed = deform_scene(s.field, character.get(), frames[i].view, time_of(frames[i]), s.model);
      if (glb_writer) glb_writer->add_frame(frames[i].camera, deformed.meshes);  // Y-up, as the cameras
      from_y_up(deformed, s.project.up);  // back to the file's own frame
      save_model(shot_frame_file(a.bake, "frame", frames[i].number, ext, digits), deformed);
      progress.step(i + 1);
    }
    progress.finish();
    if (glb_writer) glb_writer->finish();
    std::printf("baked %zu frames (%d:%d) to %s\n", frames.size(), range.first, range.last, a.bake.c_str());
  }
  if (a.out.empty()) return;

  const bool folder = video_kind_for(a.out) == VideoKind::kFolder;
  if (folder) ensure_folder(a.out, "-o");
  std::unique_ptr<VideoWriter> writer;
  if (!folder) writer = std::make_unique<VideoWriter>(a.out, path.fps);
  Gl gl;
  std::unique_ptr<SceneRenderer> scene;  // a skinned character, posed per frame
  if (character)
    scene =
        std::make_unique<SceneRenderer>(gl, s.model, &s.field, character.get(), parse_field_path(a.field));
  DeformedRenderer dr(gl.renderer());  // one upload, the field evaluated per frame
  if (!scene) {
    dr.set_field_path(parse_field_path(a.field));
    dr.set_model(s.model);
  }
  Progress progress("shot", frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const ShotFrame& f = frames[i];
    Image image = scene ? scene->render(f.view, f.camera, time_of(f), ro).rgba
                        : dr.render(s.field, f.view, f.camera, ro).rgba;
    if (a.side_by_side)
      image = hconcat(
          {scene ? scene->render_rest(f.camera, time_of(f), ro).rgba : dr.render_rest(f.camera, ro).rgba,
           image});
    if (folder)
      write_image(shot_frame_file(a.out, "frame", f.number, ".png", digits), image);
    else
      writer->add_frame(image);
    progress.step(i + 1);
  }
  progress.finish();
  if (writer) writer->finish();
  std::printf("wrote %s (frames %d:%d of %d, %dx%d, %g fps)\n", a.out.c_str(), range.first, range.last, count,
              width, height, path.fps);
}

}  // namespace

void add_shot_command(CLI::App& app) {
  auto a = std::make_shared<ShotArgs>();
  auto* cmd = app.add_subcommand("shot", "Render (and bake) the deformed model along a camera path");
  cmd->add_option("PROJECT", a->project, "Project file")->required();
  cmd->add_option("--path", a->path,
                  "Camera path: our keyframe file, nerfstudio camera_path.json, SuperSplat settings.json or "
                  "document.json, or a .gltf/.glb with an animated camera")
      ->required();
  cmd->add_option("-o,--output", a->out,
                  "OUT.mp4, OUT.gif or DIR/ (frame_NNNN.png, the shot's frame numbers)");
  cmd->add_option("--frames", a->frames, "Render only frames FIRST:LAST (inclusive, the shot's own numbers)");
  cmd->add_option("--size", a->size, "Frame size WxH, px (default: the path's render size, else 400x400)");
  cmd->add_option("--fps", a->fps,
                  "Frame rate: the path is sampled at it and the video plays at it "
                  "(default: the path's; glTF: 24)");
  cmd->add_flag("--side-by-side", a->side_by_side, "Show the undeformed model on the left");
  cmd->add_option("--background", a->background, "Background R,G,B (0..1 or 0..255)")->capture_default_str();
  add_field_options(*cmd, a->blend, a->field);
  cmd->add_option("--up", a->up, "The path's and model's up axis (default and only: the project's)");
  cmd->add_option("--bake", a->bake, "Also write the model as deformed for each frame to DIR/frame_NNNN.EXT");
  cmd->add_option("--bake-format", a->bake_format,
                  "Baked frames' format: ply (splats, default), spz, splat, sog; obj (meshes, default), ply, "
                  "glb, gltf, off");
  add_time_options(*cmd, a->time, "played from in time with the path (frame i at TIME + i / fps, looping)");
  cmd->callback([a] { run_shot(*a); });
}

}  // namespace anamorph::cli
