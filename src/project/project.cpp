// Project files: JSON (de)serialisation with validation, model checksums, building the field.
#include "anamorph/project/project.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/model_io.h"
#include "anamorph/rig/rig_io.h"
#include "anamorph/rig/rig_warp.h"

namespace anamorph {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string read_text(const fs::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(std::string("cannot open ") + what + " '" + path.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError(std::string("cannot read ") + what + " '" + path.string() + "'");
  return ss.str();
}

[[noreturn]] void fail(const std::string& what, const std::string& problem) {
  throw FormatError(what + ": " + problem);
}

const json& field(const json& obj, const char* key, const std::string& what) {
  if (!obj.is_object() || !obj.contains(key)) fail(what, std::string("missing field '") + key + "'");
  return obj.at(key);
}

double number(const json& obj, const char* key, const std::string& what) {
  const json& v = field(obj, key, what);
  if (!v.is_number()) fail(what, std::string("field '") + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(what, std::string("field '") + key + "' is not finite");
  return d;
}

bool boolean(const json& obj, const char* key, const std::string& what) {
  const json& v = field(obj, key, what);
  if (!v.is_boolean()) fail(what, std::string("field '") + key + "' must be true or false");
  return v.get<bool>();
}

std::string string(const json& obj, const char* key, const std::string& what) {
  const json& v = field(obj, key, what);
  if (!v.is_string()) fail(what, std::string("field '") + key + "' must be a string");
  return v.get<std::string>();
}

}  // namespace

namespace {

json vec_json(const double* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

// An array of exactly n numbers.
void vec_from(const json& obj, const char* key, const std::string& what, double* out, int n) {
  const json& a = field(obj, key, what);
  if (!a.is_array() || a.size() != static_cast<size_t>(n))
    fail(what, std::string("field '") + key + "' must be an array of " + std::to_string(n) + " numbers");
  for (int i = 0; i < n; ++i) {
    if (!a[static_cast<size_t>(i)].is_number())
      fail(what, std::string("field '") + key + "' must hold numbers only");
    out[i] = a[static_cast<size_t>(i)].get<double>();
  }
}

json turn_to_json(const TurnLayer& t, const OrbitView& view, const OrbitParams& cam) {
  json j;
  j["view"] = {{"azimuth_rad", view.azimuth}, {"polar_rad", view.polar}};
  j["camera"] = {{"target", vec_json(cam.target.data(), 3)},
                 {"radius", cam.radius},
                 {"fov_y_rad", cam.fov_y},
                 {"width", cam.width},
                 {"height", cam.height}};
  j["pivot"] = vec_json(t.pivot.data(), 3);
  if (t.axis) j["axis"] = vec_json(t.axis->data(), 3);
  j["gain_azimuth"] = t.gain_azimuth;
  j["gain_elevation"] = t.gain_elevation;
  // Radians, as the field holds them: degrees would not survive a load and save bit for bit.
  const double az[2] = {t.min_azimuth, t.max_azimuth};
  const double el[2] = {t.min_elevation, t.max_elevation};
  j["limit_azimuth_rad"] = vec_json(az, 2);
  j["limit_elevation_rad"] = vec_json(el, 2);
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> frame = t.box_frame;
  j["box"] = {{"centre", vec_json(t.box_centre.data(), 3)},
              {"frame", vec_json(frame.data(), 9)},
              {"half", vec_json(t.box_half.data(), 3)}};
  j["falloff"] = t.falloff;
  j["always_on"] = t.always_on;
  return j;
}

TurnLayer turn_from_json(const json& j, const std::string& what, OrbitView& view, OrbitParams& cam) {
  if (!j.is_object()) fail(what, "must be an object");
  TurnLayer t;
  const json& v = field(j, "view", what);
  view.azimuth = number(v, "azimuth_rad", what + " view");
  view.polar = number(v, "polar_rad", what + " view");
  const json& c = field(j, "camera", what);
  vec_from(c, "target", what + " camera", cam.target.data(), 3);
  cam.radius = number(c, "radius", what + " camera");
  cam.fov_y = number(c, "fov_y_rad", what + " camera");
  const double w = number(c, "width", what + " camera"), h = number(c, "height", what + " camera");
  if (!(w >= 1 && h >= 1 && w <= 1e5 && h <= 1e5 && w == std::floor(w) && h == std::floor(h)))
    fail(what, "camera width and height must be positive integers");
  cam.width = static_cast<int>(w);
  cam.height = static_cast<int>(h);
  try {
    make_orbit_camera(view, cam);  // validates the view and the camera
  } catch (const InputError& e) {
    fail(what, e.what());
  }
  vec_from(j, "pivot", what, t.pivot.data(), 3);
  if (j.contains("axis")) {
    Eigen::Vector3d a;
    vec_from(j, "axis", what, a.data(), 3);
    t.axis = a;
  }
  t.gain_azimuth = number(j, "gain_azimuth", what);
  t.gain_elevation = number(j, "gain_elevation", what);
  double az[2], el[2];
  vec_from(j, "limit_azimuth_rad", what, az, 2);
  vec_from(j, "limit_elevation_rad", what, el, 2);
  t.min_azimuth = az[0];
  t.max_azimuth = az[1];
  t.min_elevation = el[0];
  t.max_elevation = el[1];
  const json& box = field(j, "box", what);
  vec_from(box, "centre", what + " box", t.box_centre.data(), 3);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> frame;
  vec_from(box, "frame", what + " box", frame.data(), 9);
  t.box_frame = frame;
  vec_from(box, "half", what + " box", t.box_half.data(), 3);
  t.falloff = number(j, "falloff", what);
  t.always_on = boolean(j, "always_on", what);
  try {
    validate_turn(t, "");
  } catch (const InputError& e) {
    fail(what, e.what());
  }
  return t;
}

}  // namespace

std::string file_checksum(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "' to compute its checksum");
  uint64_t h = 1469598103934665603ull;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize got = in.gcount();
    for (std::streamsize i = 0; i < got; ++i) {
      h ^= static_cast<unsigned char>(buf[static_cast<size_t>(i)]);
      h *= 1099511628211ull;
    }
  }
  if (in.bad()) throw IoError("cannot read '" + path.string() + "' to compute its checksum");
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + hex;
}

Project new_project(const std::string& model, const fs::path& project_path) {
  Project p;
  if (is_builtin_model(model)) {
    p.model_path = model;
    return p;
  }
  std::error_code ec;
  if (!fs::is_regular_file(model, ec)) throw IoError("model file '" + model + "' does not exist");
  const fs::path folder = fs::absolute(project_path).parent_path();
  const fs::path rel = fs::relative(fs::absolute(model), folder, ec);
  p.model_path = (ec || rel.empty()) ? fs::absolute(model).string() : rel.generic_string();
  p.model_checksum = file_checksum(model);
  return p;
}

std::string resolve_model_path(const Project& project, const fs::path& project_path) {
  if (is_builtin_model(project.model_path)) return project.model_path;
  const fs::path m(project.model_path);
  if (m.is_absolute()) return m.string();
  return (fs::absolute(project_path).parent_path() / m).lexically_normal().string();
}

bool model_matches_checksum(const Project& project, const fs::path& project_path) {
  if (is_builtin_model(project.model_path) || project.model_checksum.empty()) return true;
  return file_checksum(resolve_model_path(project, project_path)) == project.model_checksum;
}

int project_version_needed(const Project& p) {
  int v = 1;
  for (const auto& l : p.layers) {
    if (l.turn) return 3;
    if (l.on_character()) v = 2;
  }
  return v;
}

std::string project_to_json(const Project& p) {
  json j;
  j["format"] = "anamorph-project";
  j["version"] = project_version_needed(p);  // 1 unless a layer sits on a character: old files unchanged
  j["model"] = {{"path", p.model_path}, {"checksum", p.model_checksum}};
  if (p.up != UpAxis::kPlusY) j["model"]["up"] = up_axis_name(p.up);  // absent: +y (older files too)
  j["blend"] = p.blend == BlendMode::kVdg ? "vdg" : "composition";
  if (!p.vdg.is_default()) {  // absent: automatic identity views only (older files too)
    json views = json::array();
    for (const auto& v : p.vdg.identity_views_deg)
      views.push_back({{"azimuth_deg", v[0]}, {"polar_deg", v[1]}});
    j["vdg"] = {{"auto_identity_views", p.vdg.auto_identity_views}, {"identity_views", std::move(views)}};
  }
  j["layers"] = json::array();
  for (const auto& l : p.layers) {
    json lj;
    lj["name"] = l.name;
    lj["enabled"] = l.enabled;
    lj["basis"] = {{"kind", l.basis.kind == BasisKind::kGeodesic ? "geodesic" : "separable"},
                   {"width_azimuth_deg", l.basis.width_azimuth_deg},
                   {"width_polar_deg", l.basis.width_polar_deg}};
    lj["depth"] = {{"use_range", l.depth.use_range},
                   {"near", l.depth.near},
                   {"far", l.depth.far},
                   {"falloff", l.depth.falloff},
                   {"min_depth", l.depth.min_depth},
                   {"min_depth_falloff", l.depth.min_depth_falloff}};
    if (l.turn)  // a turn layer has no rig: its view and camera are stored with the turn
      lj["turn"] = turn_to_json(*l.turn, l.rig.view, l.rig.camera);
    else
      lj["rig"] = json::parse(rig_to_json(l.rig));
    if (!l.clip.empty()) lj["pose"] = {{"clip", l.clip}, {"time", l.time}};
    if (!l.anchor.empty()) lj["anchor"] = l.anchor;
    j["layers"].push_back(std::move(lj));
  }
  return j.dump(1) + "\n";
}

Project project_from_json(const std::string& text, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number beyond double
    fail(what, std::string("not valid JSON (") + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != "anamorph-project")
    fail(what, "not an Anamorph project (missing \"format\": \"anamorph-project\")");
  const double version = number(j, "version", what);
  if (version > kProjectVersion)
    fail(what, "version " + std::to_string(static_cast<int>(version)) +
                   " was written by a newer Anamorph (this one reads up to " +
                   std::to_string(kProjectVersion) + ")");
  if (version < 1 || version != std::floor(version)) fail(what, "invalid version " + std::to_string(version));
  Project p;
  const json& model = field(j, "model", what);
  p.model_path = string(model, "path", what + " model");
  if (p.model_path.empty()) fail(what, "model path is empty");
  if (model.contains("checksum")) p.model_checksum = string(model, "checksum", what + " model");
  if (model.contains("up")) {
    try {
      p.up = parse_up_axis(string(model, "up", what + " model"));
    } catch (const InputError& e) {
      fail(what, std::string("model: ") + e.what());
    }
  }
  const std::string blend = j.contains("blend") ? string(j, "blend", what) : "composition";
  if (blend == "vdg")
    p.blend = BlendMode::kVdg;
  else if (blend == "composition")
    p.blend = BlendMode::kComposition;
  else
    fail(what, "unknown blend mode '" + blend + "' (composition or vdg)");
  if (j.contains("vdg")) {
    const json& vdg = j["vdg"];
    const std::string vw = what + " vdg";
    if (!vdg.is_object()) fail(what, "'vdg' must be an object");
    if (vdg.contains("auto_identity_views"))
      p.vdg.auto_identity_views = boolean(vdg, "auto_identity_views", vw);
    if (vdg.contains("identity_views")) {
      const json& views = vdg["identity_views"];
      if (!views.is_array()) fail(vw, "'identity_views' must be an array");
      for (size_t i = 0; i < views.size(); ++i) {
        const std::string iw = vw + " identity view " + std::to_string(i + 1);
        if (!views[i].is_object()) fail(iw, R"(must be an object {"azimuth_deg": A, "polar_deg": P})");
        Eigen::Vector2d v;
        v[0] = number(views[i], "azimuth_deg", iw);
        v[1] = number(views[i], "polar_deg", iw);
        if (std::abs(v[1]) > 90.0) fail(iw, "polar_deg must lie in [-90, 90], got " + std::to_string(v[1]));
        p.vdg.identity_views_deg.push_back(v);
      }
    }
  }
  const json& layers = field(j, "layers", what);
  if (!layers.is_array()) fail(what, "'layers' must be an array");
  for (size_t i = 0; i < layers.size(); ++i) {
    const std::string lw = what + " layer " + std::to_string(i + 1);
    const json& lj = layers[i];
    ProjectLayer l;
    l.name = string(lj, "name", lw);
    l.enabled = boolean(lj, "enabled", lw);
    const json& b = field(lj, "basis", lw);
    const std::string kind = string(b, "kind", lw + " basis");
    if (kind == "geodesic")
      l.basis.kind = BasisKind::kGeodesic;
    else if (kind == "separable")
      l.basis.kind = BasisKind::kSeparable;
    else
      fail(lw, "unknown basis kind '" + kind + "' (separable or geodesic)");
    l.basis.width_azimuth_deg = number(b, "width_azimuth_deg", lw + " basis");
    l.basis.width_polar_deg = number(b, "width_polar_deg", lw + " basis");
    const json& d = field(lj, "depth", lw);
    l.depth.use_range = boolean(d, "use_range", lw + " depth");
    l.depth.near = number(d, "near", lw + " depth");
    l.depth.far = number(d, "far", lw + " depth");
    l.depth.falloff = number(d, "falloff", lw + " depth");
    if (d.contains("min_depth")) l.depth.min_depth = number(d, "min_depth", lw + " depth");
    if (d.contains("min_depth_falloff"))
      l.depth.min_depth_falloff = number(d, "min_depth_falloff", lw + " depth");
    try {
      validate_basis(l.basis);
      validate_depth(l.depth);
    } catch (const InputError& e) {
      fail(lw, e.what());
    }
    if (lj.contains("turn"))
      l.turn = turn_from_json(lj["turn"], lw + " turn", l.rig.view, l.rig.camera);
    else
      l.rig = rig_from_json(field(lj, "rig", lw).dump(), lw + " rig");
    if (lj.contains("pose")) {
      const json& pose = lj["pose"];
      if (!pose.is_object()) fail(lw, R"('pose' must be an object {"clip": NAME, "time": SECONDS})");
      l.clip = string(pose, "clip", lw + " pose");
      if (l.clip.empty()) fail(lw, "pose: the clip name is empty");
      l.time = number(pose, "time", lw + " pose");
    }
    if (lj.contains("anchor")) {
      l.anchor = string(lj, "anchor", lw);
      if (l.anchor.empty()) fail(lw, "the anchor joint's name is empty");
    }
    p.layers.push_back(std::move(l));
  }
  return p;
}

void save_project(const fs::path& path, const Project& project) {
  write_file_atomically(path, project_to_json(project));
}

Project load_project(const fs::path& path) {
  return project_from_json(read_text(path, "project"), "project '" + path.string() + "'");
}

FieldLayer field_layer(const ProjectLayer& l, std::shared_ptr<const Warp2D> warp) {
  FieldLayer f;
  f.name = l.name;
  f.enabled = l.enabled;
  if (l.turn)  // the identity: a turn layer's warp is never used (design §29)
    f.warp = std::make_shared<AffineWarp>(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
  else
    f.warp = warp ? std::move(warp) : std::make_shared<RigWarp>(l.rig);
  f.turn = l.turn;
  f.camera = make_orbit_camera(l.rig.view, l.rig.camera);
  f.view = l.rig.view;
  f.basis = l.basis;
  f.depth = l.depth;
  f.target = l.rig.camera.target;  // B_k follows the camera about the layer's own orbit target
  return f;
}

std::vector<LayerBinding> layer_bindings(const Project& project, const Character& character) {
  std::vector<LayerBinding> out;
  for (size_t i = 0; i < project.layers.size(); ++i) {
    const ProjectLayer& l = project.layers[i];
    const std::string what = "layer " + std::to_string(i + 1) + " '" + l.name + "'";
    LayerBinding b;
    b.authored.clip = find_clip_or_throw(character, l.clip, what);
    b.authored.time = b.authored.clip < 0 ? 0.0 : l.time;
    b.anchor = find_joint_or_throw(character, l.anchor, what + " anchor");
    out.push_back(b);
  }
  return out;
}

CharacterField build_character_field(const Project& project, const Character& character,
                                     const FieldOptions& options) {
  return CharacterField(build_field(project, options), character, layer_bindings(project, character));
}

std::vector<OrbitView> vdg_identity_views(const ProjectVdg& vdg) {
  std::vector<OrbitView> out;
  for (size_t i = 0; i < vdg.identity_views_deg.size(); ++i) {
    const Eigen::Vector2d& v = vdg.identity_views_deg[i];
    if (!v.allFinite() || std::abs(v[1]) > 90.0)
      throw InputError("VDG identity view " + std::to_string(i + 1) +
                       ": azimuth and polar angle must be finite, polar in [-90, 90] degrees");
    out.push_back({wrap_angle(deg_to_rad(v[0])), deg_to_rad(v[1])});
  }
  return out;
}

void apply_vdg_settings(const Project& project, DeformationField& field) {
  FieldOptions o = field.options();
  o.vdg_auto_identity_views = project.vdg.auto_identity_views;
  field.set_options(o);
  field.set_vdg_identity_views(vdg_identity_views(project.vdg));
}

DeformationField build_field(const Project& project, const FieldOptions& options) {
  FieldOptions o = options;
  o.mode = project.blend;
  o.vdg_auto_identity_views = project.vdg.auto_identity_views;
  DeformationField field(o);
  field.set_vdg_identity_views(vdg_identity_views(project.vdg));
  for (const auto& l : project.layers) field.add_layer(field_layer(l));
  return field;
}

}  // namespace anamorph
