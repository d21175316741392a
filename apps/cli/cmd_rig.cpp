// `anamorph rig MODEL --view AZ,POLAR -o RIG.json [--preview RIG.png]`: renders the model headless
// from an orbit view and builds a 2D rig (silhouette mesh, no handles yet) on its coverage mask.
// The rig file records the model (absolute path, or the built-in model's name) so that `anamorph warp`
// can re-render it for its preview.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/model/up_axis.h"
#include "anamorph/rig/preview.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_io.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

namespace {
struct RigArgs {
  std::string model, view, size = "400x400", depth_range, out, preview, up = "+y";
  CameraArgs camera;
  double min_angle = 32.5, max_area = 20.0;
  int threshold = 32, dilation = 3;
  std::string region, pick;  // restrict the rig to a region: a polygon / mask file, or a picked part
  double min_opacity = kDefaultMinOpacity, min_speck_area = SilhouetteOptions{}.min_component_area_px;
};

void run_rig(const RigArgs& a) {
  const OrbitView view = parse_view(a.view);
  const auto [w, h] = parse_size(a.size);
  Model model = load_model_arg(a.model);
  if (model.empty()) throw InputError("model '" + a.model + "' is empty");
  to_y_up(model, parse_up_axis(a.up));  // as `new --up` and `render --up` turn it
  const OrbitParams params = camera_params(model, a.camera, w, h);
  RenderOptions ro;
  if (!a.depth_range.empty()) ro.depth_range = parse_range(a.depth_range);
  if (!(a.min_opacity >= 0.0 && a.min_opacity <= 1.0))
    throw InputError("--min-opacity must be in [0, 1], got " + std::to_string(a.min_opacity));
  const size_t faint = a.min_opacity > 0 ? count_faint_splats(model, a.min_opacity) : 0;
  Gl gl;
  const Camera camera = make_orbit_camera(view, params);
  const RenderResult r = faint ? gl.renderer().render(without_faint_splats(model, a.min_opacity), camera, ro)
                               : gl.renderer().render(model, camera, ro);
  RigOptions opt;
  opt.region = region_arg(a.region, a.pick);
  opt.silhouette.min_component_area_px = a.min_speck_area;
  opt.mesh.min_angle_deg = a.min_angle;
  opt.mesh.max_area_px2 = a.max_area;
  opt.silhouette.threshold = a.threshold;
  opt.silhouette.dilation_px = a.dilation;
  const Rig rig = build_rig(r.mask, view, params, {}, opt);
  const std::string model_ref =
      is_builtin_model(a.model) ? a.model : std::filesystem::absolute(a.model).lexically_normal().string();
  save_rig(a.out, rig, model_ref);
  const std::string report = silhouette_report(rig, opt.silhouette, a.min_opacity, faint);
  if (!a.preview.empty())
    write_image(a.preview, draw_rig_overlay(faint ? gl.renderer().render(model, camera, ro).rgba : r.rgba,
                                            rig, false, report));
  std::printf("wrote %s: %ld vertices, %ld triangles, %zu outlines (%dx%d, view %.1f,%.1f deg)\n",
              a.out.c_str(), static_cast<long>(rig.mesh.vertices.rows()),
              static_cast<long>(rig.mesh.triangles.rows()), rig.silhouette.outlines.size(), w, h,
              rad_to_deg(view.azimuth), rad_to_deg(view.polar));
  std::printf("%s\n", report.c_str());
}
}  // namespace

void add_rig_command(CLI::App& app) {
  auto a = std::make_shared<RigArgs>();
  auto* cmd = app.add_subcommand("rig", "Render a model from a view and build a 2D rig on its silhouette");
  cmd->add_option("MODEL", a->model, "Model file, or demo / demo-splats / demo-mesh")->required();
  cmd->add_option("--view", a->view, "AZIMUTH,POLAR in degrees (polar = elevation)")->required();
  cmd->add_option("--size", a->size, "Image size WIDTHxHEIGHT, px")->capture_default_str();
  add_camera_options(*cmd, a->camera);
  cmd->add_option("--up", a->up,
                  "The model file's up axis: +y, -y (scenes from COLMAP poses), +z; pass the same to warp")
      ->capture_default_str();
  cmd->add_option("--min-angle", a->min_angle, "Smallest triangle angle, degrees (at most 34)")
      ->capture_default_str();
  cmd->add_option("--max-area", a->max_area, "Largest triangle area, px²")->capture_default_str();
  cmd->add_option("--threshold", a->threshold, "Coverage above this (0..254) is the model")
      ->capture_default_str();
  cmd->add_option("--dilation", a->dilation, "Grow the silhouette by this many px")->capture_default_str();
  cmd->add_option("--depth-range", a->depth_range, "Only camera depths NEAR,FAR make the silhouette");
  cmd->add_option("-o,--output", a->out, "Rig file to write (.json)")->required();
  cmd->add_option("--preview", a->preview, "Also write the mesh drawn over the render (.png)");
  cmd->add_option(
      "--region", a->region,
      "Restrict the rig to a region of the view: a polygon file (.json, {\"polygon\": [[x, y], ...]} in "
      "px) or a mask image of the view's size");
  cmd->add_option("--pick", a->pick, "Restrict the rig to the part of the silhouette under pixel X,Y");
  cmd->add_option("--min-opacity", a->min_opacity,
                  "Splats fainter than this do not make the silhouette (floaters)")
      ->capture_default_str();
  cmd->add_option("--min-speck-area", a->min_speck_area,
                  "Silhouette parts smaller than this many px are dropped")
      ->capture_default_str();
  cmd->callback([a] { run_rig(*a); });
}

}  // namespace anamorph::cli
