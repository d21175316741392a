// Internal to anamorph::io: skinned, animated glTF 2.0 (.gltf/.glb) read and written with tinygltf
// (kept inside gltf_skin.cpp). A glTF file with skins goes through here, every other glTF through
// assimp as before (mesh_io.cpp); load_model and save_model route (model_io.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/model/mesh.h"
#include "anamorph/model/skeleton.h"

namespace anamorph::io_detail {

// A skinned glTF as the Model takes it: meshes in bind space (skinned ones carry TriMesh::skin),
// the one skeleton of the file (the union of every skin's joints and their ancestor nodes, parents
// first) and its clips (one per animation).
struct SkinnedGltf {
  std::vector<TriMesh> meshes;
  Character character;
  size_t weights_normalised = 0;      // vertices whose weights were repaired (not summing to 1, ...)
  std::vector<std::string> warnings;  // what was dropped (morph targets, channels on non-joints, ...)
};

// Whether a .gltf/.glb file declares at least one skin: a look at its JSON (the GLB's JSON chunk), no
// buffers read. False for anything it cannot tell (the regular reader then reports what is wrong).
bool gltf_has_skins(const std::filesystem::path& path);

// Throws FormatError naming the file and the item: a joint index out of range, a singular or
// non-finite inverse bind matrix, keyframe times not strictly increasing, accessors outside their
// buffers, a node hierarchy that is not a forest, ... Weights not summing to 1 (or negative) are
// normalised and counted in weights_normalised.
SkinnedGltf read_skinned_gltf(const std::filesystem::path& path);
// The same from memory (`binary`: GLB, else JSON); external files resolve against `base_dir`.
SkinnedGltf read_skinned_gltf_memory(const uint8_t* data, size_t size, bool binary,
                                     const std::filesystem::path& name,
                                     const std::filesystem::path& base_dir);

// Writes meshes (bind space) with the character's skeleton as one skin, its inverse binds and clips,
// atomically: .glb (one file, textures embedded as PNG) or .gltf (buffers and textures embedded as
// data URIs, so one file too). Vertices are written as they are (no joining), floats bit for bit.
// Throws InputError for a mesh whose skin does not fit (rows, joint indices) and IoError when the
// folder is not writable.
void write_skinned_gltf(const std::filesystem::path& path, const std::vector<TriMesh>& meshes,
                        const Character& character);

}  // namespace anamorph::io_detail
