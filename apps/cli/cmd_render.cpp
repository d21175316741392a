// `anamorph render MODEL --view AZ,POLAR ... -o OUT.png [--mask MASK.png]`: headless rendering.
// Several --view options give a contact sheet: the views side by side in one image.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/render/renderer.h"
#include "anamorph/view/deformed_renderer.h"
#include "character_view.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

namespace {
struct RenderArgs {
  std::string model;
  std::vector<std::string> views;
  CameraArgs camera;
  std::string size = "800x800";
  std::string background = "1,1,1";
  std::string depth_range;
  std::string out, mask;
  std::string project;
  std::string blend;
  std::string up;
  std::string field = "auto";
  TimeArgs time;
};

// Places images side by side, left to right, wrapping after `columns`.
Image tile(const std::vector<Image>& images, int columns) {
  const int w = images[0].width, h = images[0].height, c = images[0].channels;
  const int cols = std::min<int>(columns, static_cast<int>(images.size()));
  const int rows = static_cast<int>((images.size() + cols - 1) / cols);
  Image sheet(w * cols, h * rows, c, 255);
  for (size_t i = 0; i < images.size(); ++i) {
    const int ox = static_cast<int>(i % cols) * w, oy = static_cast<int>(i / cols) * h;
    for (int y = 0; y < h; ++y)
      std::memcpy(sheet.pixel(ox, oy + y), images[i].pixel(0, y), static_cast<size_t>(w) * c);
  }
  return sheet;
}

void run_render(const RenderArgs& a) {
  if (a.views.empty()) throw InputError("--view: at least one view is needed");
  std::vector<OrbitView> views;
  for (const auto& v : a.views) views.push_back(parse_view(v));
  const auto [w, h] = parse_size(a.size);
  RenderOptions ro;
  ro.background = parse_color(a.background);
  if (!a.depth_range.empty()) ro.depth_range = parse_range(a.depth_range);
  std::optional<ProjectSession> session;
  Model loaded;
  if (a.project.empty()) {
    loaded = load_model_arg(a.model);
    if (!a.up.empty()) to_y_up(loaded, parse_up_axis(a.up));
  } else {
    session = load_project_session(a.project, a.model);
    if (!a.up.empty() && parse_up_axis(a.up) != session->project.up)
      throw InputError("--up " + a.up + " contradicts the project's up axis " +
                       up_axis_name(session->project.up) +
                       " (the project's layers were authored in that frame)");
  }
  const Model& model = session ? session->model : loaded;
  if (model.empty()) throw InputError("model '" + a.model + "' is empty");
  const OrbitParams params = camera_params(model, a.camera, w, h);
  if (session) {
    if (!a.blend.empty()) {
      FieldOptions fo = session->field.options();
      fo.mode = a.blend == "vdg" ? BlendMode::kVdg : BlendMode::kComposition;
      session->field.set_options(fo);
    }
  }

  const CharacterTime now = time_arg(model, a.time, a.model);  // checked before any GL
  std::unique_ptr<CharacterField> character;
  if (session) character = session_character_field(*session);
  Gl gl;
  std::vector<Image> colour, masks;
  Progress progress("render", views.size());
  // A skinned character: posed at --clip/--time, deformed by the project's field on it.
  std::unique_ptr<SceneRenderer> posed;
  if (!model.character.empty())
    posed = std::make_unique<SceneRenderer>(gl, model, session ? &session->field : nullptr, character.get(),
                                            session ? parse_field_path(a.field) : FieldPath::kAuto);
  // With a project: the model is uploaded once and deformed per view (DeformedRenderer).
  std::unique_ptr<DeformedRenderer> dr;
  if (session && !posed) dr = gl.deformed(model, parse_field_path(a.field));
  for (size_t i = 0; i < views.size(); ++i) {
    const Camera cam = make_orbit_camera(views[i], params);
    RenderResult r = posed ? posed->render(FieldView(views[i], cam.eye()), cam, now, ro)
                     : dr  ? dr->render(session->field, views[i], cam, ro)
                           : gl.renderer().render(model, cam, ro);
    colour.push_back(std::move(r.rgba));
    masks.push_back(std::move(r.mask));
    progress.step(i + 1);
  }
  progress.finish();
  const int columns = views.size() <= 4 ? static_cast<int>(views.size()) : 4;
  write_image(a.out, views.size() == 1 ? colour[0] : tile(colour, columns));
  if (!a.mask.empty()) write_image(a.mask, views.size() == 1 ? masks[0] : tile(masks, columns));
  std::printf("wrote %s (%zu view%s, %dx%d each)\n", a.out.c_str(), views.size(),
              views.size() == 1 ? "" : "s", w, h);
}
}  // namespace

void add_render_command(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  auto* cmd =
      app.add_subcommand("render", "Render a model from orbit views into a PNG (and its coverage mask)");
  cmd->add_option("MODEL", a->model, "Model file, or demo / demo-splats / demo-mesh")->required();
  cmd->add_option("--view", a->views,
                  "AZIMUTH,POLAR in degrees (polar = elevation); repeat for a contact sheet")
      ->required();
  add_camera_options(*cmd, a->camera);
  cmd->add_option("--size", a->size, "Image size WIDTHxHEIGHT, px")->capture_default_str();
  cmd->add_option("--background", a->background, "Background R,G,B (0..1 or 0..255)")->capture_default_str();
  cmd->add_option("--depth-range", a->depth_range, "Only draw camera depths NEAR,FAR (cutting planes)");
  cmd->add_option("-o,--output", a->out, "Output image (.png, .jpg)")->required();
  cmd->add_option("--mask", a->mask, "Also write the coverage mask (alpha) to this image");
  cmd->add_option("-p,--project", a->project, "Render the model as deformed by this project's layers");
  add_field_options(*cmd, a->blend, a->field, "With -p: ");
  cmd->add_option("--up", a->up,
                  "The model file's up axis: +y (default), -y (scenes from COLMAP poses), +z; "
                  "with -p the project's own");
  add_time_options(*cmd, a->time, "drawn");
  cmd->callback([a] { run_render(*a); });
}

}  // namespace anamorph::cli
