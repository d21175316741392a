// Project commands: `anamorph new` starts a project, `anamorph edit` adds / removes / switches layers,
// `anamorph bake` writes the model as deformed for one view.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>

#include "anamorph/core/error.h"
#include "anamorph/field/vdg_identity_views.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/project/layer_part.h"
#include "anamorph/project/mirror.h"
#include "anamorph/render/surface_pick.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/part_select.h"
#include "anamorph/rig/preview.h"
#include "character_view.h"
#include "cli_util.h"
#include "commands.h"
#include "turn_cli.h"

namespace anamorph::cli {

namespace {

void run_new(const std::string& model, const std::string& out, const std::string& up) {
  Project p = new_project(model, out);
  p.up = parse_up_axis(up);
  // Load once so that a broken model is reported now, not at the first edit.
  const Model m = load_model_arg(resolve_model_path(p, out));
  if (m.empty()) throw InputError("model '" + model + "' is empty");
  save_project(out, p);
  std::printf("wrote %s (model %s, %zu splats, %zu meshes, up axis %s)\n", out.c_str(), p.model_path.c_str(),
              m.splats.size(), m.meshes.size(), up_axis_name(p.up).c_str());
}

struct EditArgs {
  std::string project;
  bool add = false;
  std::string view, handles, width = "15,15", depth_range, name, size = "400x400", preview;
  CameraArgs camera;
  double min_angle = 32.5, max_area = 20.0, depth_falloff = 0.05;
  bool geodesic = false;
  std::vector<int> remove, enable, disable;
  bool list = false;
  std::string blend, auto_identity;
  std::vector<std::string> add_identity;
  bool clear_identity = false;
  std::string region, pick;  // the new layer's region: a polygon / mask file, or a picked part
  std::string
      select;  // how a pick or a lasso becomes the region ("": grabcut for a pick, the polygon itself)
  double select_depth = 0.0;  // the selection's depth threshold, world units (0: automatic)
  double min_opacity = kDefaultMinOpacity, min_speck_area = SilhouetteOptions{}.min_component_area_px;
  TimeArgs time;               // the new layer's pose on a skinned character
  std::string anchor;          // the new layer's anchor joint
  std::optional<int> mirror;   // --mirror-layer N (1-based)
  std::string plane = "auto";  // --plane auto | x | y | z | "nx,ny,nz,d"
  TurnArgs turn;               // --add-turn-layer and its options
};

// The plane of --plane: through the model's centre normal to an axis, given, or fitted (printed).
MirrorPlane mirror_plane_arg(const std::string& text, const Model& model) {
  SymmetryFit fit;
  double tilt = 0;
  MirrorPlane plane;
  try {
    plane = parse_mirror_plane(text, model, &fit, &tilt);
  } catch (const InputError& e) {
    throw InputError(std::string("--plane: ") + e.what());
  }
  if (text == "auto") {
    std::printf(
        "mirror plane (auto): normal %.6f,%.6f,%.6f d %.6f, residual %.6g (%.4g%% of the model's size)\n",
        fit.plane.normal.x(), fit.plane.normal.y(), fit.plane.normal.z(), fit.plane.d, fit.residual,
        100.0 * fit.relative);
    // A mirrored layer keeps the orbit camera's up: the nearest vertical or horizontal plane.
    std::printf("mirror plane used: normal %.6f,%.6f,%.6f d %.6f (the nearest %s plane, %.3g degrees off)\n",
                plane.normal.x(), plane.normal.y(), plane.normal.z(), plane.d,
                plane.normal.y() == 0 ? "vertical" : "horizontal", tilt);
  }
  return plane;
}

size_t layer_index(const Project& p, int one_based, const char* option) {
  if (one_based < 1 || static_cast<size_t>(one_based) > p.layers.size())
    throw InputError(std::string(option) + ": no layer " + std::to_string(one_based) + " (the project has " +
                     std::to_string(p.layers.size()) + ")");
  return static_cast<size_t>(one_based - 1);
}

void list_layers(const Project& p) {
  std::printf("model: %s (up axis %s)\nblend: %s\n", p.model_path.c_str(), up_axis_name(p.up).c_str(),
              p.blend == BlendMode::kVdg ? "vdg" : "composition");
  if (p.blend == BlendMode::kVdg || !p.vdg.is_default()) {
    std::vector<OrbitView> keys;
    std::vector<ViewBasis> bases;
    for (const auto& l : p.layers)
      if (l.enabled) keys.push_back(l.rig.view), bases.push_back(l.basis);
    const size_t automatic = p.vdg.auto_identity_views ? vdg_auto_identity_views(keys, bases).size() : 0;
    std::printf("vdg identity views: automatic %s (%zu), set %zu", p.vdg.auto_identity_views ? "on" : "off",
                automatic, p.vdg.identity_views_deg.size());
    for (const auto& v : p.vdg.identity_views_deg) std::printf(" %g,%g", v[0], v[1]);
    std::printf("\n");
  }
  std::printf("layers: %zu\n", p.layers.size());
  for (size_t i = 0; i < p.layers.size(); ++i) {
    const auto& l = p.layers[i];
    std::string pose;
    if (!l.clip.empty()) pose += "  clip " + l.clip + " at " + std::to_string(l.time) + " s";
    if (!l.anchor.empty()) pose += "  anchor " + l.anchor;
    // A turn layer has no rig of its own to count: it is told by its turn (docs/turn.md).
    char what[160];
    if (l.turn)
      std::snprintf(what, sizeof what, "turn about %.4g,%.4g,%.4g  gains %g,%g", l.turn->pivot.x(),
                    l.turn->pivot.y(), l.turn->pivot.z(), l.turn->gain_azimuth, l.turn->gain_elevation);
    else
      std::snprintf(what, sizeof what, "%zu handles  %ld vertices", l.rig.handles.size(),
                    static_cast<long>(l.rig.mesh.vertices.rows()));
    std::printf("  %zu. %-16s %s view %.1f,%.1f  width %.1f,%.1f  %s%s%s\n", i + 1, l.name.c_str(),
                l.enabled ? "on " : "off", rad_to_deg(l.rig.view.azimuth), rad_to_deg(l.rig.view.polar),
                l.basis.width_azimuth_deg, l.basis.width_polar_deg, what,
                l.depth.use_range ? "  depth range" : "", pose.c_str());
  }
}

// --select grabcut: the picked / lassoed part segmented on the layer's render and depth (on a skinned
// character, posed at the request's --clip/--time); it becomes the region, and its depth span the layer's
// depth range unless --depth-range is given.
void select_part_for(const ProjectSession& s, LayerRequest& req, const EditArgs& a, Gl& gl) {
  PartRenderers renderers;
  renderers.color = [&gl](const Model& m, const Camera& c) { return gl.renderer().render(m, c).rgba; };
  renderers.depth = [](const Model& m, const Camera& c) { return surface_depth_image(m, c); };
  renderers.mask = gl.mask_renderer();
  PartSelectOptions o;
  o.depth_threshold = a.select_depth;
  const PartSelection sel = select_layer_part(s.project, s.field, s.model, req, renderers, o);
  req.rig.region.part = sel.mask;
  const bool given = req.depth_range.has_value();
  if (!given) req.depth_range = sel.depth_range;
  std::printf(
      "selection (grabcut): %zu px, seen at depths %.4g..%.4g (seed %.4g, threshold %.4g); depth range "
      "%.4g,%.4g%s\n",
      sel.pixels, sel.visible_span[0], sel.visible_span[1], sel.seed_depth, sel.depth_threshold,
      (*req.depth_range)[0], (*req.depth_range)[1], given ? " (--depth-range)" : " (set with --depth-range)");
}

// The new layer's view, camera, basis, depth range, rig options and region from the options.
LayerRequest new_layer_request(const ProjectSession& s, const EditArgs& a) {
  const auto [w, h] = parse_size(a.size);
  LayerRequest req;
  req.name = a.name;
  req.view = parse_view(a.view);
  req.camera = camera_params(s.model, a.camera, w, h);  // the layer keeps this camera (and its target)
  const Eigen::Vector2d widths = parse_pair(a.width, "--width", "AZ_DEG,POLAR_DEG (e.g. 15,15)");
  req.basis.width_azimuth_deg = widths[0];
  req.basis.width_polar_deg = widths[1];
  req.basis.kind = a.geodesic ? BasisKind::kGeodesic : BasisKind::kSeparable;
  if (!a.depth_range.empty()) req.depth_range = parse_range(a.depth_range).cast<double>();
  req.depth_falloff = a.depth_falloff;
  req.rig.mesh.min_angle_deg = a.min_angle;
  req.rig.mesh.max_area_px2 = a.max_area;
  req.rig.region = region_arg(a.region, a.pick);
  req.min_opacity = a.min_opacity;
  req.rig.silhouette.min_component_area_px = a.min_speck_area;
  return req;
}

// --clip/--time/--anchor: where on a skinned character the new layer is authored (checked before any
// render).
void place_request(const ProjectSession& s, const EditArgs& a, LayerRequest& req) {
  const CharacterTime when = time_arg(s.model, a.time, s.project.model_path);
  if (!a.anchor.empty()) {
    if (s.model.character.empty())
      throw InputError("--anchor: model '" + s.project.model_path + "' has no skeleton");
    find_joint_or_throw(s.model.character, a.anchor, "--anchor");
  }
  if (!when.is_rest()) {
    req.clip = s.model.character.clips[static_cast<size_t>(when.clip)].name;
    req.time = when.time;
  }
  req.anchor = a.anchor;
}

// --add-turn-layer: the part picked or lassoed (GrabCut, as for --pick) or a mask image turns toward
// the camera.
ProjectLayer add_turn_layer(const ProjectSession& s, const EditArgs& a) {
  if (a.add) throw InputError("--add-layer and --add-turn-layer: give one of them");
  if (a.view.empty()) throw InputError("--add-turn-layer needs --view (the view the part is picked in)");
  if (!a.handles.empty()) throw InputError("--add-turn-layer takes no --handles (the part turns rigidly)");
  if (a.select == "connected")
    throw InputError("--add-turn-layer selects with grabcut (--select connected is not supported for it)");
  check_turn_args(a.turn);
  LayerRequest req = new_layer_request(s, a);
  place_request(s, a, req);
  RegionRequest& region = req.rig.region;
  if (region.pick || !region.polygon.empty()) {
    Gl gl;
    select_part_for(s, req, a, gl);
  } else if (!region.mask.empty()) {  // a mask image: its pixels above half are the part
    Image m(region.mask.width, region.mask.height, 1);
    for (size_t i = 0; i < m.data.size(); ++i) m.data[i] = region.mask.data[i * region.mask.channels];
    if (m.width != req.camera.width || m.height != req.camera.height)
      throw InputError(region.source + ": the mask is " + std::to_string(m.width) + "x" +
                       std::to_string(m.height) + ", the view " + std::to_string(req.camera.width) + "x" +
                       std::to_string(req.camera.height));
    region.part = m;
  }
  return author_turn_layer_cli(s, req, a.turn);
}

void run_edit(const EditArgs& a) {
  ProjectSession s = load_project_session(a.project);
  bool changed = false;
  if (a.turn.add) {
    ProjectLayer layer = add_turn_layer(s, a);
    s.project.layers.push_back(std::move(layer));
    s.field = build_field(s.project);  // a later --add-layer in the same call sees it
    changed = true;
  }
  if (!a.add && !a.turn.add && (a.time.given() || !a.anchor.empty()))
    throw InputError(
        "--clip, --time and --anchor place a new layer: they need --add-layer or --add-turn-layer");
  if (a.add) {
    if (a.view.empty() || a.handles.empty()) throw InputError("--add-layer needs --view and --handles");
    LayerRequest req = new_layer_request(s, a);
    place_request(s, a, req);
    const int w = req.camera.width, h = req.camera.height;
    // "mirror_line": "auto": the model's symmetry plane projected into the new layer's image.
    const HandleScript script = load_handle_script(a.handles, w, h, [&] {
      SymmetryFit fit;
      const auto line = model_mirror_line(s.model, make_orbit_camera(req.view, req.camera), &fit);
      std::printf(
          "mirror line (auto): the plane normal %.6f,%.6f,%.6f d %.6f (residual %.4g%% of the model's size) "
          "through (%.2f, %.2f) and (%.2f, %.2f) px\n",
          fit.plane.normal.x(), fit.plane.normal.y(), fit.plane.normal.z(), fit.plane.d, 100.0 * fit.relative,
          line[0].x(), line[0].y(), line[1].x(), line[1].y());
      return line;
    });
    Gl gl;
    RegionRequest& region = req.rig.region;
    const SelectMode mode = a.select.empty() ? (region.pick ? SelectMode::kGrabCut : SelectMode::kConnected)
                                             : parse_select_mode(a.select);
    if (mode == SelectMode::kGrabCut && (region.pick || !region.polygon.empty()))
      select_part_for(s, req, a, gl);
    ProjectLayer layer = author_layer(s.project, s.model, req, script, gl.mask_renderer());
    const auto folds = folded_triangles(layer.rig);
    if (!folds.empty())
      std::fprintf(
          stderr,
          "anamorph: warning: layer '%s': %zu rig triangles fold over (det <= 0); the edit tears there\n",
          layer.name.c_str(), folds.size());
    if (!a.preview.empty()) {
      // The rig over the render of the model as it looked when the layer was authored.
      const std::unique_ptr<CharacterField> character = session_character_field(s);
      const Model seen = deform_scene(s.field, character.get(), FieldView(req.view, req.camera),
                                      request_time(req, s.model.character), s.model);
      const Image base = gl.renderer().render(seen, make_orbit_camera(req.view, req.camera)).rgba;
      write_image(a.preview,
                  draw_rig_overlay(base, layer.rig, true,
                                   silhouette_report(layer.rig, req.rig.silhouette, req.min_opacity,
                                                     count_faint_splats(s.model, req.min_opacity))));
    }
    std::printf("%s\n", silhouette_report(layer.rig, req.rig.silhouette, req.min_opacity,
                                          count_faint_splats(s.model, req.min_opacity))
                            .c_str());
    std::printf("added layer %zu '%s': %ld vertices, %ld triangles, %zu handles\n",
                s.project.layers.size() + 1, layer.name.c_str(),
                static_cast<long>(layer.rig.mesh.vertices.rows()),
                static_cast<long>(layer.rig.mesh.triangles.rows()), layer.rig.handles.size());
    s.project.layers.push_back(std::move(layer));
    changed = true;
  }
  if (a.mirror) {
    const size_t i = layer_index(s.project, *a.mirror, "--mirror-layer");
    const MirrorPlane plane = mirror_plane_arg(a.plane, s.model);
    ProjectLayer m = mirror_layer(s.project.layers[i], plane);
    std::printf("added layer %zu '%s': layer %d mirrored through %.6f,%.6f,%.6f,%.6f (view %.1f,%.1f)\n",
                s.project.layers.size() + 1, m.name.c_str(), *a.mirror, plane.normal.x(), plane.normal.y(),
                plane.normal.z(), plane.d, rad_to_deg(m.rig.view.azimuth), rad_to_deg(m.rig.view.polar));
    s.project.layers.push_back(std::move(m));
    changed = true;
  }
  if (!a.blend.empty()) {
    s.project.blend = a.blend == "vdg" ? BlendMode::kVdg : BlendMode::kComposition;
    changed = true;
  }
  if (!a.auto_identity.empty()) {
    s.project.vdg.auto_identity_views = a.auto_identity == "on";
    changed = true;
  }
  if (a.clear_identity) {
    s.project.vdg.identity_views_deg.clear();
    changed = true;
  }
  for (const auto& text : a.add_identity) {
    parse_view(text, "--add-identity-view");  // validates; the degrees are kept as written
    s.project.vdg.identity_views_deg.push_back(
        parse_pair(text, "--add-identity-view", "AZIMUTH,POLAR in degrees"));
    changed = true;
  }
  for (int i : a.enable)
    s.project.layers[layer_index(s.project, i, "--enable")].enabled = true, changed = true;
  for (int i : a.disable)
    s.project.layers[layer_index(s.project, i, "--disable")].enabled = false, changed = true;
  std::vector<size_t> remove;
  for (int i : a.remove) remove.push_back(layer_index(s.project, i, "--remove-layer"));
  std::sort(remove.rbegin(), remove.rend());
  remove.erase(std::unique(remove.begin(), remove.end()), remove.end());
  for (size_t i : remove)
    s.project.layers.erase(s.project.layers.begin() + static_cast<long>(i)), changed = true;
  if (changed) save_project(a.project, s.project);
  if (a.list || !changed) list_layers(s.project);
}

struct BakeArgs {
  std::string project, view, out;
  CameraArgs camera;
  TimeArgs time;
};

void run_bake(const BakeArgs& a) {
  const ProjectSession s = load_project_session(a.project);
  const OrbitView v = parse_view(a.view);
  // The camera the model is deformed for: each layer weighs its direction about the layer's target.
  const OrbitParams camera = camera_params(s.model, a.camera, 400, 400);
  const CharacterTime now = time_arg(s.model, a.time, s.project.model_path);
  const std::unique_ptr<CharacterField> character = session_character_field(s);
  // A character with --clip/--time: the still mesh posed then; without: the corrected bind-pose mesh with
  // its skeleton and clips (the edit as seen from this view, in every pose the clips play).
  Model deformed = character && a.time.given()
                       ? deform_character_model(*character, FieldView(v, camera), now, s.model)
                   : character ? deform_character_bind(*character, FieldView(v, camera), now, s.model)
                               : deform_model(s.field, FieldView(v, camera), s.model);
  from_y_up(deformed, s.project.up);  // back to the file's own frame
  save_model_arg(a.out, deformed);
  std::printf("wrote %s: the model as deformed for view %s\n", a.out.c_str(), a.view.c_str());
}

}  // namespace

void add_project_commands(CLI::App& app) {
  {
    struct Args {
      std::string model, out, up = "+y";
    };
    auto a = std::make_shared<Args>();
    auto* cmd = app.add_subcommand("new", "Start a project on a model");
    cmd->add_option("MODEL", a->model, "Model file, or demo / demo-mesh")->required();
    cmd->add_option("-o,--output", a->out, "Project file to write (NAME.anamorph.json)")->required();
    cmd->add_option("--up", a->up,
                    "The model file's up axis: +y, -y (scenes trained from COLMAP poses), +z (Z-up exports); "
                    "turned to Y-up for editing and back on bake")
        ->capture_default_str();
    cmd->callback([a] { run_new(a->model, a->out, a->up); });
  }
  {
    auto a = std::make_shared<EditArgs>();
    auto* cmd = app.add_subcommand("edit", "Add, remove, enable or disable layers of a project");
    cmd->add_option("PROJECT", a->project, "Project file")->required();
    cmd->add_flag("--add-layer", a->add, "Add a layer authored at --view from --handles");
    add_turn_options(*cmd, a->turn);
    cmd->add_option("--view", a->view, "AZIMUTH,POLAR of the new layer, degrees");
    cmd->add_option("--handles", a->handles,
                    "Handle script (JSON, see docs/formats.md) in pixels of the layer's view");
    cmd->add_option("--width", a->width, "How far from its view the layer acts: AZ_DEG,POLAR_DEG")
        ->capture_default_str();
    cmd->add_flag("--geodesic", a->geodesic, "Use the geodesic basis (angle to the view; width = AZ_DEG)");
    cmd->add_option("--depth-range", a->depth_range,
                    "Only act on camera depths NEAR,FAR of the layer's view");
    cmd->add_option("--depth-falloff", a->depth_falloff, "Soft edge of the depth range, world units")
        ->capture_default_str();
    cmd->add_option("--name", a->name, "Layer name");
    cmd->add_option("--size", a->size, "Rig image size WxH, px")->capture_default_str();
    add_camera_options(*cmd, a->camera, "new layer's camera");
    cmd->add_option("--min-angle", a->min_angle, "Rig mesh minimum angle, degrees")->capture_default_str();
    cmd->add_option("--max-area", a->max_area, "Rig mesh maximum triangle area, px^2")->capture_default_str();
    cmd->add_option("--preview", a->preview, "Write the new layer's rig over its render to this PNG");
    cmd->add_option(
        "--region", a->region,
        "Restrict the new layer to a region of its view: a polygon file (.json, {\"polygon\": [[x, y], ...]} "
        "in the layer's pixels) or a mask image of the layer's size; outside it nothing moves");
    cmd->add_option(
        "--pick", a->pick,
        "Restrict the new layer to the part under pixel X,Y (after the depth range): see --select");
    cmd->add_option("--select", a->select,
                    "How --pick and a --region polygon select: grabcut (the part the render's colours and "
                    "depths tell apart; sets the depth range to its span unless --depth-range is given) or "
                    "connected (the connected silhouette under the pick / all inside the polygon); default: "
                    "grabcut for --pick, connected for a polygon")
        ->check(CLI::IsMember({"grabcut", "connected"}));
    cmd->add_option("--select-depth", a->select_depth,
                    "--select grabcut: pixels whose depth differs from the pick's by more than this (world "
                    "units) are probable background; 0: a tenth of the view's depth spread")
        ->capture_default_str();
    cmd->add_option("--min-opacity", a->min_opacity,
                    "Splats fainter than this do not make the silhouette (floaters)")
        ->capture_default_str();
    cmd->add_option("--min-speck-area", a->min_speck_area,
                    "Silhouette parts smaller than this many px are dropped (specks)")
        ->capture_default_str();
    add_time_options(*cmd, a->time, "the new layer is authored at (its rig is made on the posed render)");
    cmd->add_option(
        "--anchor", a->anchor,
        "Skinned characters: the joint whose frame the new layer's view (and a turn layer's drive "
        "angles) is measured in (default: the skeleton's root)");
    cmd->add_option("--mirror-layer", a->mirror,
                    "Add the mirror image of layer N (1-based) through --plane: its view, camera, region "
                    "and warp reflected");
    cmd->add_option("--plane", a->plane,
                    "Mirror plane of --mirror-layer: auto (the model's best reflection plane), x, y, z "
                    "(through the model's centre, normal to that axis) or NX,NY,NZ,D (n.x = d)")
        ->capture_default_str();
    cmd->add_option("--remove-layer", a->remove, "Remove layer N (1-based; repeatable)");
    cmd->add_option("--enable", a->enable, "Enable layer N");
    cmd->add_option("--disable", a->disable, "Disable layer N");
    cmd->add_flag("--list", a->list, "List the layers");
    cmd->add_option("--blend", a->blend,
                    "Set the project's blend mode: composition (the paper) or vdg (Rademacher 1999)")
        ->check(CLI::IsMember({"composition", "vdg"}));
    cmd->add_option("--auto-identity-views", a->auto_identity,
                    "VDG mode: identity views on a ring 2.5 basis widths around each key view (default on)")
        ->check(CLI::IsMember({"on", "off"}));
    cmd->add_option(
        "--add-identity-view", a->add_identity,
        "VDG mode: add an identity key view AZIMUTH,POLAR in degrees, where no edit acts (repeatable)");
    cmd->add_flag("--clear-identity-views", a->clear_identity,
                  "VDG mode: remove the identity views added before (first)");
    cmd->callback([a] { run_edit(*a); });
  }
  {
    auto a = std::make_shared<BakeArgs>();
    auto* cmd = app.add_subcommand("bake",
                                   "Write the model as deformed for one view "
                                   "(.ply/.splat/.spz/.sog/meta.json or .obj/.ply/.off/.gltf/.glb)");
    cmd->add_option("PROJECT", a->project, "Project file")->required();
    cmd->add_option("--view", a->view, "AZIMUTH,POLAR, degrees")->required();
    add_camera_options(*cmd, a->camera, "camera the model is deformed for");
    add_time_options(*cmd, a->time, "to pose and bake (default: the bind-pose mesh keeps its skeleton)");
    cmd->add_option("-o,--output", a->out, "Output model file")->required();
    cmd->callback([a] { run_bake(*a); });
  }
}

}  // namespace anamorph::cli
