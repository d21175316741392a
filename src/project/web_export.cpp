// The web export: the field's tables as a versioned binary + JSON manifest, the model, the player and
// its third-party runtime, written as one folder that appears complete or not at all.
#include "anamorph/project/web_export.h"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <system_error>

#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/field/view_triangulation.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/model/up_axis.h"

namespace anamorph {

namespace fs = std::filesystem;
using nlohmann::json;

static_assert(std::endian::native == std::endian::little, "field.bin is written as the host's bytes");

namespace {

constexpr const char* kMarker = "anamorph-export.json";

// The player's files in the source tree (web/src) and the third-party files in web/node_modules,
// with their place in the export.
struct RuntimeFile {
  const char* from;  // relative to the runtime folder (web/)
  const char* to;    // relative to the export
};
constexpr RuntimeFile kRuntimeFiles[] = {
    {"src/index.html", "index.html"},
    {"src/anamorph-field.js", "anamorph-field.js"},
    {"src/anamorph-player.js", "anamorph-player.js"},
    {"src/anamorph-views.js", "anamorph-views.js"},
    {"node_modules/three/build/three.module.js", "vendor/three/three.module.js"},
    {"node_modules/three/build/three.core.js", "vendor/three/three.core.js"},
    {"node_modules/three/examples/jsm/postprocessing/Pass.js", "vendor/three/addons/postprocessing/Pass.js"},
    {"node_modules/three/examples/jsm/controls/OrbitControls.js",
     "vendor/three/addons/controls/OrbitControls.js"},
    {"node_modules/three/examples/jsm/loaders/GLTFLoader.js", "vendor/three/addons/loaders/GLTFLoader.js"},
    {"node_modules/three/examples/jsm/utils/BufferGeometryUtils.js",
     "vendor/three/addons/utils/BufferGeometryUtils.js"},
    {"node_modules/three/LICENSE", "vendor/three/LICENSE"},
    {"node_modules/@sparkjsdev/spark/dist/spark.module.js", "vendor/spark/spark.module.js"},
    {"node_modules/@sparkjsdev/spark/LICENSE", "vendor/spark/LICENSE"},
};

void put_u32(std::string& out, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);
  out.append(b, 4);
}

template <class T>
void put_array(std::string& out, const std::vector<T>& v) {
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

json view_json(const OrbitView& v) {
  return {{"azimuth_deg", rad_to_deg(v.azimuth)}, {"polar_deg", rad_to_deg(v.polar)}};
}

// A turn layer's view law for the page (anamorph-views.js's turnAngles); its part, pivot and axes are in
// the tables. Limits in radians, as turn_angles takes them.
json turn_json(const TurnLayer& t) {
  return {{"gain_azimuth", t.gain_azimuth},   {"gain_elevation", t.gain_elevation},
          {"min_azimuth", t.min_azimuth},     {"max_azimuth", t.max_azimuth},
          {"min_elevation", t.min_elevation}, {"max_elevation", t.max_elevation},
          {"fixed_axis", t.axis.has_value()}, {"always_on", t.always_on}};
}

json orbit_json(const OrbitParams& p) {
  return {{"target", {p.target.x(), p.target.y(), p.target.z()}},
          {"radius", p.radius},
          {"fov_deg", rad_to_deg(p.fov_y)},
          {"width", p.width},
          {"height", p.height}};
}

// A unique sibling of `path` (same folder, so that the final rename does not cross file systems).
fs::path sibling(const fs::path& path, const char* tag) {
  static std::mt19937_64 rng{std::random_device{}()};
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  return dir / ("." + path.filename().string() + tag + std::to_string(::getpid()) + "-" +
                std::to_string(rng() % 1000000000));
}

void copy_runtime_file(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_directories(to.parent_path(), ec);
  if (ec) throw IoError("cannot create folder '" + to.parent_path().string() + "': " + ec.message());
  if (!fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec) || ec)
    throw IoError("cannot copy '" + from.string() + "' to '" + to.string() + "': " + ec.message());
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw IoError("cannot write '" + path.string() + "'");
}

// Refuses out_dir unless it is absent, or (with force) an empty folder or an earlier export.
void check_destination(const fs::path& out_dir, bool force) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(out_dir, ec);
  if (!fs::exists(st)) return;
  if (!fs::is_directory(st))
    throw InputError("-o: '" + out_dir.string() + "' exists and is not a folder; not replacing it");
  if (!force)
    throw InputError("-o: '" + out_dir.string() + "' exists (pass --force to replace an earlier export)");
  const bool empty = fs::is_empty(out_dir, ec);
  if (!empty && !fs::exists(out_dir / kMarker))
    throw InputError("-o: '" + out_dir.string() + "' is not an Anamorph web export (no " + kMarker +
                     "); --force replaces only an export, never another folder");
}

// The VDG blend's key-view triangulation (field/view_triangulation.h) as the page needs it to compute
// DeformationField::weights: the distinct unit directions (canonical order) then the virtual ones, the
// hull's faces, each virtual direction's shares, and per triangulated view (the enabled layers' views,
// then the automatic and the set identity views, as DeformationField builds it) its layer (-1 for an
// identity view) and distinct direction. The page redoes face_weights on these in double precision.
json vdg_json(const DeformationField& field) {
  std::vector<Eigen::Vector3d> dirs;
  std::vector<int> layer_of;
  json target = nullptr;  // the first enabled layer's target (null: none, the orbit view as given)
  for (size_t i = 0; i < field.layer_count(); ++i)
    if (field.layer(i).enabled) {
      const auto& t = field.layer(i).target;
      if (layer_of.empty() && t) target = {t->x(), t->y(), t->z()};
      dirs.push_back(orbit_direction(field.layer(i).view));
      layer_of.push_back(static_cast<int>(i));
    }
  for (const auto* views : {&field.vdg_auto_identity_views(), &field.vdg_identity_views()})
    for (const OrbitView& v : *views) {
      dirs.push_back(orbit_direction(v));
      layer_of.push_back(-1);
    }
  const ViewTriangulation tri(dirs);
  const size_t real = tri.distinct_count(), all = real + tri.virtual_count();
  json directions = json::array(), faces = json::array(), shares = json::array(), inputs = json::array();
  for (size_t k = 0; k < all; ++k) {
    const Eigen::Vector3d& d = tri.direction(k);
    directions.push_back({d.x(), d.y(), d.z()});
  }
  for (size_t f = 0; f < tri.face_count(); ++f) faces.push_back(tri.face(f));
  // As ViewTriangulation: a virtual direction's weight goes in equal shares to the real views it
  // shares a face with (all of them when none).
  for (size_t j = real; j < all; ++j) {
    std::set<int> near;
    for (size_t f = 0; f < tri.face_count(); ++f) {
      const std::vector<int>& c = tri.face(f);
      if (std::find(c.begin(), c.end(), static_cast<int>(j)) != c.end())
        for (int k : c)
          if (k < static_cast<int>(real)) near.insert(k);
    }
    if (near.empty())
      for (size_t k = 0; k < real; ++k) near.insert(static_cast<int>(k));
    json s = json::array();
    for (int k : near) s.push_back({k, 1.0 / static_cast<double>(near.size())});
    shares.push_back(s);
  }
  // Each view's distinct direction: the first one within ViewTriangulation's 1e-9 rad.
  for (size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Vector3d u = dirs[i].normalized();
    int group = -1;
    for (size_t k = 0; k < real && group < 0; ++k)
      if (std::atan2(u.cross(tri.direction(k)).norm(), u.dot(tri.direction(k))) < 1e-9)
        group = static_cast<int>(k);
    inputs.push_back({{"layer", layer_of[i]}, {"group", group}});
  }
  const char* mode = real == 0                            ? "empty"
                     : real == 1                          ? "single"
                     : real == 2 && tri.face_count() == 0 ? "antipodal"
                                                          : "faces";
  return {{"target", target}, {"mode", mode},     {"directions", directions}, {"real", real},
          {"faces", faces},   {"shares", shares}, {"views", inputs}};
}

// field.json's "model". Splats: .spz stores them in its RUB axes, (x, -y, -z) of the model's frame
// (io/splat_io.h), and Spark keeps them as stored: flip_yz tells the page to turn them back.
// Meshes: the triangle count lets the page check the file (GLB writing joins identical vertices).
json model_json(const WebModelInfo& m) {
  const bool glb = m.file.ends_with(".glb");
  if (glb) return {{"file", m.file}, {"kind", "mesh"}, {"vertices", m.vertices}, {"triangles", m.triangles}};
  return {{"file", m.file}, {"kind", "splats"}, {"splats", m.splats}, {"flip_yz", m.file.ends_with(".spz")}};
}

// A 4×4 matrix as three.js's Matrix4.fromArray takes it (column-major).
json column_major(const Eigen::Matrix4d& m) {
  json a = json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) a.push_back(m(r, c));
  return a;
}

// Whether every vertex of the model's meshes has S_g = I (within CharacterMeshDeformer's 1e-9) at the
// skinning matrices `skinning`: such a group is evaluated without conjugation, as in C++.
bool identity_on_meshes(const std::vector<TriMesh>& meshes, const std::vector<Eigen::Matrix4d>& skinning) {
  for (const TriMesh& m : meshes) {
    if (m.skin.empty()) continue;
    for (Eigen::Index v = 0; v < m.vertices.rows(); ++v)
      if ((blend_vertex_transform(m.skin, v, skinning) - Eigen::Matrix<double, 3, 4>::Identity())
              .cwiseAbs()
              .maxCoeff() > 1e-9)
        return false;
  }
  return true;
}

// field.json's "character": the joints and clips, and per layer group (consecutive layers with one
// authoring pose and anchor, CharacterField::groups) its layer range, its anchor joint, the anchor's
// joint → model matrix at the authoring pose G_a(t_g) (column-major) and every joint's skinning matrix
// at that pose K_j(t_g) = joint_world · inverse_bind (its top 3 rows, row-major: 12 numbers per joint).
json character_json(const CharacterField& cf, const std::vector<TriMesh>& meshes) {
  const Character& c = cf.character();
  json joints = json::array(), parents = json::array(), clips = json::array(), groups = json::array();
  for (const Joint& j : c.skeleton.joints) {
    joints.push_back(j.name);
    parents.push_back(j.parent);
  }
  for (const Clip& clip : c.clips) clips.push_back({{"name", clip.name}, {"duration", clip.duration()}});
  for (const CharacterField::Group& g : cf.groups()) {
    json skinning = json::array();
    for (const Eigen::Matrix4d& k : g.authored.skinning)
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 4; ++q) skinning.push_back(k(r, q));
    const CharacterTime& t = g.binding.authored;
    groups.push_back(
        {{"first", g.first},
         {"count", g.count},
         {"anchor", g.anchor},
         {"pose",
          {{"clip", t.is_rest() ? json(nullptr) : json(c.clips[static_cast<size_t>(t.clip)].name)},
           {"time", t.is_rest() ? 0.0 : t.time}}},
         {"identity", identity_on_meshes(meshes, g.authored.skinning)},
         {"anchor_world", column_major(g.authored.joint_world[static_cast<size_t>(g.anchor)])},
         {"skinning", skinning}});
  }
  return {{"joints", joints}, {"parents", parents}, {"clips", clips}, {"groups", groups}};
}

// three.js skins with four influences per vertex (JOINTS_0 / WEIGHTS_0 only).
void check_web_skin(const std::vector<TriMesh>& meshes, const std::string& model_path) {
  for (const TriMesh& m : meshes) {
    if (m.skin.empty()) continue;
    for (Eigen::Index v = 0; v < m.skin.weights.rows(); ++v)
      if ((m.skin.weights.row(v).rightCols<4>().array() != 0.f).any())
        throw InputError(
            "model '" + model_path + "': vertex " + std::to_string(v) + " of mesh '" + m.name +
            "' has more than 4 joint influences; the web player (three.js) skins with at most 4");
  }
}

}  // namespace

std::string web_field_binary(const FieldGpuData& d) {
  std::string out;
  out.reserve(32 + d.bytes());
  out.append("ANMFIELD", 8);
  put_u32(out, kWebFieldVersion);
  put_u32(out, static_cast<uint32_t>(d.width));
  put_u32(out, static_cast<uint32_t>(d.layer_rows()));
  put_u32(out, static_cast<uint32_t>(d.uint_rows()));
  put_u32(out, static_cast<uint32_t>(d.tri_rows()));
  put_u32(out, 0);  // reserved: the tables start at byte 32
  put_array(out, d.layers);
  put_array(out, d.uints);
  put_array(out, d.tri_rest);
  put_array(out, d.tri_map);
  return out;
}

// A shot's frames as the page flies them: three.js's camera looks down its −z with y up, i.e. our
// camera's (OpenCV) axes turned half a turn about x; its orientation is camera → world.
json shot_json(const WebShot& shot) {
  json frames = json::array();
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (const ShotFrame& f : shot.frames) {
    const Eigen::Vector3d eye = f.camera.eye();
    const Eigen::Quaterniond q(Eigen::Matrix3d(f.camera.R.transpose() * flip));
    const double fov_deg = rad_to_deg(f.pose.fov_y);
    frames.push_back({{"n", f.number},
                      {"t", f.t},
                      {"eye", {eye.x(), eye.y(), eye.z()}},
                      {"quaternion", {q.x(), q.y(), q.z(), q.w()}},
                      {"fov_deg", fov_deg}});
  }
  return {{"source", shot.source}, {"fps", shot.fps}, {"frames", frames}};
}

std::string web_field_manifest(const Project& project, const DeformationField& field, const FieldGpuData& d,
                               const OrbitParams& framing, const WebModelInfo& model, const WebShot* shot,
                               const CharacterField* character, const std::vector<TriMesh>* meshes) {
  const size_t layers_at = 32, uints_at = layers_at + 4 * d.layers.size();
  const size_t rest_at = uints_at + 4 * d.uints.size(), map_at = rest_at + 4 * d.tri_rest.size();
  const bool vdg = field.options().mode == BlendMode::kVdg;
  json layers = json::array();
  for (size_t i = 0; i < project.layers.size(); ++i) {
    const ProjectLayer& l = project.layers[i];
    const bool geodesic = l.basis.kind == BasisKind::kGeodesic;
    layers.push_back({{"name", l.name},
                      {"enabled", l.enabled},
                      {"view", view_json(l.rig.view)},
                      {"basis",
                       {{"kind", geodesic ? "geodesic" : "separable"},
                        {"sigma_azimuth", basis_sigma_from_width_deg(l.basis.width_azimuth_deg)},
                        {"sigma_polar", basis_sigma_from_width_deg(l.basis.width_polar_deg)},
                        {"width_azimuth_deg", l.basis.width_azimuth_deg},
                        {"width_polar_deg", l.basis.width_polar_deg}}},
                      {"camera", orbit_json(l.rig.camera)},
                      {"triangles", d.info[i].tri_count}});
    if (i < field.layer_count() && field.layer(i).turn)
      layers.back()["turn"] = turn_json(*field.layer(i).turn);
  }
  json m = {
      {"format", "anamorph-web-field"},
      {"version", kWebFieldVersion},
      {"binary", "field.bin"},
      {"bytes", 32 + d.bytes()},
      {"tables",
       {{"width", d.width},
        {"width_log2", d.width_log2},
        {"layer_rows", d.layer_rows()},
        {"uint_rows", d.uint_rows()},
        {"tri_rows", d.tri_rows()},
        {"offsets", {{"layers", layers_at}, {"uints", uints_at}, {"tri_rest", rest_at}, {"tri_map", map_at}}},
        {"texels",
         {{"layers", d.layers.size() / 4}, {"uints", d.uints.size()}, {"tri", d.tri_rest.size() / 4}}},
        {"cell_px", d.cell_px}}},
      {"shader", "field.glsl"},
      {"blend", vdg ? "vdg" : "composition"},
      {"weight_cutoff", field.options().weight_cutoff},
      {"max_active", kFieldGpuMaxActive},
      {"model", model_json(model)},
      {"framing", orbit_json(framing)},
      {"layers", layers}};
  if (vdg) m["vdg"] = vdg_json(field);
  if (shot != nullptr) m["shot"] = shot_json(*shot);
  if (character != nullptr)
    m["character"] = character_json(*character, meshes ? *meshes : std::vector<TriMesh>{});
  return m.dump(1) + "\n";
}

WebExportResult export_web(const fs::path& out_dir, const WebExportInputs& in, const WebExportOptions& o) {
  if (out_dir.empty()) throw InputError("-o: an output folder is needed");
  check_destination(out_dir, o.force);
  if (in.field_glsl.empty()) throw InputError("export-web: no field shader source");
  for (const RuntimeFile& f : kRuntimeFiles)
    if (!fs::exists(in.runtime_dir / f.from))
      throw InputError(
          "export-web: the web runtime file '" + (in.runtime_dir / f.from).string() +
          "' is missing (run `npm ci` in the web/ folder of the source tree, or pass --web-dir)");

  // The project and its model: missing or changed models are refused (the layers were rigged on it).
  const Project project = load_project(in.project_path);
  const std::string model_path = resolve_model_path(project, in.project_path);
  if (!is_builtin_model(model_path) && !fs::exists(model_path))
    throw InputError("project '" + in.project_path.string() + "': its model '" + model_path + "' is missing");
  if (!model_matches_checksum(project, in.project_path))
    throw InputError("project '" + in.project_path.string() + "': its model '" + model_path +
                     "' changed since the project was made (checksum differs from " + project.model_checksum +
                     "); the layers would not fit it");
  Model model = load_model_or_builtin(model_path);
  to_y_up(model, project.up);
  const bool mesh = model.has_meshes();
  if (mesh && model.has_splats())
    throw InputError("project '" + in.project_path.string() + "': the model '" + model_path +
                     "' has both splats and meshes; the web player shows one kind");
  if (!mesh && !model.has_splats())
    throw InputError("project '" + in.project_path.string() + "': the model has no splats and no mesh");
  const size_t n = model.splats.size();
  if (!mesh && n > o.max_splats)
    throw InputError("model '" + model_path + "' has " + std::to_string(n) +
                     " splats; WebGL2 textures hold at most " + std::to_string(o.max_splats) +
                     " (2048 x 2048 x 256 texels, Spark's packed layout)");

  const DeformationField field = build_field(project);
  // A skinned character: the glb keeps its skeleton, weights and clips, and the page runs each layer
  // group in bind space before three.js's skinning (docs/web.md, "Characters").
  std::optional<CharacterField> character;
  const bool skinned =
      mesh && !model.character.empty() &&
      std::any_of(model.meshes.begin(), model.meshes.end(), [](const TriMesh& t) { return !t.skin.empty(); });
  if (skinned) {
    check_web_skin(model.meshes, model_path);
    character.emplace(field, model.character, layer_bindings(project, model.character));
    if (character->group_count() > kWebMaxLayerGroups)
      throw InputError(
          "project '" + in.project_path.string() + "': " + std::to_string(character->group_count()) +
          " layer groups (runs of layers with one pose and anchor) on the character; the web player "
          "takes at most " +
          std::to_string(kWebMaxLayerGroups));
    const size_t joints = model.character.skeleton.joints.size();
    if (3 * joints > static_cast<size_t>(o.max_texture_size))
      throw InputError("model '" + model_path + "': " + std::to_string(joints) +
                       " joints; the web player's pose texture holds at most " +
                       std::to_string(o.max_texture_size / 3));
  }
  FieldGpuOptions go;
  go.width = o.max_texture_size;
  const FieldGpuData data = pack_field_gpu(field, go);
  const int rows = std::max({data.layer_rows(), data.uint_rows(), data.tri_rows()});
  if (rows > o.max_texture_size)
    throw InputError("project '" + in.project_path.string() + "': the field's tables need " +
                     std::to_string(rows) + " rows of " + std::to_string(data.width) +
                     " texels; WebGL2 guarantees textures of at most " + std::to_string(o.max_texture_size) +
                     " x " + std::to_string(o.max_texture_size));
  const OrbitParams framing = frame_model(model, {.width = o.width, .height = o.height});
  // A camera path: all its frames at the canvas size, as `anamorph shot --size` draws them.
  std::optional<WebShot> shot;
  if (!o.camera_path.empty()) {
    ShotPathOptions po{.up = project.up, .width = o.width, .height = o.height};
    const ShotSetup setup = read_shot_path(o.camera_path, model, po);
    const int count = setup.path.frame_count();
    shot = WebShot{
        .source = o.camera_path.filename().string(),
        .fps = setup.path.fps,
        .frames = shot_frames(setup.path, {0, count - 1}, setup.width, setup.height, setup.framed.target)};
  }

  // Splats: SPZ (the default) is the compact one, about a tenth of the PLY's size; Spark reads both.
  // Meshes: one .glb (the --format applies to splats only), with normals for three.js's lit material.
  const bool spz = !mesh && o.format == WebModelFormat::kSpz;
  const bool sog = !mesh && o.format == WebModelFormat::kSog;
  WebModelInfo info;
  info.file = mesh ? "model.glb" : spz ? "model.spz" : sog ? "model.sog" : "model.ply";
  info.splats = n;
  for (TriMesh& m : model.meshes) {
    if (m.normals.rows() != m.vertices.rows()) m.normals = compute_vertex_normals(m);
    info.vertices += static_cast<size_t>(m.vertices.rows());
    info.triangles += static_cast<size_t>(m.faces.rows());
  }
  const std::string& model_file = info.file;
  if (spz) check_spz_capacity(out_dir / model_file, n, model.splats.sh_degree);

  WebExportResult result;
  result.splats = n;
  result.layers = project.layers.size();
  const fs::path tmp = sibling(out_dir, ".tmp-");
  std::error_code ec;
  fs::create_directories(tmp, ec);
  if (ec) throw IoError("cannot create folder '" + tmp.string() + "': " + ec.message());
  try {
    for (const RuntimeFile& f : kRuntimeFiles) {
      copy_runtime_file(in.runtime_dir / f.from, tmp / f.to);
      result.files.emplace_back(f.to);
    }
    const std::string bin = web_field_binary(data);
    result.field_bytes = bin.size();
    write_bytes(tmp / "field.bin", bin);
    write_bytes(tmp / "field.json",
                web_field_manifest(project, field, data, framing, info, shot ? &*shot : nullptr,
                                   character ? &*character : nullptr, &model.meshes));
    write_bytes(tmp / "field.glsl", in.field_glsl);
    if (skinned)
      save_model(tmp / model_file, model);  // the skinned glTF writer: joints, weights, inverse binds, clips
    else if (mesh)
      write_meshes(tmp / model_file, model.meshes);
    else if (spz)
      write_splats_spz(tmp / model_file, model.splats);
    else if (sog)
      write_splats_sog(tmp / model_file, model.splats);
    else {
      // The viewer's PLY is the standard layout: what a trainer's file kept beside the splats (extra
      // properties, other elements, comments) stays out of it.
      SplatCloud& c = model.splats;
      c.extras.clear();
      c.ply_comments.clear();
      c.extra_elements.clear();
      c.extra_elements_before = 0;
      write_splats_ply(tmp / model_file, c);
    }
    const json marker = {{"format", "anamorph-web-export"},
                         {"version", kWebFieldVersion},
                         {"project", fs::absolute(in.project_path).lexically_normal().string()}};
    write_bytes(tmp / kMarker, marker.dump(1) + "\n");
    for (const std::string& f : {std::string("field.bin"), std::string("field.json"),
                                 std::string("field.glsl"), model_file, std::string(kMarker)})
      result.files.push_back(f);

    // Into place: an earlier export is moved aside first and removed only once the new one is there.
    fs::path old;
    if (fs::exists(out_dir)) {
      old = sibling(out_dir, ".old-");
      fs::rename(out_dir, old);
    }
    fs::rename(tmp, out_dir, ec);
    if (ec) {
      if (!old.empty()) fs::rename(old, out_dir);
      throw IoError("cannot rename '" + tmp.string() + "' to '" + out_dir.string() + "': " + ec.message());
    }
    if (!old.empty()) fs::remove_all(old, ec);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  return result;
}

}  // namespace anamorph
