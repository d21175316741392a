// `anamorph turntable PROJECT -o OUT.mp4|.gif|DIR/`: a camera orbit around the deformed model.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "anamorph/core/error.h"
#include "commands.h"
#include "turntable.h"

namespace anamorph::cli {

void add_turntable_command(CLI::App& app) {
  struct Args {
    std::string project, out, bake_glb, size = "400x400", blend, field = "auto";
    CameraArgs camera;
    TurntableOptions options;
    TimeArgs time;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "turntable", "Render an orbit around the deformed model to .mp4, .gif or a folder of PNGs");
  cmd->add_option("PROJECT", a->project, "Project file")->required();
  cmd->add_option("-o,--output", a->out, "OUT.mp4, OUT.gif or DIR/ (numbered PNGs)");
  cmd->add_option("--bake-glb", a->bake_glb,
                  "Also (or only) write the orbit as an animated glTF: the camera and the mesh as deformed "
                  "for each frame, one morph target per frame (docs/gltf.md)");
  cmd->add_option("--frames", a->options.frames, "Number of frames over 360 degrees")->capture_default_str();
  cmd->add_option("--polar", a->options.polar_deg, "Camera elevation, degrees")->capture_default_str();
  cmd->add_option("--start", a->options.start_azimuth_deg, "Azimuth of the first frame, degrees")
      ->capture_default_str();
  cmd->add_flag("--side-by-side", a->options.side_by_side, "Show the undeformed model on the left");
  cmd->add_option("--size", a->size, "Frame size WxH, px (per model)")->capture_default_str();
  add_camera_options(*cmd, a->camera);
  cmd->add_option("--fps", a->options.fps, "Frames per second of the video")->capture_default_str();
  add_field_options(*cmd, a->blend, a->field);
  add_time_options(*cmd, a->time, "played from (frame i at TIME + i / fps, looping)");
  cmd->callback([a] {
    if (a->out.empty() && a->bake_glb.empty())
      throw InputError("turntable needs -o OUT and/or --bake-glb OUT.glb");
    std::tie(a->options.width, a->options.height) = parse_size(a->size);
    a->options.field = parse_field_path(a->field);
    ProjectSession s = load_project_session(a->project);
    const OrbitParams framed =
        camera_params(s.model, a->camera, a->options.width, a->options.height);  // validates
    a->options.fov_deg = a->camera.fov;
    a->options.start_time = time_arg(s.model, a->time, s.project.model_path);
    a->options.target = framed.target;
    a->options.radius = framed.radius;
    if (!a->blend.empty()) {
      FieldOptions fo = s.field.options();
      fo.mode = a->blend == "vdg" ? BlendMode::kVdg : BlendMode::kComposition;
      s.field.set_options(fo);
    }
    if (!a->bake_glb.empty()) {
      write_turntable_glb(s, a->bake_glb, a->options);
      std::printf("wrote %s (%d frames)\n", a->bake_glb.c_str(), a->options.frames);
    }
    if (!a->out.empty()) {
      Gl gl;
      write_turntable(gl, s, a->out, a->options);
      std::printf("wrote %s (%d frames)\n", a->out.c_str(), a->options.frames);
    }
  });
}

}  // namespace anamorph::cli
