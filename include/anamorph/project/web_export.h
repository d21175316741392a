// The web export (`anamorph export-web`): a self-contained folder that any static web server can serve,
// in which the view-dependent field stays live in a browser. The page runs the one GLSL source of the
// field (render/shaders/field.glsl) inside Spark, a three.js Gaussian-splat renderer, as a per-splat
// modifier; Spark depth-sorts the splats after its modifiers run, i.e. by their deformed centres. A mesh
// model runs the same source in a three.js material's vertex stage (positions and cofactor normals).
//
// The folder (written to a temporary next to it and renamed into place, so it is complete or absent):
//   index.html            the player page (orbit/zoom, a button per layer's key view, "original" toggle)
//   anamorph-field.js     the ES module: loads the field and the model (a Spark SplatMesh or a glTF mesh)
//   anamorph-views.js     which layers act at a view and their weights (composition and VDG), as C++
//   anamorph-player.js    the page's own script
//   field.glsl            the field's GLSL source, exactly as the desktop renderer compiles it
//   field.json            the manifest (below); field.bin the tables (below)
//   model.spz | model.ply the model, Y-up, as the project's layers were authored on it: Niantic .spz
//   | model.glb           (version 3, the default: compact, quantised as io/splat_io.h says) or PLY;
//                         a mesh model as one binary glTF (normals included), for three.js's GLTFLoader
//   vendor/               three.js and Spark, copied from web/node_modules (with their licences)
//   anamorph-export.json  marks the folder as an export (so --force only ever replaces an export)
//
// field.bin, version 1 (little-endian): "ANMFIELD", u32 version, u32 width, u32 layer_rows,
// u32 uint_rows, u32 tri_rows, u32 0 (32 bytes in all), then the four tables of
// anamorph/field/field_gpu_data.h in this order, each width × rows texels: layers (RGBA32F), uints (R32UI),
// tri_rest (RGBA32F), tri_map (RGBA32F). field.json ("format": "anamorph-web-field", "version": 1) names the
// binary, its size and the tables' offsets, the blend mode, the weight cutoff, the page's framing (orbit
// target, radius, vertical fov, size) and per layer its name, enabled flag, key view (degrees), the basis
// (kind, σ_θ, σ_η: B = exp(−σ_θ Δθ² − σ_η Δη²), or exp(−σ_θ angle²) for the geodesic kind) and the
// rig's own orbit camera (whose target B_k is measured about), and for a turn layer "turn" (its gains,
// limits in radians, fixed_axis, always_on: what the page needs for the drive angles); "model" (file, kind
// "splats" with the count and flip_yz for SPZ's axes, or "mesh" with vertex and triangle counts); for the VDG
// blend, "vdg": the key-view triangulation (directions, hull faces, virtual directions' shares, each view's
// layer); with a camera path (WebExportOptions::camera_path), "shot": its source file, fps and every frame's
// camera for the page's play button and scrubber — per frame its number n, time t (s), eye (world,
// Y-up), quaternion [x, y, z, w] (the camera's orientation in three.js's camera axes: x right, y up,
// looking down −z) and vertical fov_deg, the cameras `anamorph shot` draws for the same path and size.
// A model with a character (a skinned mesh, model/skeleton.h) is written as a skinned model.glb (joints,
// weights, inverse binds, clips) and field.json gets "character": "joints" (names), "parents", "clips"
// (name, duration) and "groups", per layer group of CharacterField (consecutive layers with one authoring
// pose and anchor): "first", "count" (its layers), "anchor" (joint index), "pose" (clip name or null for
// the rest pose, time), "identity" (the pose is the bind pose for every vertex: no conjugation),
// "anchor_world" (the anchor's joint → model matrix at the pose, 16 numbers column-major) and "skinning"
// (every joint's skinning matrix at the pose, its top 3 rows row-major, 12 numbers per joint). The page
// runs each group in bind space before three.js's skinning (docs/design.md §27).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/field_gpu_data.h"
#include "anamorph/model/model.h"
#include "anamorph/project/project.h"
#include "anamorph/project/shot.h"

namespace anamorph {

constexpr int kWebFieldVersion = 1;
// WebGL2 guarantees textures of 2048 × 2048 and 256 array layers (MAX_TEXTURE_SIZE,
// MAX_ARRAY_TEXTURE_LAYERS).
constexpr int kWebMaxTextureSize = 2048;
// A character's layer groups the page takes (anamorph-field.js's MAX_GROUPS).
constexpr size_t kWebMaxLayerGroups = 16;
// Spark keeps splats in 2048 × 2048 layers of a 2D array texture: the guaranteed WebGL2 limit.
constexpr size_t kWebMaxSplats = size_t{2048} * 2048 * 256;

// Splat models in the export: SPZ (compact), PLY (full precision) or SOG (PlayCanvas, the bundled
// .sog). Spark reads all three; SOG, like PLY, keeps the model's axes.
enum class WebModelFormat { kPly, kSpz, kSog };

struct WebExportOptions {
  bool force = false;  // replace an existing export (never any other folder)
  WebModelFormat format = WebModelFormat::kSpz;
  int width = 800, height = 800;              // the page's canvas (the framing of `render`), px
  size_t max_splats = kWebMaxSplats;          // refuse bigger models (InputError naming the limit)
  int max_texture_size = kWebMaxTextureSize;  // the field tables' width and most rows
  // A camera path (any format anim/camera_path_io.h reads; empty: none): the page gets a play button
  // and a scrubber that fly its camera along the path's frames at the canvas size, field live.
  std::filesystem::path camera_path;
};

// A shot's frames for the page (field.json's "shot").
struct WebShot {
  std::string source;  // the path file's name
  double fps = 24.0;
  std::vector<ShotFrame> frames;
};

// What the export needs besides the project. field_glsl: the shader source (render/field_shader.h's
// field_glsl(), passed in so that this library stays free of the renderer). runtime_dir: the web/
// folder of the source tree (web/src and web/node_modules after `npm ci`).
struct WebExportInputs {
  std::filesystem::path project_path;
  std::string field_glsl;
  std::filesystem::path runtime_dir;
};

struct WebExportResult {
  size_t splats = 0;
  size_t layers = 0;
  size_t field_bytes = 0;          // field.bin
  std::vector<std::string> files;  // relative paths written
};

// Loads the project, checks its model (InputError when it is missing or its checksum differs from the
// project's), and writes the export to out_dir. InputError for an existing out_dir without force, a
// non-export folder even with force, a model with both splats and meshes, a skin with more than 4
// influences on a vertex (three.js skins with 4), a character with more than kWebMaxLayerGroups layer
// groups or too many joints for the pose texture (3 texels each), a splat model beyond
// options.max_splats or field tables beyond options.max_texture_size (both name the limit), a missing
// runtime (names `npm ci`).
WebExportResult export_web(const std::filesystem::path& out_dir, const WebExportInputs& inputs,
                           const WebExportOptions& options = {});

// The field tables as field.bin's bytes (the layout above).
std::string web_field_binary(const FieldGpuData& data);
// The model file of an export: splats (model.spz / model.ply) or meshes (model.glb).
struct WebModelInfo {
  std::string file;
  size_t splats = 0;
  size_t vertices = 0, triangles = 0;  // meshes, all of them together
};
// field.json's text for a project, its field's packed tables, the framing of the page, the model's
// file and, where not null, a shot and the field on the model's character (with the model's meshes,
// whose skins tell which layer groups are authored at the bind pose).
std::string web_field_manifest(const Project& project, const DeformationField& field,
                               const FieldGpuData& data, const OrbitParams& framing,
                               const WebModelInfo& model, const WebShot* shot = nullptr,
                               const CharacterField* character = nullptr,
                               const std::vector<TriMesh>* meshes = nullptr);

}  // namespace anamorph
