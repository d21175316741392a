// `anamorph edit --add-turn-layer` (see turn_cli.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/project/layer_part.h"
#include "anamorph/project/mirror.h"
#include "anamorph/project/turn.h"
#include "anamorph/render/surface_pick.h"
#include "turn_cli.h"

namespace anamorph::cli {

void add_turn_options(CLI::App& cmd, TurnArgs& a) {
  cmd.add_flag(
      "--add-turn-layer", a.add,
      "Add a turn layer: the part under --pick X,Y (or in --region) of --view turns toward the camera "
      "(docs/turn.md)");
  cmd.add_option("--pivot", a.pivot,
                 "Turn layer: the point it turns about, X,Y,Z, or auto (the point of the part's box nearest "
                 "the model's centre: the base of a part that sticks out)")
      ->capture_default_str();
  cmd.add_option("--axis", a.axis,
                 "Turn layer: turn about this fixed axis X,Y,Z by the azimuth and elevation angles added "
                 "(default: yaw about +Y and pitch about the view's right axis)");
  cmd.add_option("--gain-az", a.gain_az, "Turn layer: degrees turned per degree of camera azimuth")
      ->capture_default_str();
  cmd.add_option("--gain-el", a.gain_el, "Turn layer: degrees turned per degree of camera elevation")
      ->capture_default_str();
  cmd.add_option("--limit-az", a.limit_az, "Turn layer: MIN,MAX of the azimuth turn, degrees")
      ->capture_default_str();
  cmd.add_option("--limit-el", a.limit_el, "Turn layer: MIN,MAX of the elevation turn, degrees")
      ->capture_default_str();
  cmd.add_option("--falloff", a.falloff,
                 "Turn layer: world distance over which the turn fades out around the part's box, or auto "
                 "(half the box's largest half extent)")
      ->capture_default_str();
  cmd.add_flag("--always-on,!--weighted", a.always_on,
               "Turn layer: act from every view (default), or --weighted: scale the turn by the layer's "
               "basis weight (--width)");
}

namespace {

Eigen::Vector3d parse_xyz(const std::string& text, const std::string& option) {
  return parse_target(text, option);  // "X,Y,Z", finite, naming the option
}

}  // namespace

namespace {

TurnRequest turn_request(const TurnArgs& a) {
  TurnRequest r;
  if (a.pivot != "auto") r.pivot = parse_xyz(a.pivot, "--pivot");
  if (!a.axis.empty()) r.axis = parse_xyz(a.axis, "--axis");
  r.gain_azimuth = a.gain_az;
  r.gain_elevation = a.gain_el;
  r.limit_azimuth_deg = parse_pair(a.limit_az, "--limit-az", "MIN,MAX degrees");
  r.limit_elevation_deg = parse_pair(a.limit_el, "--limit-el", "MIN,MAX degrees");
  if (a.falloff != "auto") {
    char* end = nullptr;
    r.falloff = std::strtod(a.falloff.c_str(), &end);
    if (a.falloff.empty() || end != a.falloff.c_str() + a.falloff.size() || !(r.falloff > 0))
      throw InputError("--falloff: expected a positive number of world units or auto, got '" + a.falloff +
                       "'");
  }
  return r;
}

}  // namespace

void check_turn_args(const TurnArgs& a) {
  // make_turn's checks of the values alone, on a stand-in part (before the slow selection).
  make_turn(turn_request(a), make_orbit_camera({0.0, 0.0}, OrbitParams{}), {Eigen::Vector3d::Zero()},
            Eigen::Vector3d::Zero());
}

ProjectLayer author_turn_layer_cli(const ProjectSession& s, const LayerRequest& req, const TurnArgs& a) {
  TurnRequest r = turn_request(a);
  r.name = req.name;
  r.view = req.view;
  r.camera = req.camera;
  r.basis = req.basis;
  r.clip = req.clip;
  r.time = req.time;
  r.anchor = req.anchor;
  const Image& mask = req.rig.region.part;
  if (mask.empty())
    throw InputError("--add-turn-layer needs the part that turns: --pick X,Y or --region FILE in the view");
  // The model as the layer is authored on: on a character, posed at --clip/--time and deformed there.
  const Model seen = layer_scene(s.project, s.field, s.model, req);
  const std::vector<float> depth = surface_depth_image(seen, make_orbit_camera(req.view, req.camera));
  const Eigen::Vector2d range =
      req.depth_range.value_or(Eigen::Vector2d(0, std::numeric_limits<double>::max()));
  size_t points = 0;
  ProjectLayer layer;
  try {
    layer = author_turn_layer(r, seen, mask, range, depth, s.project.layers.size(), &points);
  } catch (const InputError&) {
    if (points == 0)
      throw InputError("--add-turn-layer: the selection (" + req.rig.region.source +
                       ") holds no point of the model");
    throw;
  }
  std::string place;  // on a character: where it was authored and what it follows
  if (!layer.clip.empty()) place += "; at " + layer.clip + " " + std::to_string(layer.time) + " s";
  if (!layer.anchor.empty()) place += "; anchored to " + layer.anchor;
  std::printf("added turn layer %zu '%s' (%zu part points%s): %s\n", s.project.layers.size() + 1,
              layer.name.c_str(), points, place.c_str(), describe_turn(*layer.turn).c_str());
  return layer;
}

}  // namespace anamorph::cli
