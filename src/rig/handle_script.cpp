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
    if (it.key() != "handles" && it.key() != "mirror_line")
      throw FormatError(what + ": unknown key \"" + it.key() + "\"");
  // A mirror line: handles with "mirror_of" take their partner's transform mirrored about it.
  Eigen::Vector2d line0 = Eigen::Vector2d::Zero(), line_dir = Eigen::Vector2d::Zero();
  const bool has_line = j.contains("mirror_line");
  if (has_line) {
    const json& l = j["mirror_line"];
    if (!l.is_array() || l.size() != 2)
      throw FormatError(what + ": \"mirror_line\" must be [[x0, y0], [x1, y1]]");
    line0 = read_pair(l[0], what + ": mirror_line[0]");
    line_dir = read_pair(l[1], what + ": mirror_line[1]") - line0;
    if (!(line_dir.norm() > 1e-9)) throw FormatError(what + ": mirror_line has two equal points");
    line_dir.normalize();
  }
  const Eigen::Matrix2d reflect = 2.0 * line_dir * line_dir.transpose() - Eigen::Matrix2d::Identity();
  HandleScript s;
  for (size_t i = 0; i < arr.size(); ++i) {
    const std::string where = what + ": handles[" + std::to_string(i) + "]";
    const json& e = arr[i];
    if (!e.is_object()) throw FormatError(where + " must be an object");
    for (auto it = e.begin(); it != e.end(); ++it)
      if (it.key() != "at" && it.key() != "translate" && it.key() != "rotate_deg" && it.key() != "mirror_of")
        throw FormatError(where + ": unknown key \"" + it.key() +
                          "\" (expected at, translate, rotate_deg, mirror_of)");
    HandleMove m;
    if (e.contains("mirror_of")) {
      // The partner's mirror image: at (when not given) and translation reflected, rotation negated.
      if (!has_line) throw FormatError(where + ": \"mirror_of\" needs a \"mirror_line\"");
      const json& k = e["mirror_of"];
      if (!k.is_number_integer() || k.get<long>() < 0 || k.get<size_t>() >= i)
        throw FormatError(where + ".mirror_of must be the index of an earlier handle");
      if (e.contains("translate") || e.contains("rotate_deg") || arr[k.get<size_t>()].contains("mirror_of"))
        throw FormatError(where +
                          ": a mirrored handle takes its partner's move (no translate, rotate_deg, "
                          "and the partner is not mirrored itself)");
      const HandleMove& partner = s.handles[k.get<size_t>()];
      m.at = e.contains("at") ? read_pair(e["at"], where + ".at")
                              : Eigen::Vector2d(line0 + reflect * (partner.at - line0));
      m.translate = reflect * partner.translate;
      m.rotate_deg = -partner.rotate_deg;
    } else {
      if (!e.contains("at")) throw FormatError(where + ": missing \"at\"");
      m.at = read_pair(e["at"], where + ".at");
    }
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
