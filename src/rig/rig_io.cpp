// Rig JSON files (see anamorph/rig/rig_io.h).
#include "anamorph/rig/rig_io.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using json = nlohmann::json;  // NOLINT(readability-identifier-naming): nlohmann's own spelling
constexpr int kVersion = 1;

json flatd(const Eigen::Ref<const Eigen::MatrixXd>& m) {  // row-major
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) a.push_back(m(r, c));
  return a;
}
json flati(const Eigen::MatrixX3i& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < 3; ++c) a.push_back(m(r, c));
  return a;
}

struct Reader {
  std::string what;
  [[noreturn]] void fail(const std::string& m) const { throw FormatError(what + ": " + m); }

  const json& field(const json& j, const char* key) const {
    if (!j.is_object()) fail(std::string("expected an object holding \"") + key + "\"");
    auto it = j.find(key);
    if (it == j.end()) fail(std::string("missing field \"") + key + "\"");
    return *it;
  }
  double num(const json& j, const char* name) const {
    if (!j.is_number()) fail(std::string("\"") + name + "\" must be a number (NaN is written as null)");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(std::string("\"") + name + "\" is not finite");
    return v;
  }
  int integer(const json& j, const char* name) const {
    if (!j.is_number_integer()) fail(std::string("\"") + name + "\" must be an integer");
    const auto v = j.get<int64_t>();
    if (v < INT32_MIN || v > INT32_MAX) fail(std::string("\"") + name + "\" out of range");
    return static_cast<int>(v);
  }
  // A flat numeric array of a multiple of `cols` values, as a rows × cols matrix.
  Eigen::MatrixXd matrix(const json& j, const char* name, Eigen::Index cols, Eigen::Index rows = -1) const {
    if (!j.is_array()) fail(std::string("\"") + name + "\" must be an array");
    const auto n = static_cast<Eigen::Index>(j.size());
    if (n % cols != 0)
      fail(std::string("\"") + name + "\" has " + std::to_string(n) + " values, not a multiple of " +
           std::to_string(cols));
    if (rows >= 0 && n != rows * cols)
      fail(std::string("\"") + name + "\" has " + std::to_string(n) + " values, expected " +
           std::to_string(rows * cols));
    Eigen::MatrixXd m(n / cols, cols);
    for (Eigen::Index k = 0; k < n; ++k) m(k / cols, k % cols) = num(j[static_cast<size_t>(k)], name);
    return m;
  }
  Eigen::MatrixX3i triangles(const json& j, const char* name) const {
    if (!j.is_array() || j.size() % 3 != 0)
      fail(std::string("\"") + name + "\" must be an array of index triples");
    Eigen::MatrixX3i m(static_cast<Eigen::Index>(j.size() / 3), 3);
    for (size_t k = 0; k < j.size(); ++k)
      m(static_cast<Eigen::Index>(k / 3), static_cast<Eigen::Index>(k % 3)) = integer(j[k], name);
    return m;
  }
  Eigen::Vector2d vec2(const json& j, const char* name) const {
    return matrix(j, name, 2, 1).row(0).transpose();
  }
};

}  // namespace

std::string rig_to_json(const Rig& rig, const std::string& model_path) {
  json j;
  j["format"] = "anamorph-rig";
  j["version"] = kVersion;
  j["view"] = {{"azimuth", rig.view.azimuth}, {"polar", rig.view.polar}};
  const OrbitParams& c = rig.camera;
  j["camera"] = {{"target", {c.target.x(), c.target.y(), c.target.z()}},
                 {"radius", c.radius},
                 {"fov_y", c.fov_y},
                 {"width", c.width},
                 {"height", c.height}};
  j["model"] = model_path;
  const MeshOptions& mo = rig.mesh_options;
  j["mesh_options"] = {{"min_angle_deg", mo.min_angle_deg},
                       {"max_area_px2", mo.max_area_px2},
                       {"skirt_margin_px", mo.skirt_margin_px},
                       {"max_vertices", mo.max_vertices}};
  json outlines = json::array();
  for (const Outline& o : rig.silhouette.outlines) {
    json oj;
    oj["hole"] = o.hole;
    oj["points"] = flatd(o.points);
    outlines.push_back(oj);
  }
  json seeds = json::array();
  for (const Eigen::Vector2d& p : rig.silhouette.hole_seeds) {
    seeds.push_back(p.x());
    seeds.push_back(p.y());
  }
  j["silhouette"] = {{"outlines", outlines}, {"hole_seeds", seeds}};
  if (!rig.silhouette.region.empty()) {  // written only when set: files without one stay as they were
    const SilhouetteRegion& rg = rig.silhouette.region;
    json ro = json::array();
    for (const Outline& o : rg.outlines) ro.push_back({{"hole", o.hole}, {"points", flatd(o.points)}});
    json rj = {{"kind", rg.kind}, {"outlines", ro}};
    if (rg.kind == "pick") rj["pick"] = {rg.pick.x(), rg.pick.y()};
    j["silhouette"]["region"] = rj;
  }
  const RigMesh& m = rig.mesh;
  j["mesh"] = {{"vertices", flatd(m.vertices)},
               {"triangles", flati(m.triangles)},
               {"skirt_points", flatd(m.skirt_points)},
               {"skirt_triangles", flati(m.skirt_triangles)},
               {"skirt_box", flatd(m.skirt_box.transpose())}};
  json handles = json::array();
  for (const RigHandle& h : rig.handles)
    handles.push_back({{"rest", {h.rest.x(), h.rest.y()}},
                       {"vertex", h.vertex},
                       {"translation", {h.translation.x(), h.translation.y()}},
                       {"rotation", h.rotation}});
  j["handles"] = handles;
  // Bones, cages and cuts: written only when present (files without them stay as they were).
  auto points_json = [](const std::vector<Eigen::Vector2d>& pts) {
    json a = json::array();
    for (const Eigen::Vector2d& p : pts) {
      a.push_back(p.x());
      a.push_back(p.y());
    }
    return a;
  };
  if (!rig.bones.empty()) {
    json bones = json::array();
    for (const RigBone& b : rig.bones)
      bones.push_back({{"from", {b.from.x(), b.from.y()}},
                       {"to", {b.to.x(), b.to.y()}},
                       {"handle", b.handle},
                       {"parent", b.parent}});
    j["bones"] = bones;
  }
  if (!rig.cages.empty()) {
    json cages = json::array();
    for (const RigCage& cage : rig.cages)
      cages.push_back({{"corners", points_json(cage.corners)}, {"handles", cage.handles}});
    j["cages"] = cages;
  }
  if (!rig.cuts.empty()) {
    json cuts = json::array();
    for (const RigCut& cut : rig.cuts) cuts.push_back({{"points", points_json(cut.points)}});
    j["cuts"] = cuts;
  }
  j["weights"] = flatd(rig.weights);
  return j.dump(1);
}

Rig rig_from_json(const std::string& text, const std::string& what, std::string* model_path) {
  Reader r{what};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    r.fail(std::string("not valid JSON: ") + e.what());
  }
  try {
    const json& fmt = r.field(j, "format");
    if (!fmt.is_string() || fmt.get<std::string>() != "anamorph-rig")
      r.fail("\"format\" is not \"anamorph-rig\"");
    const int version = r.integer(r.field(j, "version"), "version");
    if (version != kVersion)
      r.fail("unsupported version " + std::to_string(version) + " (this build reads " +
             std::to_string(kVersion) + ")");
    Rig rig;
    const json& view = r.field(j, "view");
    rig.view.azimuth = r.num(r.field(view, "azimuth"), "view.azimuth");
    rig.view.polar = r.num(r.field(view, "polar"), "view.polar");
    const json& cam = r.field(j, "camera");
    rig.camera.target = r.matrix(r.field(cam, "target"), "camera.target", 3, 1).row(0).transpose();
    rig.camera.radius = r.num(r.field(cam, "radius"), "camera.radius");
    rig.camera.fov_y = r.num(r.field(cam, "fov_y"), "camera.fov_y");
    rig.camera.width = r.integer(r.field(cam, "width"), "camera.width");
    rig.camera.height = r.integer(r.field(cam, "height"), "camera.height");
    if (rig.camera.width <= 0 || rig.camera.height <= 0 || rig.camera.width > 65536 ||
        rig.camera.height > 65536)
      r.fail("camera image size " + std::to_string(rig.camera.width) + "x" +
             std::to_string(rig.camera.height) + " out of range");
    if (model_path) {
      auto it = j.find("model");
      *model_path = (it != j.end() && it->is_string()) ? it->get<std::string>() : std::string();
    }
    const json& mo = r.field(j, "mesh_options");
    rig.mesh_options.min_angle_deg = r.num(r.field(mo, "min_angle_deg"), "mesh_options.min_angle_deg");
    rig.mesh_options.max_area_px2 = r.num(r.field(mo, "max_area_px2"), "mesh_options.max_area_px2");
    rig.mesh_options.skirt_margin_px = r.num(r.field(mo, "skirt_margin_px"), "mesh_options.skirt_margin_px");
    rig.mesh_options.max_vertices = r.integer(r.field(mo, "max_vertices"), "mesh_options.max_vertices");
    const json& sil = r.field(j, "silhouette");
    rig.silhouette.width = rig.camera.width;
    rig.silhouette.height = rig.camera.height;
    const json& outlines = r.field(sil, "outlines");
    if (!outlines.is_array()) r.fail("\"silhouette.outlines\" must be an array");
    for (const json& o : outlines) {
      Outline out;
      const json& hole = r.field(o, "hole");
      if (!hole.is_boolean()) r.fail("\"silhouette.outlines[].hole\" must be a boolean");
      out.hole = hole.get<bool>();
      out.points = r.matrix(r.field(o, "points"), "silhouette.outlines[].points", 2);
      rig.silhouette.outlines.push_back(std::move(out));
    }
    const Eigen::MatrixXd seeds = r.matrix(r.field(sil, "hole_seeds"), "silhouette.hole_seeds", 2);
    for (Eigen::Index k = 0; k < seeds.rows(); ++k)
      rig.silhouette.hole_seeds.emplace_back(seeds(k, 0), seeds(k, 1));
    if (sil.contains("region")) {
      const json& rj = sil["region"];
      SilhouetteRegion& rg = rig.silhouette.region;
      const json& kind = r.field(rj, "kind");
      if (!kind.is_string() || (kind != "polygon" && kind != "mask" && kind != "pick"))
        r.fail("\"silhouette.region.kind\" must be \"polygon\", \"mask\" or \"pick\"");
      rg.kind = kind.get<std::string>();
      const json& ro = r.field(rj, "outlines");
      if (!ro.is_array() || ro.empty()) r.fail("\"silhouette.region.outlines\" must be a non-empty array");
      for (const json& o : ro) {
        Outline out;
        const json& hole = r.field(o, "hole");
        if (!hole.is_boolean()) r.fail("\"silhouette.region.outlines[].hole\" must be a boolean");
        out.hole = hole.get<bool>();
        out.points = r.matrix(r.field(o, "points"), "silhouette.region.outlines[].points", 2);
        if (out.points.rows() < 3) r.fail("a region outline has fewer than 3 points");
        rg.outlines.push_back(std::move(out));
      }
      if (rg.kind == "pick") rg.pick = r.vec2(r.field(rj, "pick"), "silhouette.region.pick");
    }
    const json& mesh = r.field(j, "mesh");
    rig.mesh.vertices = r.matrix(r.field(mesh, "vertices"), "mesh.vertices", 2);
    rig.mesh.triangles = r.triangles(r.field(mesh, "triangles"), "mesh.triangles");
    rig.mesh.skirt_points = r.matrix(r.field(mesh, "skirt_points"), "mesh.skirt_points", 2);
    rig.mesh.skirt_triangles = r.triangles(r.field(mesh, "skirt_triangles"), "mesh.skirt_triangles");
    rig.mesh.skirt_box = r.matrix(r.field(mesh, "skirt_box"), "mesh.skirt_box", 4, 1).row(0).transpose();
    const json& handles = r.field(j, "handles");
    if (!handles.is_array()) r.fail("\"handles\" must be an array");
    for (const json& hj : handles) {
      RigHandle h;
      h.rest = r.vec2(r.field(hj, "rest"), "handles[].rest");
      h.vertex = r.integer(r.field(hj, "vertex"), "handles[].vertex");
      h.translation = r.vec2(r.field(hj, "translation"), "handles[].translation");
      h.rotation = r.num(r.field(hj, "rotation"), "handles[].rotation");
      rig.handles.push_back(h);
    }
    auto points_of = [&](const json& pj, const char* name) {
      const Eigen::MatrixXd m = r.matrix(pj, name, 2);
      std::vector<Eigen::Vector2d> pts;
      for (Eigen::Index k = 0; k < m.rows(); ++k) pts.emplace_back(m(k, 0), m(k, 1));
      return pts;
    };
    if (j.contains("bones")) {
      const json& bones = j["bones"];
      if (!bones.is_array()) r.fail("\"bones\" must be an array");
      for (const json& bj : bones) {
        RigBone b;
        b.from = r.vec2(r.field(bj, "from"), "bones[].from");
        b.to = r.vec2(r.field(bj, "to"), "bones[].to");
        b.handle = r.integer(r.field(bj, "handle"), "bones[].handle");
        b.parent = r.integer(r.field(bj, "parent"), "bones[].parent");
        rig.bones.push_back(b);
      }
    }
    if (j.contains("cages")) {
      const json& cages = j["cages"];
      if (!cages.is_array()) r.fail("\"cages\" must be an array");
      for (const json& cj : cages) {
        RigCage c;
        c.corners = points_of(r.field(cj, "corners"), "cages[].corners");
        const json& hs = r.field(cj, "handles");
        if (!hs.is_array()) r.fail("\"cages[].handles\" must be an array");
        for (const json& h : hs) c.handles.push_back(r.integer(h, "cages[].handles[]"));
        rig.cages.push_back(std::move(c));
      }
    }
    if (j.contains("cuts")) {
      const json& cuts = j["cuts"];
      if (!cuts.is_array()) r.fail("\"cuts\" must be an array");
      for (const json& cj : cuts) rig.cuts.push_back({points_of(r.field(cj, "points"), "cuts[].points")});
    }
    const auto nh = static_cast<Eigen::Index>(rig.handles.size());
    if (nh == 0) {
      const json& w = r.field(j, "weights");
      if (!w.is_array() || !w.empty()) r.fail("\"weights\" must be empty when there are no handles");
      rig.weights.resize(rig.mesh.vertices.rows(), 0);
    } else {
      rig.weights = r.matrix(r.field(j, "weights"), "weights", nh, rig.mesh.vertices.rows());
    }
    validate_rig(rig, what);
    return rig;
  } catch (const json::exception& e) {
    r.fail(std::string("malformed rig: ") + e.what());
  }
}

void save_rig(const std::filesystem::path& path, const Rig& rig, const std::string& model_path) {
  validate_rig(rig, "save_rig");
  const std::string text = rig_to_json(rig, model_path);
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw IoError("save_rig: cannot write " + tmp.string());
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.close();
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw IoError("save_rig: writing " + tmp.string() + " failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw IoError("save_rig: cannot rename onto " + path.string());
  }
}

Rig load_rig(const std::filesystem::path& path, std::string* model_path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("load_rig: cannot open " + path.string());
  std::ostringstream ss;
  ss << f.rdbuf();
  return rig_from_json(ss.str(), path.string(), model_path);
}

}  // namespace anamorph
