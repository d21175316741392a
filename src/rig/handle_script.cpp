// Handle script parsing and application (see anamorph/rig/handle_script.h).
#include "anamorph/rig/handle_script.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/core/camera.h"
#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using json = nlohmann::json;

Eigen::Vector2d read_pair(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 2) throw FormatError(where + " must be an array of 2 numbers");
  Eigen::Vector2d v;
  for (int k = 0; k < 2; ++k) {
    if (!j[static_cast<size_t>(k)].is_number())
      throw FormatError(where + " must hold numbers (NaN is not allowed)");
    v[k] = j[static_cast<size_t>(k)].get<double>();
  }
  if (!v.allFinite()) throw FormatError(where + " is not finite");
  return v;
}

}  // namespace

HandleScript parse_handle_script(const std::string& text, int width, int height, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw FormatError(what + ": not valid JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("handles")) throw FormatError(what + ": missing the \"handles\" array");
  const json& arr = j["handles"];
  if (!arr.is_array()) throw FormatError(what + ": \"handles\" must be an array");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "handles") throw FormatError(what + ": unknown key \"" + it.key() + "\"");
  HandleScript s;
  for (size_t i = 0; i < arr.size(); ++i) {
    const std::string where = what + ": handles[" + std::to_string(i) + "]";
    const json& e = arr[i];
    if (!e.is_object()) throw FormatError(where + " must be an object");
    for (auto it = e.begin(); it != e.end(); ++it)
      if (it.key() != "at" && it.key() != "translate" && it.key() != "rotate_deg")
        throw FormatError(where + ": unknown key \"" + it.key() + "\" (expected at, translate, rotate_deg)");
    if (!e.contains("at")) throw FormatError(where + ": missing \"at\"");
    HandleMove m;
    m.at = read_pair(e["at"], where + ".at");
    if (m.at.x() < 0 || m.at.y() < 0 || m.at.x() > width || m.at.y() > height)
      throw FormatError(where + ".at (" + std::to_string(m.at.x()) + ", " + std::to_string(m.at.y()) +
                        ") lies outside the " + std::to_string(width) + "x" + std::to_string(height) +
                        " image");
    if (e.contains("translate")) m.translate = read_pair(e["translate"], where + ".translate");
    if (e.contains("rotate_deg")) {
      if (!e["rotate_deg"].is_number()) throw FormatError(where + ".rotate_deg must be a number");
      m.rotate_deg = e["rotate_deg"].get<double>();
      if (!std::isfinite(m.rotate_deg)) throw FormatError(where + ".rotate_deg is not finite");
    }
    for (size_t k = 0; k < s.handles.size(); ++k)
      if ((s.handles[k].at - m.at).norm() < 0.5)
        throw FormatError(where + " is within 0.5 px of handles[" + std::to_string(k) + "]");
    s.handles.push_back(m);
  }
  return s;
}

HandleScript load_handle_script(const std::filesystem::path& path, int width, int height) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("load_handle_script: cannot open " + path.string());
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_handle_script(ss.str(), width, height, path.string());
}

ScriptResult apply_handle_script(Rig& rig, const HandleScript& script, const BbwOptions& bbw) {
  ScriptResult r;
  std::vector<Eigen::Vector2d> fresh;
  std::vector<const HandleMove*> fresh_moves;
  for (const HandleMove& m : script.handles) {
    int found = -1;
    double best = 0.5;
    for (size_t j = 0; j < rig.handles.size(); ++j) {
      const double d = (rig.handles[j].rest - m.at).norm();
      if (d <= best) {
        best = d;
        found = static_cast<int>(j);
      }
    }
    if (found >= 0) {
      rig.handles[static_cast<size_t>(found)].translation = m.translate;
      rig.handles[static_cast<size_t>(found)].rotation = deg_to_rad(m.rotate_deg);
      r.updated.push_back(found);
    } else {
      fresh.push_back(m.at);
      fresh_moves.push_back(&m);
    }
  }
  if (!fresh.empty()) {
    r.added = add_handles(rig, fresh, bbw);
    for (size_t k = 0; k < r.added.size(); ++k) {
      RigHandle& h = rig.handles[static_cast<size_t>(r.added[k])];
      h.translation = fresh_moves[k]->translate;
      h.rotation = deg_to_rad(fresh_moves[k]->rotate_deg);
    }
  }
  return r;
}

}  // namespace anamorph
