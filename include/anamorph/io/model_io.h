// Loading and saving whole models by file name: the format is chosen from the file's content (magic
// bytes, PLY header) and, for writing, from its extension. Everything a file holds that the Model
// has a place for is kept.
//
//   splats: .ply (Inria 3DGS layout; PlayCanvas compressed.ply read-only), .splat, .spz (version 3),
//           .ksplat (read-only)
//           .glb / .gltf with KHR_gaussian_splatting (meshes in the same file too)
//   meshes: .obj (+ .mtl + textures), .ply (faces), .off, .gltf, .glb
//   skinned characters: .gltf, .glb with skins (skeleton, weights, clips: Model::character)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/io/splat_io.h"
#include "anamorph/model/model.h"

namespace anamorph {

// What a load noticed besides the model.
struct ModelReadInfo {
  bool splats = false;                           // which reader ran
  SplatFormat splat_format = SplatFormat::kPly;  // when splats
  std::string mesh_format;                       // when meshes: "ply", "obj", "off", "gltf", "glb"
  std::vector<std::string> warnings;             // trailing bytes, skipped elements, bad values, ...
  SplatDefects defects;                          // when splats: bad values as found, per kind
  size_t skin_weights_normalised = 0;  // skinned glTF: vertices whose weights did not sum to 1 (repaired)
};

// Throws IoError (cannot open) or FormatError (malformed; message names the file and the problem).
// A PLY is routed by its header, parsed by our own parser before any reader sees the file: splat
// properties → the splat readers; otherwise it must be a mesh header (vertex x y z, faces as an
// integer vertex_indices list), else a FormatError names the header line at fault. PLY meshes are
// read by our own reader, never by a third-party importer. A glTF with skins is read with its skeleton,
// skin weights (meshes in bind space) and animations into Model::character (tinygltf); one without, as
// before (assimp). Splat files are read with splat_options
// (bad values repaired unless kept: anamorph/model/splat_validity.h).
Model load_model(const std::filesystem::path& path, const SplatReadOptions& splat_options = {},
                 ModelReadInfo* info = nullptr);

// `info` (may be null) is filled from the same read: no second pass.
Model load_model(const std::filesystem::path& path, ModelReadInfo* info);  // default splat options

// Writes atomically (temporary file in the same folder, then rename). A splat model goes to .ply,
// .splat or .spz (version 3 with the default SpzWriteOptions); a mesh model to
// .obj/.ply/.off/.gltf/.glb; a model with a character and skinned meshes to .gltf/.glb keeps its skeleton,
// weights, inverse binds and clips (other mesh formats get the bind-pose mesh). Throws InputError when
// the model does not fit the format (splats to
// .obj, ...).
void save_model(const std::filesystem::path& path, const Model& model);

// What save_model(path, model) would drop of the splats' extra data (SplatCloud::extras, the other
// PLY elements and header comments): only .ply keeps them. One line naming them ("'out.spz' keeps
// no extra PLY data: dropped properties label (int), mask (uchar); elements camera (2 rows)"), or
// "" when nothing is dropped.
std::string save_model_drops(const std::filesystem::path& path, const Model& model);

}  // namespace anamorph
