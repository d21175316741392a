// Model files by name: routes splat files to the splat readers/writers (anamorph/io/splat_io.h) and
// mesh files to assimp (anamorph/io/mesh_io.h). A .ply is routed by its header (is_splat_ply):
// Gaussian-splat properties → splats, otherwise a mesh.
#include "anamorph/io/model_io.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <string>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/splat_io.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

constexpr const char* kReadable =
    "splats: .ply (3DGS / compressed), .splat, .spz; meshes: .obj, .ply, .off, .gltf, .glb";
constexpr const char* kWritable = "splats: .ply, .splat; meshes: .obj, .ply, .off, .gltf, .glb";

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool is_mesh_extension(const std::string& ext) {
  return ext == ".obj" || ext == ".off" || ext == ".gltf" || ext == ".glb";
}

bool starts_with_ply(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  return in.gcount() == 4 && magic[0] == 'p' && magic[1] == 'l' && magic[2] == 'y' &&
         (magic[3] == '\n' || magic[3] == '\r');
}

enum class Kind { kSplats, kMeshes };

Kind classify(const fs::path& path, const std::string& ext) {
  if (ext == ".splat" || ext == ".spz") return Kind::kSplats;
  if (ext == ".ply") return is_splat_ply(path) ? Kind::kSplats : Kind::kMeshes;
  if (is_mesh_extension(ext)) return Kind::kMeshes;
  // Unknown extension: a PLY or a splat file may still be recognised by its content.
  if (starts_with_ply(path)) return is_splat_ply(path) ? Kind::kSplats : Kind::kMeshes;
  try {
    detect_splat_format(path);
    return Kind::kSplats;
  } catch (const FormatError&) {
  }
  throw FormatError("cannot load '" + path.string() + "': unknown model format (extension '" + ext +
                    "'); supported: " + kReadable);
}

}  // namespace

Model load_model(const fs::path& path, const SplatReadOptions& splat_options, SplatReadInfo* splat_info) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("cannot load '" + path.string() + "': no such file");
  if (!fs::is_regular_file(path, ec)) throw IoError("cannot load '" + path.string() + "': not a regular file");
  Model model;
  if (classify(path, lower_extension(path)) == Kind::kSplats) model.splats = read_splats(path, splat_info, splat_options);
  else model.meshes = read_meshes(path);
  model.source_path = path.string();
  return model;
}

void save_model(const fs::path& path, const Model& model) {
  const std::string ext = lower_extension(path);
  const std::string where = "cannot save '" + path.string() + "': ";
  if (ext == ".spz")
    throw FormatError(where + ".spz is read-only here; writable: " + std::string(kWritable));
  if (ext != ".ply" && ext != ".splat" && !is_mesh_extension(ext))
    throw FormatError(where + "unknown extension '" + ext + "'; writable: " + kWritable);
  if (model.empty()) throw InputError(where + "the model is empty (no splats, no mesh triangles)");
  std::vector<TriMesh> meshes;
  for (const TriMesh& m : model.meshes)
    if (!m.empty()) meshes.push_back(m);
  const bool splats = model.has_splats(), has_meshes = !meshes.empty();
  if (splats && has_meshes)
    throw InputError(where + "the model holds both splats (" + std::to_string(model.splats.size()) +
                     ") and meshes (" + std::to_string(meshes.size()) +
                     "); a file holds one kind: save them to separate files");
  if (ext == ".ply") {
    if (splats) write_splats_ply(path, model.splats);
    else write_meshes(path, meshes);
    return;
  }
  if (ext == ".splat") {
    if (!splats)
      throw InputError(where + ".splat holds Gaussian splats but the model is a mesh; use .obj, .ply, "
                       ".off, .gltf or .glb");
    write_splats_dotsplat(path, model.splats);
    return;
  }
  if (splats)
    throw InputError(where + ext + " is a mesh format but the model holds Gaussian splats (" +
                     std::to_string(model.splats.size()) + "); use .ply or .splat");
  write_meshes(path, meshes);
}

}  // namespace anamorph
