// Internal to anamorph::io (mesh half): cheap checks of PLY/OFF headers against the file's size and
// content, so that truncated files and lying headers are FormatErrors before assimp allocates.
#pragma once

#include <cstdint>
#include <filesystem>

namespace anamorph::mesh_detail {

// OFF: the header's vertex and face counts must fit the file and that many data lines must follow.
void check_off_counts(const std::filesystem::path& path);
// PLY: element counts × the smallest possible row must fit in the body.
void check_ply_counts(const std::filesystem::path& path, uintmax_t file_size);

}  // namespace anamorph::mesh_detail
