// Internal to anamorph::io (mesh half): the mesh entry on a probed file, and the check of OFF headers
// against the file's size and content, so that truncated files and lying headers are FormatErrors
// before assimp allocates.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/model/mesh.h"
#include "file_probe.h"

namespace anamorph::mesh_detail {

// read_meshes on a file already probed: a PLY (by its magic, whatever the extension) goes to our own
// reader (mesh_ply.h); .obj/.off/.gltf/.glb to assimp; anything else is a FormatError. Reader notes
// go to `warnings` (may be null).
std::vector<TriMesh> read_meshes_probed(const io_detail::FileProbe& probe,
                                        std::vector<std::string>* warnings);

// OFF: the header's vertex and face counts must fit the file and that many data lines must follow.
void check_off_counts(const std::filesystem::path& path);

}  // namespace anamorph::mesh_detail
