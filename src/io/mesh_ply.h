// Internal to anamorph::io (mesh half): PLY meshes read by our own code, with the header parser the
// splat readers use, so that untrusted PLY bytes never reach a third-party importer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/model/mesh.h"
#include "ply_header.h"

namespace anamorph::mesh_detail {

// Throws FormatError naming the header line at fault when `h` does not describe a mesh: a 'vertex'
// element with scalar x, y, z, and, when there is a 'face' element, an integer vertex_indices (or
// vertex_index) list in it.
void check_mesh_ply_header(const ply::Header& h, const std::filesystem::path& path);

// Reads the mesh of a PLY file whose bytes are data[0, size) and whose header is `h` (binary little
// or big endian, or ASCII). Fills what assimp's PLY path filled: positions; normals (nx ny nz,
// normalised, zero where not finite); colours (red green blue [alpha], also r g b a; integer types
// scaled by their maximum, floats as stored; alpha 1 when absent); UVs (s t, u v, texture_u
// texture_v or texture_s texture_t, as stored). Polygons are fan-triangulated; faces of fewer than 3
// corners are skipped. Other elements and properties are skipped by their size. Throws FormatError
// for truncated bodies, counts the file cannot hold, non-numeric ASCII values, face indices out of
// range, non-finite positions and files without triangles. Notes go to `warnings` (may be null):
// trailing bytes, skipped faces and elements.
std::vector<TriMesh> read_mesh_ply(const std::filesystem::path& path, const ply::Header& h,
                                   const uint8_t* data, size_t size, std::vector<std::string>* warnings);

}  // namespace anamorph::mesh_detail
