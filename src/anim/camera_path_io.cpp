// Camera path files: detection, our keyframe file, nerfstudio and SuperSplat readers, the writers
// (see anamorph/anim/camera_path_io.h and docs/shots.md).
#include "anamorph/anim/camera_path_io.h"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "anamorph/core/error.h"
#include "gltf_camera_path.h"
#include "path_turn.h"

namespace anamorph {

using anim_detail::Turn;
using nlohmann::json;

namespace {

std::string read_bytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw IoError("cannot open camera path '" + file.string() + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("cannot read camera path '" + file.string() + "'");
  return ss.str();
}

json parse_json(const std::string& bytes, const std::filesystem::path& file) {
  try {
    return json::parse(bytes);
  } catch (const json::exception& e) {
    throw FormatError("camera path '" + file.string() + "': not a JSON document (" + e.what() + ")");
  }
}

// Field access with errors that name the file and where in it.
struct Ctx {
  std::string file;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw FormatError("camera path '" + file + "': " + where + ": " + what);
  }
  double number(const json& j, const std::string& where) const {
    if (!j.is_number()) fail(where, "expected a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "not a finite number");
    return v;
  }
  double number_at(const json& obj, const char* key, const std::string& where) const {
    if (!obj.is_object() || !obj.contains(key)) fail(where, std::string("missing \"") + key + "\"");
    return number(obj[key], where + "." + key);
  }
  Eigen::Vector3d vec3(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != 3) fail(where, "expected [x, y, z]");
    return {number(j[0], where), number(j[1], where), number(j[2], where)};
  }
  // Three numbers from a flat array of triples.
  Eigen::Vector3d triple(const json& j, size_t i, const std::string& where) const {
    if (!j.is_array() || j.size() < 3 * i + 3) fail(where, "too few values (need 3 per key)");
    return {number(j[3 * i], where), number(j[3 * i + 1], where), number(j[3 * i + 2], where)};
  }
};

double fov_rad(const Ctx& c, double deg, const std::string& where) {
  if (!(deg > 0 && deg < 180))
    c.fail(where, "field of view must lie in (0, 180) degrees, got " + std::to_string(deg));
  return deg_to_rad(deg);
}

std::string key_name(size_t i) { return "key " + std::to_string(i); }
std::string frame_name(size_t i) { return "frame " + std::to_string(i); }

// A look-at key of a file whose world is Y-up once turned: up +Y unless given.
CameraPose look_at_key(const Ctx& c, const Turn& turn, const Eigen::Vector3d& position,
                       const Eigen::Vector3d& target, const std::optional<Eigen::Vector3d>& up, double fov_y,
                       const std::string& where) {
  const Eigen::Vector3d eye = turn.point(position), tgt = turn.point(target);
  const Eigen::Vector3d u = up ? turn.point(*up) : Eigen::Vector3d(0, 1, 0);
  if (!((tgt - eye).norm() > 1e-12 * std::max(1.0, eye.norm())))
    c.fail(where, "position and target coincide");
  if (!(u.norm() > 0)) c.fail(where, "up must not be zero");
  return look_at_pose(eye, tgt, u, fov_y);
}

CameraPath read_anamorph(const json& j, const Ctx& c, const Turn& turn, const CameraPathReadOptions& o) {
  CameraPath path;
  if (j.contains("fps")) path.fps = c.number(j["fps"], "fps");
  if (j.contains("frames")) path.frames = static_cast<int>(c.number(j["frames"], "frames"));
  if (j.contains("size")) {
    const json& s = j["size"];
    if (!s.is_array() || s.size() != 2) c.fail("size", "expected [width, height]");
    path.render_width = static_cast<int>(c.number(s[0], "size"));
    path.render_height = static_cast<int>(c.number(s[1], "size"));
  }
  if (j.contains("interpolation")) {
    const json& m = j["interpolation"];
    if (m == "smooth")
      path.interpolation = PathInterpolation::kSmooth;
    else if (m == "linear")
      path.interpolation = PathInterpolation::kLinear;
    else if (m == "step")
      path.interpolation = PathInterpolation::kStep;
    else
      c.fail("interpolation", "expected \"smooth\", \"linear\" or \"step\"");
  }
  const json& keys = j["keys"];
  if (!keys.is_array() || keys.empty()) c.fail("keys", "no keys");
  for (size_t i = 0; i < keys.size(); ++i) {
    const json& k = keys[i];
    const std::string where = key_name(i);
    if (!k.is_object()) c.fail(where, "expected an object");
    CameraKey key;
    key.t = c.number_at(k, "t", where);
    const double fov = fov_rad(c, k.contains("fov") ? c.number(k["fov"], where + ".fov") : 50.0, where);
    if (k.contains("view")) {
      const json& v = k["view"];
      if (!v.is_array() || v.size() != 2) c.fail(where, "\"view\" must be [azimuth, polar] in degrees");
      const OrbitView view{wrap_angle(deg_to_rad(c.number(v[0], where))), deg_to_rad(c.number(v[1], where))};
      if (std::abs(view.polar) > std::numbers::pi / 2 + 1e-9)
        c.fail(where, "polar angle must lie in [-90, 90]");
      OrbitParams p;
      if (k.contains("target"))
        p.target = turn.point(c.vec3(k["target"], where + ".target"));
      else if (o.default_target)
        p.target = *o.default_target;
      else
        c.fail(where, "a view key needs a \"target\" (no model to frame)");
      if (k.contains("radius"))
        p.radius = c.number(k["radius"], where + ".radius");
      else if (o.default_radius)
        p.radius = *o.default_radius;
      else
        c.fail(where, "a view key needs a \"radius\" (no model to frame)");
      if (!(p.radius > 0)) c.fail(where, "radius must be positive");
      p.fov_y = fov;
      p.width = p.height = 1;
      key.pose = orbit_pose(view, p);
    } else {
      if (!k.contains("position") || !k.contains("target"))
        c.fail(where, "a key needs \"position\" and \"target\", or \"view\" (and \"radius\")");
      std::optional<Eigen::Vector3d> up;
      if (k.contains("up")) up = c.vec3(k["up"], where + ".up");
      key.pose = look_at_key(c, turn, c.vec3(k["position"], where + ".position"),
                             c.vec3(k["target"], where + ".target"), up, fov, where);
    }
    path.keys.push_back(std::move(key));
  }
  return path;
}

CameraPath read_nerfstudio(const json& j, const Ctx& c, const Turn& turn) {
  CameraPath path;
  path.interpolation = PathInterpolation::kLinear;
  if (j.contains("fps")) path.fps = c.number(j["fps"], "fps");
  if (j.contains("render_width"))
    path.render_width = static_cast<int>(c.number(j["render_width"], "render_width"));
  if (j.contains("render_height"))
    path.render_height = static_cast<int>(c.number(j["render_height"], "render_height"));
  if (j.contains("camera_type") && j["camera_type"] != "perspective")
    c.fail("camera_type", "only \"perspective\" cameras are supported, got " + j["camera_type"].dump());
  const json& frames = j["camera_path"];
  if (!frames.is_array() || frames.empty()) c.fail("camera_path", "no frames");
  for (size_t i = 0; i < frames.size(); ++i) {
    const json& f = frames[i];
    const std::string where = frame_name(i);
    if (!f.is_object() || !f.contains("camera_to_world")) c.fail(where, "missing \"camera_to_world\"");
    // Flattened row-major 4×4 (or 3×4), or nested rows.
    std::vector<double> m;
    for (const json& v : f["camera_to_world"]) {
      if (v.is_array())
        for (const json& x : v) m.push_back(c.number(x, where + ".camera_to_world"));
      else
        m.push_back(c.number(v, where + ".camera_to_world"));
    }
    if (m.size() != 16 && m.size() != 12)
      c.fail(where, "camera_to_world must have 16 (4x4) or 12 (3x4) numbers");
    Eigen::Matrix3d r_gl;
    Eigen::Vector3d eye;
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) r_gl(row, col) = m[4 * row + col];
      eye(row) = m[4 * row + 3];
    }
    const double det = r_gl.determinant();
    const double ortho = (r_gl.transpose() * r_gl - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(std::abs(det - 1) <= 1e-3 && ortho <= 1e-3))
      c.fail(where, "camera_to_world is not a rigid transform (det " + std::to_string(det) + ")");
    // OpenGL camera axes (x right, y up, −z forward) → OpenCV (x right, y down, z forward).
    const Eigen::Matrix3d c2w_cv = r_gl * Eigen::Vector3d(1, -1, -1).asDiagonal();
    CameraKey key;
    key.t = static_cast<double>(i) / path.fps;
    key.pose.eye = turn.point(eye);
    key.pose.rotation = turn.rotation(c2w_cv.transpose());
    key.pose.fov_y = fov_rad(c, f.contains("fov") ? c.number(f["fov"], where + ".fov") : 50.0, where);
    path.keys.push_back(std::move(key));
  }
  path.frames = static_cast<int>(path.keys.size());
  return path;
}

// SuperSplat's track of look-at keys (times in frames).
void supersplat_keys(CameraPath& path, const Ctx& c, const Turn& turn, const std::vector<double>& frames,
                     const std::vector<Eigen::Vector3d>& positions,
                     const std::vector<Eigen::Vector3d>& targets, const std::vector<double>& fovs_deg) {
  for (size_t i = 0; i < frames.size(); ++i) {
    CameraKey key;
    key.t = frames[i] / path.fps;
    key.pose = look_at_key(c, turn, positions[i], targets[i], std::nullopt,
                           fov_rad(c, fovs_deg[i], key_name(i)), key_name(i));
    path.keys.push_back(std::move(key));
  }
}

CameraPath read_supersplat_settings(const json& j, const Ctx& c, const Turn& turn) {
  const json& tracks = j["animTracks"];
  if (!tracks.is_array() || tracks.empty()) c.fail("animTracks", "no animation tracks");
  const json* track = &tracks[0];
  // The track the viewer starts with, when named.
  if (j.contains("camera") && j["camera"].is_object() && j["camera"].contains("animTrack"))
    for (const json& t : tracks)
      if (t.is_object() && t.value("name", json()) == j["camera"]["animTrack"]) track = &t;
  const json& t = *track;
  if (!t.is_object()) c.fail("animTracks[0]", "expected an object");
  CameraPath path;
  path.fps = t.contains("frameRate") ? c.number(t["frameRate"], "frameRate") : 30.0;
  path.interpolation = t.value("interpolation", std::string("spline")) == "step" ? PathInterpolation::kStep
                                                                                 : PathInterpolation::kSmooth;
  if (t.contains("smoothness")) path.smoothness = c.number(t["smoothness"], "smoothness");
  const json& kf = t["keyframes"];
  if (!kf.is_object() || !kf["times"].is_array() || kf["times"].empty())
    c.fail("keyframes.times", "no keyframes");
  const json& values = kf["values"];
  if (!values.is_object()) c.fail("keyframes.values", "missing");
  const double default_fov = j.contains("camera") && j["camera"].is_object() && j["camera"].contains("fov")
                                 ? c.number(j["camera"]["fov"], "camera.fov")
                                 : 50.0;
  std::vector<double> frames, fovs;
  std::vector<Eigen::Vector3d> pos, tgt;
  for (size_t i = 0; i < kf["times"].size(); ++i) {
    frames.push_back(c.number(kf["times"][i], "keyframes.times"));
    pos.push_back(c.triple(values["position"], i, key_name(i) + ": values.position"));
    tgt.push_back(c.triple(values["target"], i, key_name(i) + ": values.target"));
    fovs.push_back(values.contains("fov") && values["fov"].is_array() && values["fov"].size() > i
                       ? c.number(values["fov"][i], key_name(i) + ": values.fov")
                       : default_fov);
  }
  supersplat_keys(path, c, turn, frames, pos, tgt, fovs);
  if (t.contains("duration")) {
    const double d = c.number(t["duration"], "duration");
    // The track loops over `duration` seconds: frames 0 … d·fps − 1 (the next would be frame 0 again).
    if (d > 0) path.frames = std::max(1, static_cast<int>(std::lround(d * path.fps)));
  }
  return path;
}

CameraPath read_supersplat_document(const json& j, const Ctx& c, const Turn& turn) {
  const json& sets = j["poseSets"];
  if (!sets.is_array() || sets.empty() || !sets[0].is_object()) c.fail("poseSets", "no pose sets");
  const json& poses = sets[0]["poses"];
  if (!poses.is_array() || poses.empty()) c.fail("poseSets[0].poses", "no poses");
  CameraPath path;
  path.fps = 30.0;
  if (j.contains("timeline") && j["timeline"].is_object()) {
    const json& tl = j["timeline"];
    if (tl.contains("frameRate")) path.fps = c.number(tl["frameRate"], "timeline.frameRate");
    if (tl.contains("frames")) path.frames = static_cast<int>(c.number(tl["frames"], "timeline.frames"));
    if (tl.contains("smoothness")) path.smoothness = c.number(tl["smoothness"], "timeline.smoothness");
  }
  const double default_fov = j.contains("camera") && j["camera"].is_object() && j["camera"].contains("fov")
                                 ? c.number(j["camera"]["fov"], "camera.fov")
                                 : 50.0;
  std::vector<double> frames, fovs;
  std::vector<Eigen::Vector3d> pos, tgt;
  for (size_t i = 0; i < poses.size(); ++i) {
    const json& p = poses[i];
    const std::string where = "pose " + std::to_string(i);
    frames.push_back(c.number_at(p, "frame", where));
    if (!p.contains("position") || !p.contains("target")) c.fail(where, "needs \"position\" and \"target\"");
    pos.push_back(c.vec3(p["position"], where + ".position"));
    tgt.push_back(c.vec3(p["target"], where + ".target"));
    fovs.push_back(p.contains("fov") ? c.number(p["fov"], where + ".fov") : default_fov);
  }
  supersplat_keys(path, c, turn, frames, pos, tgt, fovs);
  return path;
}

void write_text_atomically(const std::filesystem::path& file, const std::string& text) {
  const std::filesystem::path tmp = file.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw IoError("cannot write '" + file.string() + "'");
    out << text;
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw IoError("cannot write '" + file.string() + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw IoError("cannot write '" + file.string() + "': " + ec.message());
  }
}

json vec_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

const char* camera_path_format_name(CameraPathFormat f) {
  switch (f) {
    case CameraPathFormat::kAnamorph:
      return "anamorph";
    case CameraPathFormat::kNerfstudio:
      return "nerfstudio";
    case CameraPathFormat::kSuperSplatSettings:
      return "supersplat-settings";
    case CameraPathFormat::kSuperSplatDocument:
      return "supersplat-document";
    case CameraPathFormat::kGltf:
      return "gltf";
  }
  return "?";
}

namespace {
CameraPathFormat detect(const std::string& bytes, const json* j, const std::filesystem::path& file) {
  if (anim_detail::looks_like_gltf(bytes)) return CameraPathFormat::kGltf;
  if (j && j->is_object()) {
    if (j->contains("camera_path")) return CameraPathFormat::kNerfstudio;
    if (j->contains("animTracks")) return CameraPathFormat::kSuperSplatSettings;
    if (j->contains("poseSets")) return CameraPathFormat::kSuperSplatDocument;
    if (j->contains("keys")) return CameraPathFormat::kAnamorph;
  }
  throw FormatError(
      "camera path '" + file.string() +
      "': unknown format (expected our keyframe file, a nerfstudio camera_path.json, a SuperSplat "
      "settings.json or document, or a glTF with an animated camera)");
}
}  // namespace

CameraPathFormat detect_camera_path_format(const std::filesystem::path& file) {
  const std::string bytes = read_bytes(file);
  if (anim_detail::looks_like_gltf(bytes)) return CameraPathFormat::kGltf;
  const json j = parse_json(bytes, file);
  return detect(bytes, &j, file);
}

CameraPath read_camera_path(const std::filesystem::path& file, const CameraPathReadOptions& o) {
  const std::string bytes = read_bytes(file);
  const Turn turn(o.up);
  const Ctx c{file.string()};
  CameraPath path;
  if (anim_detail::looks_like_gltf(bytes)) {
    path = anim_detail::read_gltf_camera_path(bytes, file, o.gltf_fps, turn);
  } else {
    const json j = parse_json(bytes, file);
    try {
      switch (detect(bytes, &j, file)) {
        case CameraPathFormat::kAnamorph:
          path = read_anamorph(j, c, turn, o);
          break;
        case CameraPathFormat::kNerfstudio:
          path = read_nerfstudio(j, c, turn);
          break;
        case CameraPathFormat::kSuperSplatSettings:
          path = read_supersplat_settings(j, c, turn);
          break;
        case CameraPathFormat::kSuperSplatDocument:
          path = read_supersplat_document(j, c, turn);
          break;
        case CameraPathFormat::kGltf:
          break;
      }
    } catch (const json::exception& e) {
      throw FormatError("camera path '" + file.string() + "': malformed (" + e.what() + ")");
    }
  }
  path.source = "'" + file.string() + "'";
  validate_camera_path(path);
  return path;
}

std::string camera_path_json(const CameraPath& path, UpAxis up) {
  const Turn turn(up);
  json j;
  j["fps"] = path.fps;
  if (path.frames) j["frames"] = *path.frames;
  if (path.render_width && path.render_height)
    j["size"] = json::array({*path.render_width, *path.render_height});
  j["interpolation"] = path.interpolation == PathInterpolation::kStep     ? "step"
                       : path.interpolation == PathInterpolation::kLinear ? "linear"
                                                                          : "smooth";
  json keys = json::array();
  for (const CameraKey& k : path.keys) {
    const Eigen::Vector3d forward = k.pose.rotation.row(2).transpose();
    const Eigen::Vector3d target = k.pose.target ? *k.pose.target : Eigen::Vector3d(k.pose.eye + forward);
    keys.push_back({{"t", k.t},
                    {"position", vec_json(turn.point_back(k.pose.eye))},
                    {"target", vec_json(turn.point_back(target))},
                    {"up", vec_json(turn.point_back(-k.pose.rotation.row(1).transpose()))},
                    {"fov", rad_to_deg(k.pose.fov_y)}});
  }
  j["keys"] = std::move(keys);
  return j.dump(2) + "\n";
}

void write_camera_path(const std::filesystem::path& file, const CameraPath& path, UpAxis up) {
  write_text_atomically(file, camera_path_json(path, up));
}

std::string nerfstudio_camera_path_json(const CameraPath& path, int width, int height, UpAxis up) {
  if (width < 1 || height < 1) throw InputError("nerfstudio camera path: image size must be positive");
  const Turn turn(up);
  json frames = json::array();
  const int n = path.frame_count();
  for (int i = 0; i < n; ++i) {
    const CameraPose p = path.pose_at(path.frame_time(i));
    const Eigen::Matrix3d r_file = turn.rotation_back(p.rotation);
    const Eigen::Matrix3d c2w_gl = r_file.transpose() * Eigen::Vector3d(1, -1, -1).asDiagonal();
    const Eigen::Vector3d eye = turn.point_back(p.eye);
    json m = json::array();
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 4; ++col)
        m.push_back(row == 3 ? (col == 3 ? 1.0 : 0.0) : col == 3 ? eye(row) : c2w_gl(row, col));
    frames.push_back({{"camera_to_world", std::move(m)},
                      {"fov", rad_to_deg(p.fov_y)},
                      {"aspect", static_cast<double>(width) / height}});
  }
  json j = {{"camera_type", "perspective"},    {"render_width", width},
            {"render_height", height},         {"fps", path.fps},
            {"seconds", n / path.fps},         {"is_cycle", false},
            {"smoothness_value", 0},           {"keyframes", json::array()},
            {"camera_path", std::move(frames)}};
  return j.dump(2) + "\n";
}

void write_nerfstudio_camera_path(const std::filesystem::path& file, const CameraPath& path, int width,
                                  int height, UpAxis up) {
  write_text_atomically(file, nerfstudio_camera_path_json(path, width, height, up));
}

}  // namespace anamorph
