// `anamorph demo [-o DIR]`: the README's main job. Makes the demo bunny, authors three layers from
// bundled handle edits (huge ears seen from the front, a long nose seen from the side, a waving arm
// seen from three-quarters), and writes the project, the handle scripts, a contact sheet, a
// side-by-side turntable and a baked model.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/video_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/demo_edits.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/preview.h"
#include "character_view.h"
#include "commands.h"
#include "turntable.h"

namespace anamorph::cli {

namespace fs = std::filesystem;

namespace {

std::string script_json(const HandleScript& s) {
  std::string out = "{\"handles\": [\n";
  for (size_t i = 0; i < s.handles.size(); ++i) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "  {\"at\": [%.3f, %.3f], \"translate\": [%.3f, %.3f], \"rotate_deg\": %.3f}%s\n",
                  s.handles[i].at.x(), s.handles[i].at.y(), s.handles[i].translate.x(),
                  s.handles[i].translate.y(), s.handles[i].rotate_deg, i + 1 < s.handles.size() ? "," : "");
    out += line;
  }
  return out + "]}\n";
}

void run_demo(const std::string& dir, int frames, size_t splats) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError("cannot create folder '" + dir + "': " + ec.message());
  const fs::path d(dir);
  const fs::path project_path = d / "bun.anamorph.json";

  std::printf("demo: making the bunny (%zu splats, SH degree 3)\n", splats);
  ProjectSession s;
  s.path = project_path.string();
  s.project = new_project(builtin_model_name(splats), project_path);  // reopens exactly this bunny
  s.model = make_demo_model(true, {.splat_count = splats});
  Gl gl;
  const int size = 400;
  const OrbitParams cam_params = frame_model(s.model, {.fov_deg = 50.0, .width = size, .height = size});

  for (const DemoEdit& dl : demo_edits()) {
    LayerRequest req;
    req.name = dl.name;
    req.view = {wrap_angle(deg_to_rad(dl.azimuth_deg)), deg_to_rad(dl.polar_deg)};
    req.camera = cam_params;
    req.basis.width_azimuth_deg = dl.width_deg;
    req.basis.width_polar_deg = dl.width_deg;
    const Camera cam = make_orbit_camera(req.view, cam_params);
    HandleScript script;
    for (const auto& h : dl.handles) {
      const Eigen::Vector2d at = cam.project(demo_feature_point(h.feature).position.cast<double>());
      script.handles.push_back({.at = at, .translate = {h.dx, h.dy}, .rotate_deg = 0.0});
    }
    const std::string script_name = "edit" + std::to_string(s.project.layers.size() + 1) + ".handles.json";
    write_file_atomically(d / script_name, script_json(script));
    ProjectLayer layer = author_layer(s.project, s.model, req, script, gl.mask_renderer());
    // The rig over the model as it looked when this layer was authored.
    const Model seen = deform_model(s.field, FieldView(req.view, req.camera), s.model);
    write_image(d / ("edit" + std::to_string(s.project.layers.size() + 1) + ".rig.png"),
                draw_rig_overlay(gl.renderer().render(seen, cam).rgba, layer.rig, true));
    std::printf("demo: layer %zu '%s' at %.0f,%.0f: %ld rig vertices, %zu handles (%s)\n",
                s.project.layers.size() + 1, dl.name.c_str(), dl.azimuth_deg, dl.polar_deg,
                static_cast<long>(layer.rig.mesh.vertices.rows()), layer.rig.handles.size(),
                script_name.c_str());
    s.project.layers.push_back(std::move(layer));
    s.field = build_field(s.project);
  }
  save_project(project_path, s.project);

  std::vector<OrbitView> views;
  for (double az : {0.0, 45.0, 90.0, 180.0, -135.0, -90.0})
    views.push_back({wrap_angle(deg_to_rad(az)), deg_to_rad(10.0)});
  write_image(d / "contact_sheet.png", contact_sheet(gl, s, views, 300, 300, 50.0, true));
  write_turntable(gl, s, (d / "turntable.gif").string(),
                  {.frames = frames, .polar_deg = 10.0, .side_by_side = true, .width = 300, .height = 300});
  save_model(d / "bun_front_view.ply", deform_model(s.field, {0.0, deg_to_rad(10.0)}, s.model));
  std::printf(
      "demo: wrote %s: bun.anamorph.json, edit*.handles.json, edit*.rig.png, contact_sheet.png "
      "(top: original, bottom: deformed; views 0, 45, 90, 180, -135, -90), turntable.gif, "
      "bun_front_view.ply\n",
      dir.c_str());
}

// `demo --character`: the rigged bunny with its clip, an ears layer authored from the front in the rest
// pose and anchored to the head; frames of it turning, with and without the field, from a fixed camera.
void run_character_demo(const std::string& dir, int frames) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError("cannot create folder '" + dir + "': " + ec.message());
  const fs::path d(dir);
  const fs::path project_path = d / "character.anamorph.json";
  std::printf("demo: making the rigged bunny (demo-character)\n");
  ProjectSession s;
  s.path = project_path.string();
  s.project = new_project("demo-character", project_path);
  s.model = make_demo_character();
  const Clip& clip = s.model.character.clips.at(0);
  Gl gl;
  const int size = 400;
  const OrbitParams cam_params = frame_model(s.model, {.fov_deg = 50.0, .width = size, .height = size});
  const DemoEdit& ears = demo_edits().at(0);  // huge ears seen from the front
  LayerRequest req;
  req.name = "ears (head)";
  req.view = {wrap_angle(deg_to_rad(ears.azimuth_deg)), deg_to_rad(ears.polar_deg)};
  req.camera = cam_params;
  req.basis.width_azimuth_deg = ears.width_deg;
  req.basis.width_polar_deg = ears.width_deg;
  req.anchor = "head";
  const Camera cam = make_orbit_camera(req.view, cam_params);
  HandleScript script;
  for (const auto& h : ears.handles)  // the rest pose is the bind pose: the feature points hold
    script.handles.push_back({.at = cam.project(demo_feature_point(h.feature).position.cast<double>()),
                              .translate = {h.dx, h.dy},
                              .rotate_deg = 0.0});
  write_file_atomically(d / "character_ears.handles.json", script_json(script));
  s.project.layers.push_back(author_layer(s.project, s.model, req, script, gl.mask_renderer()));
  s.field = build_field(s.project);
  save_project(project_path, s.project);
  const std::unique_ptr<CharacterField> character = session_character_field(s);
  std::printf("demo: layer '%s' at %.0f,%.0f anchored to the head (%s)\n", req.name.c_str(), ears.azimuth_deg,
              ears.polar_deg, "character_ears.handles.json");

  // A fixed camera in front of the rest pose; the clip turns the bunny in front of it.
  const int strip = 8, tile = 200;
  const OrbitParams small = frame_model(s.model, {.fov_deg = 50.0, .width = tile, .height = tile});
  const OrbitView front{0.0, deg_to_rad(10.0)};
  const Camera strip_cam = make_orbit_camera(front, small);
  SceneRenderer scene(gl, s.model, &s.field, character.get());
  std::vector<Image> top, bottom;
  for (int i = 0; i < strip; ++i) {
    const CharacterTime t{.clip = 0, .time = clip.duration() * i / strip};
    top.push_back(scene.render_rest(strip_cam, t).rgba);
    bottom.push_back(scene.render(FieldView(front, strip_cam.eye()), strip_cam, t).rgba);
  }
  write_image(d / "character_strip.png", vconcat({hconcat(top), hconcat(bottom)}));
  const Camera gif_cam =
      make_orbit_camera(front, frame_model(s.model, {.fov_deg = 50.0, .width = 300, .height = 300}));
  const double fps = frames / std::max(clip.duration(), 1e-3);
  VideoWriter writer((d / "character.gif").string(), fps);
  Progress progress("character", static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) {
    const CharacterTime t{.clip = 0, .time = clip.duration() * i / frames};
    writer.add_frame(hconcat({scene.render_rest(gif_cam, t).rgba,
                              scene.render(FieldView(front, gif_cam.eye()), gif_cam, t).rgba}));
    progress.step(static_cast<size_t>(i) + 1);
  }
  progress.finish();
  writer.finish();
  std::printf(
      "demo: wrote %s: character.anamorph.json, character_ears.handles.json, character_strip.png (clip '%s' "
      "at %d times from the front; top: without the field, bottom: with it), character.gif (the same, "
      "side by side)\n",
      dir.c_str(), clip.name.c_str(), strip);
}

}  // namespace

void add_demo_command(CLI::App& app) {
  struct Args {
    std::string out = "anamorph-demo";
    int frames = 48;
    size_t splats = 200000;
    bool character = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("demo", "Run the whole pipeline on the bundled demo bunny");
  cmd->add_option("-o,--output", a->out, "Folder for the results")->capture_default_str();
  cmd->add_option("--frames", a->frames, "Turntable frames")->capture_default_str();
  cmd->add_option("--splats", a->splats, "Number of Gaussians of the demo model")->capture_default_str();
  cmd->add_flag("--character", a->character,
                "The rigged bunny instead: its clip with an ears layer anchored to the head, frames of it "
                "turning with and without the field (character_strip.png, character.gif)");
  cmd->callback([a] {
    if (a->character)
      run_character_demo(a->out, a->frames);
    else
      run_demo(a->out, a->frames, a->splats);
  });
}

}  // namespace anamorph::cli
