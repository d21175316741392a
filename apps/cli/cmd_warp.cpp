// `anamorph warp RIG.json --handles SCRIPT.json -o RIG.json [--preview OUT.png]`: places and moves a
// rig's handles from a handle script (anamorph/rig/handle_script.h), re-solving the weights when
// handles are added. The preview re-renders the model recorded in the rig file (see `anamorph rig`)
// from the rig's view, warps the render by the rig's map φ and draws the deformed mesh over it.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/model/up_axis.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/preview.h"
#include "anamorph/rig/rig_io.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

namespace {
struct WarpArgs {
  std::string rig, handles, out, preview, model, up = "+y";
};

void run_warp(const WarpArgs& a) {
  const UpAxis up = parse_up_axis(a.up);  // checked before anything is written
  std::string model_ref;
  Rig rig = load_rig(a.rig, &model_ref);
  const HandleScript script = load_handle_script(a.handles, rig.camera.width, rig.camera.height);
  const ScriptResult r = apply_handle_script(rig, script);
  const auto folds = folded_triangles(rig);
  if (!folds.empty())
    std::fprintf(stderr, "anamorph: warning: %zu rig triangles fold over (det <= 0)\n", folds.size());
  const std::string model_arg = a.model.empty() ? model_ref : a.model;
  save_rig(a.out, rig, model_arg);
  if (!a.preview.empty()) {
    if (model_arg.empty())
      throw InputError("--preview: " + a.rig + " records no model; pass it with --model");
    Model model = load_model_arg(model_arg);
    to_y_up(model, up);  // as `rig --up` turned it
    Gl gl;
    const Image render = gl.renderer().render(model, make_orbit_camera(rig.view, rig.camera)).rgba;
    write_image(a.preview, draw_rig_overlay(warp_image(render, rig), rig, true));
  }
  std::printf("wrote %s: %zu handles (%zu updated, %zu added), %ld vertices, %zu folded triangles\n",
              a.out.c_str(), rig.handles.size(), r.updated.size(), r.added.size(),
              static_cast<long>(rig.mesh.vertices.rows()), folds.size());
}
}  // namespace

void add_warp_command(CLI::App& app) {
  auto a = std::make_shared<WarpArgs>();
  auto* cmd = app.add_subcommand("warp", "Place and move a rig's handles from a handle script");
  cmd->add_option("RIG", a->rig, "Rig file (.json, from `anamorph rig`)")->required();
  cmd->add_option(
         "--handles", a->handles,
         "Handle script: {\"handles\": [{\"at\": [x, y], \"translate\": [dx, dy], \"rotate_deg\": 0}]}")
      ->required();
  cmd->add_option("-o,--output", a->out, "Rig file to write (may be RIG itself)")->required();
  cmd->add_option("--preview", a->preview, "Also write the warped render with the deformed mesh (.png)");
  cmd->add_option("--model", a->model,
                  "Model to re-render for the preview (default: the one the rig records)");
  cmd->add_option("--up", a->up,
                  "The model file's up axis for the preview, as given to `anamorph rig`: +y, -y, +z")
      ->capture_default_str();
  cmd->callback([a] { run_warp(*a); });
}

}  // namespace anamorph::cli
