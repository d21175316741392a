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
#include "anamorph/model/demo_edits.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/preview.h"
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

}  // namespace

void add_demo_command(CLI::App& app) {
  struct Args {
    std::string out = "anamorph-demo";
    int frames = 48;
    size_t splats = 200000;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("demo", "Run the whole pipeline on the bundled demo bunny");
  cmd->add_option("-o,--output", a->out, "Folder for the results")->capture_default_str();
  cmd->add_option("--frames", a->frames, "Turntable frames")->capture_default_str();
  cmd->add_option("--splats", a->splats, "Number of Gaussians of the demo model")->capture_default_str();
  cmd->callback([a] { run_demo(a->out, a->frames, a->splats); });
}

}  // namespace anamorph::cli
