// Model files by name: routes splat files to the splat readers/writers (anamorph/io/splat_io.h) and
// mesh files to the mesh readers (anamorph/io/mesh_io.h). The file is probed once (size, first
// bytes, PLY header parsed by our own parser) and the probe is handed to the reader, so the format
// is detected once and the file read once per load. A PLY is routed by its header: Gaussian-splat
// properties → splats; otherwise it must be a valid mesh header, else a FormatError names the line.
#include "anamorph/io/model_io.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <string>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/splat_skin.h"
#include "file_probe.h"
#include "gltf_skin.h"
#include "mesh_file_checks.h"
#include "mesh_ply.h"
#include "splat_character_ply.h"
#include "splat_gltf.h"
#include "splat_internal.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

constexpr const char* kReadable =
    "splats: .ply (3DGS / compressed), .splat, .spz, .ksplat, .sog / meta.json, .glb/.gltf "
    "(KHR_gaussian_splatting); "
    "meshes: .obj, .ply, .off, .gltf, .glb";
constexpr const char* kWritable =
    "splats: .ply, .splat, .spz, .sog / meta.json, .glb/.gltf (KHR_gaussian_splatting); meshes: .obj, .ply, "
    ".off, .gltf, .glb";

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool is_mesh_extension(const std::string& ext) {
  return ext == ".obj" || ext == ".off" || ext == ".gltf" || ext == ".glb";
}

enum class Kind { kSplats, kMeshes, kBoth };

Kind classify(const io_detail::FileProbe& probe, const std::string& ext) {
  if (ext == ".splat" || ext == ".spz" || ext == ".sog" || ext == ".ksplat") return Kind::kSplats;
  if (probe.ply) {
    if (splat_detail::is_splat_ply_header_for_routing(*probe.ply)) return Kind::kSplats;
    mesh_detail::check_mesh_ply_header(*probe.ply, probe.path);
    return Kind::kMeshes;
  }
  if (ext == ".gltf" || ext == ".glb") {  // KHR_gaussian_splatting primitives → the splat reader
    const splat_detail::GltfContent g = splat_detail::probe_gltf(probe.path);
    if (g.splats) return g.meshes ? Kind::kBoth : Kind::kSplats;
  }
  if (ext == ".ply" || is_mesh_extension(ext)) return Kind::kMeshes;  // the mesh reader says why not
  // Unknown extension: a splat file may still be recognised by its content.
  const auto* d = reinterpret_cast<const uint8_t*>(probe.head.data());
  const size_t n = probe.head.size();
  if ((n >= 2 && d[0] == 0x1f && d[1] == 0x8b) || (n >= 4 && std::memcmp(d, "NGSP", 4) == 0) ||
      (n >= 4 && std::memcmp(d, "PK\x03\x04", 4) == 0))
    return Kind::kSplats;
  if (n >= 4 && std::memcmp(d, "glTF", 4) == 0 && splat_detail::probe_gltf(probe.path).splats)
    return Kind::kSplats;  // a GLB of splats under another name (meshes need .glb / .gltf: assimp)
  throw FormatError("cannot load '" + probe.path.string() + "': unknown model format (extension '" + ext +
                    "'); supported: " + kReadable);
}

// A SOG folder (or its meta.json): splats, read by path (there is no single file to probe).
Model load_sog_folder(const fs::path& path, const SplatReadOptions& splat_options, ModelReadInfo* info) {
  ModelReadInfo local;
  ModelReadInfo& out = info ? *info : local;
  out = ModelReadInfo{};
  SplatReadInfo si;
  Model model;
  model.splats = read_splats(path, &si, splat_options);
  out.splats = true;
  out.splat_format = si.format;
  out.warnings = std::move(si.warnings);
  out.defects = si.defects;
  model.source_path = path.string();
  return model;
}

}  // namespace

Model load_model(const fs::path& path, ModelReadInfo* info) { return load_model(path, {}, info); }

Model load_model(const fs::path& path, const SplatReadOptions& splat_options, ModelReadInfo* info) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("cannot load '" + path.string() + "': no such file");
  if (is_sog_folder_path(path)) return load_sog_folder(path, splat_options, info);
  if (!fs::is_regular_file(path, ec))
    throw IoError("cannot load '" + path.string() + "': not a regular file");
  const io_detail::FileProbe probe = io_detail::probe_file(path);
  ModelReadInfo local;
  ModelReadInfo& out = info ? *info : local;
  out = ModelReadInfo{};
  Model model;
  const Kind kind = classify(probe, lower_extension(path));
  if (kind != Kind::kMeshes) {
    SplatReadInfo si;
    model.splats = splat_detail::read_splats_probed(probe, &si, splat_options);
    out.splats = true;
    out.splat_format = si.format;
    out.warnings = std::move(si.warnings);
    out.defects = si.defects;
    // Splats bound to a skeleton (anamorph bind): the skeleton and clips travel as PLY elements.
    io_detail::take_character_elements(model.splats, model.character, path);
    if (!model.character.empty() && !has_splat_skin(model.splats))
      throw FormatError(
          "cannot load '" + path.string() +
          "': it holds a skeleton but its splats have no skin_joint_0 / skin_weight_0 properties");
    if (!model.character.empty()) {
      const SkinWeights skin = splat_skin_weights(model.splats);
      const auto joints = static_cast<int>(model.character.skeleton.joints.size());
      for (Eigen::Index i = 0; i < skin.joints.rows(); ++i)
        for (int k = 0; k < 8; ++k)
          if (skin.weights(i, k) != 0.f && (skin.joints(i, k) < 0 || skin.joints(i, k) >= joints))
            throw FormatError("cannot load '" + path.string() + "': splat " + std::to_string(i) +
                              " has joint index " + std::to_string(skin.joints(i, k)) + " out of range (" +
                              std::to_string(joints) + " joints)");
    }
  }
  if (kind == Kind::kBoth) {  // a glTF with splats and meshes: the meshes share the splats' frame
    model.meshes = mesh_detail::read_meshes_probed(probe, &out.warnings);
    splat_detail::turn_meshes_half_z(model.meshes);
    out.mesh_format = lower_extension(path).substr(1);
  } else if (kind == Kind::kMeshes) {
    const std::string ext = lower_extension(path);
    if (!probe.ply && (ext == ".gltf" || ext == ".glb") && io_detail::gltf_has_skins(path)) {
      io_detail::SkinnedGltf s = io_detail::read_skinned_gltf(path);
      model.meshes = std::move(s.meshes);
      model.character = std::move(s.character);
      out.skin_weights_normalised = s.weights_normalised;
      out.warnings = std::move(s.warnings);
      if (s.weights_normalised > 0)
        out.warnings.push_back(std::to_string(s.weights_normalised) +
                               " vertices had skin weights not summing to 1 (or negative): normalised");
      out.mesh_format = ext.substr(1);
      model.source_path = path.string();
      return model;
    }
    model.meshes = mesh_detail::read_meshes_probed(probe, &out.warnings);
    out.mesh_format = probe.ply ? "ply" : lower_extension(path).substr(1);
  }
  model.source_path = path.string();
  return model;
}

void save_model(const fs::path& path, const Model& model) {
  const std::string ext = lower_extension(path);
  const std::string where = "cannot save '" + path.string() + "': ";
  const bool sog = ext == ".sog" || path.filename() == "meta.json";
  if (ext != ".ply" && ext != ".splat" && ext != ".spz" && !sog && !is_mesh_extension(ext))
    throw FormatError(where + "unknown extension '" + ext + "'; writable: " + kWritable);
  if (model.empty()) throw InputError(where + "the model is empty (no splats, no mesh triangles)");
  std::vector<TriMesh> meshes;
  for (const TriMesh& m : model.meshes)
    if (!m.empty()) meshes.push_back(m);
  const bool splats = model.has_splats(), has_meshes = !meshes.empty();
  if (splats && (ext == ".glb" || ext == ".gltf"))
    return splat_detail::write_gltf(path, model.splats, meshes);
  if (splats && has_meshes)
    throw InputError(where + "the model holds both splats (" + std::to_string(model.splats.size()) +
                     ") and meshes (" + std::to_string(meshes.size()) +
                     "); only .glb/.gltf hold both: save them to one, or to separate files");
  if (ext == ".ply") {
    if (splats && !model.character.empty() && has_splat_skin(model.splats)) {  // bound splats + skeleton
      SplatCloud bound = model.splats;
      io_detail::put_character_elements(bound, model.character);
      write_splats_ply(path, bound);
    } else if (splats)
      write_splats_ply(path, model.splats);
    else
      write_meshes(path, meshes);
    return;
  }
  if (ext == ".splat" || ext == ".spz" || sog) {
    if (!splats)
      throw InputError(where + ext +
                       " holds Gaussian splats but the model is a mesh; use .obj, .ply, "
                       ".off, .gltf or .glb");
    if (ext == ".splat")
      write_splats_dotsplat(path, model.splats);
    else if (sog)
      write_splats_sog(path, model.splats);
    else
      write_splats_spz(path, model.splats);
    return;
  }
  if (splats)
    throw InputError(where + ext + " is a mesh format but the model holds Gaussian splats (" +
                     std::to_string(model.splats.size()) + "); use .ply, .splat, .spz, .sog, .glb or .gltf");
  const bool skinned =
      !model.character.empty() &&
      std::any_of(meshes.begin(), meshes.end(), [](const TriMesh& m) { return !m.skin.empty(); });
  if (skinned && (ext == ".gltf" || ext == ".glb")) {
    io_detail::write_skinned_gltf(path, meshes, model.character);
    return;
  }
  write_meshes(path, meshes);
}

std::string save_model_drops(const fs::path& path, const Model& model) {
  const SplatCloud& c = model.splats;
  const std::string ext = lower_extension(path);
  if (ext == ".ply" || !model.has_splats()) return {};
  // glTF keeps the extra per-splat properties (as _ANAMORPH_EXTRA_ accessors), not the rest.
  const bool props_kept = ext == ".glb" || ext == ".gltf";
  const bool bound = !model.character.empty() && has_splat_skin(c);  // its skeleton needs our PLY
  if ((c.extras.empty() || props_kept) && c.extra_elements.empty() && c.ply_comments.empty() && !bound)
    return {};
  std::string what;
  const auto part = [&](const std::string& head, const std::string& list) {
    if (list.empty()) return;
    what += (what.empty() ? "" : "; ") + head + list;
  };
  std::string props, elements;
  if (!props_kept)
    for (const ExtraProperty& e : c.extras)
      props += (props.empty() ? "" : ", ") + e.name + " (" + e.type + ")";
  for (const ExtraElement& e : c.extra_elements)
    elements += (elements.empty() ? "" : ", ") + e.name + " (" + std::to_string(e.count) + " rows)";
  part("properties ", props);
  part("elements ", elements);
  if (!c.ply_comments.empty()) part(std::to_string(c.ply_comments.size()), " header comment line(s)");
  if (bound) part("", "the skeleton and clips of the bound splats");
  return "'" + path.string() +
         (props_kept ? "' keeps the extra properties but no other PLY data: dropped "
                     : "' keeps no extra PLY data: dropped ") +
         what;
}

}  // namespace anamorph
