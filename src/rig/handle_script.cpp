// Handle script parsing and application (see anamorph/rig/handle_script.h).
#include "anamorph/rig/handle_script.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/core/camera.h"
#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using json = nlohmann::json;  // NOLINT(readability-identifier-naming): nlohmann's own spelling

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

HandleScript parse_handle_script(const std::string& text, int width, int height, const std::string& what,
                                 const MirrorLineSource& auto_mirror_line) {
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
  std::array<Eigen::Vector2d, 2> line{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  if (has_line) {
    const json& l = j["mirror_line"];
    if (l.is_string() && l.get<std::string>() == "auto") {
      if (!auto_mirror_line)
        throw FormatError(what +
                          ": \"mirror_line\": \"auto\" needs the model (anamorph edit --add-layer, "
                          "Project.add_layer); give [[x0, y0], [x1, y1]] here");
      line = auto_mirror_line();
      if (!line[0].allFinite() || !line[1].allFinite())
        throw FormatError(what + ": the automatic mirror line is not finite");
    } else {
      if (!l.is_array() || l.size() != 2)
        throw FormatError(what + ": \"mirror_line\" must be [[x0, y0], [x1, y1]] or \"auto\"");
      line = {read_pair(l[0], what + ": mirror_line[0]"), read_pair(l[1], what + ": mirror_line[1]")};
    }
    line0 = line[0];
    line_dir = line[1] - line0;
    if (!(line_dir.norm() > 1e-9)) throw FormatError(what + ": mirror_line has two equal points");
    line_dir.normalize();
  }
  const Eigen::Matrix2d reflect = 2.0 * line_dir * line_dir.transpose() - Eigen::Matrix2d::Identity();
  HandleScript s;
  s.has_mirror_line = has_line;
  s.mirror_line = line;
  auto check_in_image = [&](const Eigen::Vector2d& p, const std::string& where) {
    if (p.x() < 0 || p.y() < 0 || p.x() > width || p.y() > height)
      throw FormatError(where + " (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) +
                        ") lies outside the " + std::to_string(width) + "x" + std::to_string(height) +
                        " image");
  };
  auto read_points = [&](const json& pj, const std::string& where, size_t min_count, bool in_image) {
    if (!pj.is_array() || pj.size() < min_count)
      throw FormatError(where + " must be an array of " + std::to_string(min_count) +
                        " or more [x, y] points");
    std::vector<Eigen::Vector2d> pts;
    for (size_t k = 0; k < pj.size(); ++k) {
      const std::string w = where + "[" + std::to_string(k) + "]";
      pts.push_back(read_pair(pj[k], w));
      if (in_image) check_in_image(pts.back(), w);
    }
    return pts;
  };
  auto read_number = [&](const json& e, const char* key, const std::string& where, double& out) {
    if (!e.contains(key)) return;
    if (!e[key].is_number()) throw FormatError(where + "." + key + " must be a number");
    out = e[key].get<double>();
    if (!std::isfinite(out)) throw FormatError(where + "." + key + " is not finite");
  };
  auto check_keys = [&](const json& e, const std::string& where, std::initializer_list<const char*> keys) {
    for (auto it = e.begin(); it != e.end(); ++it) {
      bool ok = false;
      std::string list;
      for (const char* k : keys) {
        ok |= it.key() == k;
        list += (list.empty() ? "" : ", ") + std::string(k);
      }
      if (!ok) throw FormatError(where + ": unknown key \"" + it.key() + "\" (expected " + list + ")");
    }
  };
  std::vector<int> bone_of_entry(arr.size(), -1);
  std::vector<int> handle_of_entry(arr.size(), -1);  // entry → index in s.handles (point handles)
  for (size_t i = 0; i < arr.size(); ++i) {
    const std::string where = what + ": handles[" + std::to_string(i) + "]";
    const json& e = arr[i];
    if (!e.is_object()) throw FormatError(where + " must be an object");
    const int kinds = static_cast<int>(e.contains("at") || e.contains("mirror_of")) +
                      static_cast<int>(e.contains("bone")) + static_cast<int>(e.contains("cage")) +
                      static_cast<int>(e.contains("cut"));
    if (kinds > 1) throw FormatError(where + ": give one of \"at\", \"bone\", \"cage\" or \"cut\"");
    if (e.contains("bone")) {
      check_keys(e, where, {"bone", "parent", "translate", "rotate_deg"});
      const std::vector<Eigen::Vector2d> ends = read_points(e["bone"], where + ".bone", 2, true);
      if (ends.size() != 2) throw FormatError(where + ".bone must be two points [[x0, y0], [x1, y1]]");
      BoneMove b;
      b.from = ends[0];
      b.to = ends[1];
      if ((b.to - b.from).norm() < 0.5) throw FormatError(where + ".bone is shorter than 0.5 px");
      if (e.contains("parent")) {
        if (!e["parent"].is_number_integer()) throw FormatError(where + ".parent must be an integer");
        const long long p = e["parent"].get<long long>();
        if (p < 0 || p >= static_cast<long long>(i) || bone_of_entry[static_cast<size_t>(p)] < 0)
          throw FormatError(where + ".parent " + std::to_string(p) +
                            " is not the index of an earlier bone entry");
        b.parent = bone_of_entry[static_cast<size_t>(p)];
      }
      if (e.contains("translate")) b.translate = read_pair(e["translate"], where + ".translate");
      read_number(e, "rotate_deg", where, b.rotate_deg);
      bone_of_entry[i] = static_cast<int>(s.bones.size());
      s.bones.push_back(b);
      continue;
    }
    if (e.contains("cage")) {
      check_keys(e, where, {"cage", "moves"});
      CageMove c;
      c.corners = read_points(e["cage"], where + ".cage", 3, true);
      for (size_t k = 0; k < c.corners.size(); ++k)
        for (size_t l = 0; l < k; ++l)
          if ((c.corners[k] - c.corners[l]).norm() < 0.5)
            throw FormatError(where + ".cage: corners " + std::to_string(l) + " and " + std::to_string(k) +
                              " are closer than 0.5 px");
      if (e.contains("moves")) {
        c.moves = read_points(e["moves"], where + ".moves", 0, false);
        if (c.moves.size() != c.corners.size())
          throw FormatError(where + ".moves has " + std::to_string(c.moves.size()) + " entries for " +
                            std::to_string(c.corners.size()) + " corners");
      } else {
        c.moves.assign(c.corners.size(), Eigen::Vector2d::Zero());
      }
      s.cages.push_back(std::move(c));
      continue;
    }
    if (e.contains("cut")) {
      check_keys(e, where, {"cut"});
      s.cuts.push_back({read_points(e["cut"], where + ".cut", 2, true)});
      continue;
    }
    check_keys(e, where, {"at", "translate", "rotate_deg", "mirror_of"});
    HandleMove m;
    if (e.contains("mirror_of")) {
      // The partner's mirror image: at (when not given) and translation reflected, rotation negated.
      if (!has_line) throw FormatError(where + ": \"mirror_of\" needs a \"mirror_line\"");
      const json& k = e["mirror_of"];
      if (!k.is_number_integer() || k.get<long>() < 0 || k.get<size_t>() >= i ||
          handle_of_entry[k.get<size_t>()] < 0)
        throw FormatError(where + ".mirror_of must be the index of an earlier handle (a point handle)");
      if (e.contains("translate") || e.contains("rotate_deg") || arr[k.get<size_t>()].contains("mirror_of"))
        throw FormatError(where +
                          ": a mirrored handle takes its partner's move (no translate, rotate_deg, "
                          "and the partner is not mirrored itself)");
      const HandleMove& partner = s.handles[static_cast<size_t>(handle_of_entry[k.get<size_t>()])];
      m.at = e.contains("at") ? read_pair(e["at"], where + ".at")
                              : Eigen::Vector2d(line0 + reflect * (partner.at - line0));
      m.translate = reflect * partner.translate;
      m.rotate_deg = -partner.rotate_deg;
    } else {
      if (!e.contains("at")) throw FormatError(where + ": missing \"at\" (or \"bone\", \"cage\", \"cut\")");
      m.at = read_pair(e["at"], where + ".at");
    }
    check_in_image(m.at, where + ".at");
    handle_of_entry[i] = static_cast<int>(s.handles.size());
    if (e.contains("translate")) m.translate = read_pair(e["translate"], where + ".translate");
    read_number(e, "rotate_deg", where, m.rotate_deg);
    for (size_t k = 0; k < s.handles.size(); ++k)
      if ((s.handles[k].at - m.at).norm() < 0.5)
        throw FormatError(where + " is within 0.5 px of handles[" + std::to_string(k) + "]");
    s.handles.push_back(m);
  }
  return s;
}

size_t HandleScript::handle_count() const {
  size_t n = handles.size() + bones.size();
  for (const CageMove& c : cages) n += c.corners.size();
  return n;
}

RigShapes script_shapes(const HandleScript& script) {
  RigShapes shapes;
  for (const BoneMove& b : script.bones) {
    RigBone bone;
    bone.from = b.from;
    bone.to = b.to;
    bone.parent = b.parent;
    shapes.bones.push_back(bone);
  }
  for (const CageMove& c : script.cages) {
    RigCage cage;
    cage.corners = c.corners;
    shapes.cages.push_back(std::move(cage));
  }
  for (const CutLine& c : script.cuts) shapes.cuts.push_back({c.points});
  return shapes;
}

void set_script_transforms(Rig& rig, const HandleScript& script) {
  if (rig.handles.size() != script.handle_count() || rig.bones.size() != script.bones.size() ||
      rig.cages.size() != script.cages.size())
    throw InputError("the rig has " + std::to_string(rig.handles.size()) + " handles for the script's " +
                     std::to_string(script.handle_count()));
  for (size_t i = 0; i < script.handles.size(); ++i) {
    rig.handles[i].translation = script.handles[i].translate;
    rig.handles[i].rotation = deg_to_rad(script.handles[i].rotate_deg);
  }
  for (size_t b = 0; b < script.bones.size(); ++b) {
    RigHandle& h = rig.handles[static_cast<size_t>(rig.bones[b].handle)];
    h.translation = script.bones[b].translate;
    h.rotation = deg_to_rad(script.bones[b].rotate_deg);
  }
  for (size_t c = 0; c < script.cages.size(); ++c)
    for (size_t k = 0; k < script.cages[c].moves.size(); ++k) {
      RigHandle& h = rig.handles[static_cast<size_t>(rig.cages[c].handles[k])];
      h.translation = script.cages[c].moves[k];
      h.rotation = 0.0;
    }
}

HandleScript load_handle_script(const std::filesystem::path& path, int width, int height,
                                const MirrorLineSource& auto_mirror_line) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("load_handle_script: cannot open " + path.string());
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_handle_script(ss.str(), width, height, path.string(), auto_mirror_line);
}

ScriptResult apply_handle_script(Rig& rig, const HandleScript& script, const BbwOptions& bbw) {
  ScriptResult r;
  // Which rig handles are bones' or cage corners' (a point entry only matches a point handle).
  std::vector<uint8_t> shaped(rig.handles.size(), 0);
  for (const RigBone& b : rig.bones) shaped[static_cast<size_t>(b.handle)] = 1;
  for (const RigCage& c : rig.cages)
    for (int h : c.handles) shaped[static_cast<size_t>(h)] = 1;
  std::vector<Eigen::Vector2d> fresh;
  std::vector<const HandleMove*> fresh_moves;
  for (const HandleMove& m : script.handles) {
    int found = -1;
    double best = 0.5;
    for (size_t j = 0; j < rig.handles.size(); ++j) {
      const double d = (rig.handles[j].rest - m.at).norm();
      if (!shaped[j] && d <= best) {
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
  // Bones: an existing one (both ends within 0.5 px) is updated; script bone k maps to rig bone
  // bone_index[k] (new ones are appended in order).
  RigShapes shapes;
  std::vector<int> bone_index(script.bones.size(), -1);
  std::vector<size_t> fresh_bones;
  int next_bone = static_cast<int>(rig.bones.size());
  for (size_t k = 0; k < script.bones.size(); ++k) {
    const BoneMove& b = script.bones[k];
    for (size_t e = 0; e < rig.bones.size(); ++e)
      if ((rig.bones[e].from - b.from).norm() <= 0.5 && (rig.bones[e].to - b.to).norm() <= 0.5)
        bone_index[k] = static_cast<int>(e);
    const int parent = b.parent >= 0 ? bone_index[static_cast<size_t>(b.parent)] : -1;
    if (bone_index[k] >= 0) {
      if (parent != rig.bones[static_cast<size_t>(bone_index[k])].parent)
        throw InputError("handle script: bone " + std::to_string(k) + " is the rig's bone " +
                         std::to_string(bone_index[k]) + " but with another parent");
      continue;
    }
    bone_index[k] = next_bone++;
    RigBone nb;
    nb.from = b.from;
    nb.to = b.to;
    nb.parent = parent;
    shapes.bones.push_back(nb);
    fresh_bones.push_back(k);
  }
  std::vector<int> cage_index(script.cages.size(), -1);
  std::vector<size_t> fresh_cages;
  for (size_t k = 0; k < script.cages.size(); ++k) {
    const CageMove& c = script.cages[k];
    for (size_t e = 0; e < rig.cages.size() && cage_index[k] < 0; ++e) {
      const RigCage& rc = rig.cages[e];
      bool same = rc.corners.size() == c.corners.size();
      for (size_t i = 0; same && i < c.corners.size(); ++i)
        same = (rc.corners[i] - c.corners[i]).norm() <= 0.5;
      if (same) cage_index[k] = static_cast<int>(e);
    }
    if (cage_index[k] < 0) {
      RigCage nc;
      nc.corners = c.corners;
      shapes.cages.push_back(std::move(nc));
      fresh_cages.push_back(k);
    }
  }
  for (const CutLine& c : script.cuts) {
    bool same_as_old = false;
    for (const RigCut& rc : rig.cuts) {
      bool same = rc.points.size() == c.points.size();
      for (size_t i = 0; same && i < c.points.size(); ++i) same = (rc.points[i] - c.points[i]).norm() <= 0.5;
      same_as_old |= same;
    }
    if (!same_as_old) shapes.cuts.push_back({c.points});
  }
  const size_t old_cages = rig.cages.size();
  if (!fresh.empty() || !shapes.empty()) {
    const AddedShapes added = add_shapes(rig, fresh, shapes, bbw);
    r.added = added.handles;
    for (size_t k = 0; k < added.handles.size(); ++k) {
      RigHandle& h = rig.handles[static_cast<size_t>(added.handles[k])];
      h.translation = fresh_moves[k]->translate;
      h.rotation = deg_to_rad(fresh_moves[k]->rotate_deg);
    }
    for (int b : added.bones) r.added.push_back(rig.bones[static_cast<size_t>(b)].handle);
    for (int c : added.cages)
      for (int h : rig.cages[static_cast<size_t>(c)].handles) r.added.push_back(h);
    for (size_t i = 0; i < fresh_cages.size(); ++i)
      cage_index[fresh_cages[i]] = static_cast<int>(old_cages + i);
  }
  for (size_t k = 0; k < script.bones.size(); ++k) {
    const int hj = rig.bones[static_cast<size_t>(bone_index[k])].handle;
    RigHandle& h = rig.handles[static_cast<size_t>(hj)];
    h.translation = script.bones[k].translate;
    h.rotation = deg_to_rad(script.bones[k].rotate_deg);
    if (std::find(fresh_bones.begin(), fresh_bones.end(), k) == fresh_bones.end()) r.updated.push_back(hj);
  }
  for (size_t k = 0; k < script.cages.size(); ++k) {
    const RigCage& rc = rig.cages[static_cast<size_t>(cage_index[k])];
    const bool is_new = std::find(fresh_cages.begin(), fresh_cages.end(), k) != fresh_cages.end();
    for (size_t i = 0; i < rc.handles.size(); ++i) {
      RigHandle& h = rig.handles[static_cast<size_t>(rc.handles[i])];
      h.translation = script.cages[k].moves[i];
      h.rotation = 0.0;
      if (!is_new) r.updated.push_back(rc.handles[i]);
    }
  }
  return r;
}

}  // namespace anamorph
