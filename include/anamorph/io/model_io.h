// Loading and saving whole models by file name: the format is chosen from the file's content (magic
// bytes, PLY header) and, for writing, from its extension. Everything a file holds that the Model
// has a place for is kept.
//
//   splats: .ply (Inria 3DGS layout; PlayCanvas compressed.ply read-only), .splat, .spz (read-only)
//   meshes: .obj (+ .mtl + textures), .ply (faces), .off, .gltf, .glb
#pragma once

#include <filesystem>

#include "anamorph/io/splat_io.h"
#include "anamorph/model/model.h"

namespace anamorph {

// Throws IoError (cannot open) or FormatError (malformed; message names the file and the problem).
// Splat files are read with splat_options; splat_info (if not null) receives the reader's format,
// warnings and bad-value counts (left default for meshes).
Model load_model(const std::filesystem::path& path, const SplatReadOptions& splat_options = {},
                 SplatReadInfo* splat_info = nullptr);

// Writes atomically (temporary file in the same folder, then rename). A splat model goes to .ply or
// .splat; a mesh model to .obj/.ply/.off/.gltf/.glb. Throws InputError when the model does not fit
// the format (splats to .obj, ...).
void save_model(const std::filesystem::path& path, const Model& model);

}  // namespace anamorph
