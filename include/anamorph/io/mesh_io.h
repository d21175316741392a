// Triangle-mesh files through assimp: OBJ (+MTL, textures), PLY, OFF, glTF 2.0 (.gltf/.glb). UVs,
// vertex colours and the base-colour texture are kept; one TriMesh per material.
#pragma once

#include <filesystem>
#include <vector>

#include "anamorph/model/mesh.h"

namespace anamorph {

// Throws IoError / FormatError (missing file, parse error, no triangles, NaN vertices, ...). A texture
// that the material names but that is missing on disk is reported as a FormatError naming it.
std::vector<TriMesh> read_meshes(const std::filesystem::path& path);

// Writes atomically; the format follows the extension (.obj writes .mtl and PNG textures beside it).
void write_meshes(const std::filesystem::path& path, const std::vector<TriMesh>& meshes);

}  // namespace anamorph
