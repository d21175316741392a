// Argument parsing and shared helpers of the `anamorph` command line.
#include "cli_util.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/rig/region.h"

namespace anamorph::cli {

namespace {
std::vector<double> parse_numbers(const std::string& text, char sep, size_t count, const std::string& option,
                                  const std::string& expected) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, sep)) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != part.size() || !std::isfinite(v))
      throw InputError(option + ": expected " + expected + ", got '" + text + "'");
    out.push_back(v);
  }
  if (out.size() != count) throw InputError(option + ": expected " + expected + ", got '" + text + "'");
  return out;
}
}  // namespace

OrbitView parse_view(const std::string& text, const std::string& option) {
  const auto v = parse_numbers(text, ',', 2, option, "AZIMUTH,POLAR in degrees (e.g. 30,10)");
  if (std::abs(v[1]) > 90.0)
    throw InputError(option + ": polar angle (elevation) must lie in [-90, 90] degrees, got " +
                     std::to_string(v[1]));
  return {wrap_angle(deg_to_rad(v[0])), deg_to_rad(v[1])};
}

std::pair<int, int> parse_size(const std::string& text, const std::string& option) {
  const auto v = parse_numbers(text, 'x', 2, option, "WIDTHxHEIGHT in pixels (e.g. 800x600)");
  for (double d : v)
    if (d < 1 || d > 16384 || d != std::floor(d))
      throw InputError(option + ": image size must be whole numbers in [1, 16384], got '" + text + "'");
  return {static_cast<int>(v[0]), static_cast<int>(v[1])};
}

Eigen::Vector3f parse_color(const std::string& text, const std::string& option) {
  const auto v = parse_numbers(text, ',', 3, option, "R,G,B (0..1 or 0..255)");
  const bool bytes = v[0] > 1 || v[1] > 1 || v[2] > 1;
  Eigen::Vector3f c;
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0 || v[i] > 255) throw InputError(option + ": colour components must lie in 0..255");
    c[i] = static_cast<float>(bytes ? v[i] / 255.0 : v[i]);
  }
  return c;
}

Eigen::Vector2d parse_pair(const std::string& text, const std::string& option, const std::string& expected) {
  const auto v = parse_numbers(text, ',', 2, option, expected);
  return {v[0], v[1]};
}

Eigen::Vector2f parse_range(const std::string& text, const std::string& option) {
  const auto v = parse_numbers(text, ',', 2, option, "NEAR,FAR camera depths (e.g. 1.5,3)");
  if (!(v[0] >= 0 && v[0] < v[1])) throw InputError(option + ": need 0 <= NEAR < FAR, got '" + text + "'");
  return {static_cast<float>(v[0]), static_cast<float>(v[1])};
}

Eigen::Vector3d parse_target(const std::string& text, const std::string& option) {
  const auto v = parse_numbers(text, ',', 3, option, "X,Y,Z in world units (e.g. 0,0.5,0)");
  return {v[0], v[1], v[2]};
}

void add_field_options(CLI::App& cmd, std::string& blend, std::string& field, const std::string& field_when) {
  cmd.add_option("--field", field,
                 field_when + "Where the field runs: auto (GPU on hardware GL, CPU on software GL), cpu, gpu")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "cpu", "gpu"}));
  cmd.add_option("--blend", blend, "Override the project's blend mode")
      ->check(CLI::IsMember({"composition", "vdg"}));
}

void add_camera_options(CLI::App& cmd, CameraArgs& a, const std::string& whose) {
  cmd.add_option(
      "--target", a.target,
      "Orbit target X,Y,Z of the " + whose + ", world units (default: the centre of the model's bulk)");
  cmd.add_option("--radius", a.radius,
                 "Orbit radius of the " + whose +
                     ", world units, > 0; may lie inside the model (default: the bulk fits)");
  cmd.add_option("--fov", a.fov, "Vertical field of view of the " + whose + ", degrees")
      ->capture_default_str();
}

OrbitParams camera_params(const Model& model, const CameraArgs& a, int width, int height) {
  FramingOptions o{.radius = a.radius, .fov_deg = a.fov, .width = width, .height = height};
  if (!a.target.empty()) o.target = parse_target(a.target);
  if (a.radius && !(*a.radius > 0 && std::isfinite(*a.radius)))
    throw InputError("--radius: the orbit radius must be positive and finite, got " +
                     std::to_string(*a.radius));
  if (!(a.fov > 0 && a.fov < 180))
    throw InputError("--fov: the field of view must lie in (0, 180) degrees, got " + std::to_string(a.fov));
  return frame_model(model, o);
}

namespace {
SplatReadOptions g_model_read_options;  // set by the command line's parser, read by load_model_arg
}  // namespace

void add_model_read_options(CLI::App& cmd) {
  cmd.add_flag(
      "--keep-invalid", g_model_read_options.keep_invalid,
      "Keep bad splat values (NaN, infinities, zero quaternions, absurd scales) as stored instead of "
      "dropping their splats or repairing them (for bit-exact round trips); they are still counted");
}

const SplatReadOptions& model_read_options() { return g_model_read_options; }

Model load_model_arg(const std::string& name, ModelReadInfo* info) {
  ModelReadInfo local;
  Model m = load_model_or_builtin(name, {}, g_model_read_options, info ? info : &local);
  if (!info)
    for (const std::string& w : local.warnings)
      std::fprintf(stderr, "anamorph: warning: '%s': %s\n", name.c_str(), w.c_str());
  return m;
}

void save_model_arg(const std::string& path, const Model& model) {
  const std::string drops = save_model_drops(path, model);
  if (!drops.empty()) std::fprintf(stderr, "anamorph: warning: %s\n", drops.c_str());
  save_model(path, model);
}

void write_model_arg(const std::string& path, const Model& model, const std::string& summary) {
  save_model_arg(path, model);
  std::printf("wrote %s (%s)\n", path.c_str(), summary.c_str());
}

ProjectSession load_project_session(const std::string& path, const std::string& model_override) {
  ProjectSession s;
  s.path = path;
  s.project = load_project(path);
  const std::string model = model_override.empty() ? resolve_model_path(s.project, path) : model_override;
  if (model_override.empty() && !model_matches_checksum(s.project, path))
    std::fprintf(stderr,
                 "anamorph: warning: model '%s' changed since the project was made (checksum differs)\n",
                 model.c_str());
  s.model = load_model_arg(model);
  to_y_up(s.model, s.project.up);  // the project works Y-up
  s.field = build_field(s.project);
  if (s.model.character.empty())
    for (size_t i = 0; i < s.project.layers.size(); ++i)
      if (s.project.layers[i].on_character())
        throw InputError(
            "project '" + path + "': layer " + std::to_string(i + 1) + " '" + s.project.layers[i].name +
            "' sits on a skinned character (clip or anchor), but model '" + model + "' has no skeleton");
  if (!s.model.character.empty()) layer_bindings(s.project, s.model.character);  // names checked now
  return s;
}

Progress::Progress(std::string label, size_t total)
    : label_(std::move(label)), total_(total), tty_(::isatty(STDERR_FILENO) != 0) {}

void Progress::step(size_t done) {
  const int pct = total_ ? static_cast<int>(100 * done / total_) : 100;
  if (pct == last_percent_) return;
  last_percent_ = pct;
  const int width = 30, filled = pct * width / 100;
  if (tty_) {
    std::fprintf(stderr, "\r%s [%s%s] %zu/%zu", label_.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total_);
  } else if (pct % 25 == 0) {
    std::fprintf(stderr, "%s: %d%% (%zu/%zu)\n", label_.c_str(), pct, done, total_);
  }
  std::fflush(stderr);
}

void Progress::finish() {
  step(total_);
  if (tty_) std::fprintf(stderr, "\n");
}

RegionRequest region_arg(const std::string& region_file, const std::string& pick) {
  RegionRequest r;
  if (!region_file.empty() && !pick.empty())
    throw InputError(
        "--region and --pick: give one of them (a picked part inside a drawn region is not supported)");
  if (!pick.empty()) {
    r.pick = parse_pair(pick, "--pick", "X,Y in the layer's pixels");
    r.source = "--pick " + pick;
    return r;
  }
  if (region_file.empty()) return r;
  r.source = "region '" + region_file + "'";
  const std::filesystem::path path(region_file);
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".json") {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw IoError("--region: cannot open '" + region_file + "'");
    std::ostringstream ss;
    ss << f.rdbuf();
    r.polygon = parse_region_polygon(ss.str(), r.source);
    if (r.polygon.empty()) throw InputError(r.source + ": empty region: the polygon has no vertices");
  } else {
    r.mask = read_image(path, true);
    if (r.mask.empty()) throw InputError(r.source + ": the mask image is empty");
  }
  return r;
}

std::string silhouette_report(const Rig& rig, const SilhouetteOptions& o, double min_opacity, size_t faint) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "silhouette: %zu splats below opacity %g left out, %d specks under %g px dropped", faint,
                min_opacity, rig.silhouette.dropped_specks, o.min_component_area_px);
  std::string s = buf;
  const SilhouetteRegion& r = rig.silhouette.region;
  if (!r.empty()) {
    if (r.kind == "pick")
      std::snprintf(buf, sizeof buf, "; region: the part at %g,%g", r.pick.x(), r.pick.y());
    else
      std::snprintf(buf, sizeof buf, "; region: %s, %zu outline(s)", r.kind.c_str(), r.outlines.size());
    s += buf;
  }
  return s;
}

}  // namespace anamorph::cli
