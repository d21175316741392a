// Triangle-mesh files: OBJ (+MTL, textures), OFF, glTF 2.0 (.gltf/.glb) through assimp; PLY (binary
// little/big endian, ASCII) by our own reader. UVs, vertex colours and the base-colour texture are
// kept; one TriMesh per material.
#pragma once

#include <filesystem>
#include <vector>

#include "anamorph/model/mesh.h"

namespace anamorph {

// Polygons are triangulated and identical vertices joined (corners with different UVs or normals stay
// split); node transforms are applied to positions and normals (glTF scenes come out placed), one
// TriMesh per mesh instance (so per material). UVs: channel 0; colours: set 0, RGBA in [0, 1];
// base colour: the material's base-colour (glTF) or diffuse (OBJ Kd, d) factor and texture, loaded
// as RGBA relative to the model's folder or decoded from the file (GLB, data URIs).
// PLY (recognised by its 'ply' magic line whatever the extension; never handed to assimp): one
// TriMesh (unnamed, as assimp left it), vertices in file order (none joined or dropped); x y z, optional
// nx ny nz (normalised), red green blue [alpha] (uchar/ushort scaled to [0, 1], floats as stored,
// alpha 1 when absent), s t / u v UVs; faces from the vertex_indices (or vertex_index) list of any
// integer type, polygons fan-triangulated; other elements and properties skipped; no texture.
// Other extensions than .obj/.ply/.off/.gltf/.glb are refused.
// Throws IoError / FormatError (missing file, parse error naming the PLY header line, no triangles,
// NaN vertices, header counts the file cannot hold, face indices out of range, ...). A texture that
// the material names but that is missing on disk is reported as a FormatError naming it.
std::vector<TriMesh> read_meshes(const std::filesystem::path& path);

// Writes atomically; the format follows the extension:
//   .obj  + <stem>.mtl + <stem>_texture[k].png beside it (Kd/d from base_color_factor, map_Kd);
//         vertex colours as the common "v x y z r g b" extension (alpha dropped)
//   .gltf + <stem>.bin + <stem>_texture[k].png beside it;  .glb: one file, textures embedded (PNG).
//         Per primitive: POSITION (with min/max), NORMAL (unit length, as glTF requires: a normal
//         off by more than 1e-3 is renormalised, a zero one replaced by the vertex's face normal, or
//         +Z for an unreferenced vertex), TEXCOORD_0 (v flipped to
//         glTF's top-left origin), COLOR_0 (RGBA float), the triangles as indices, the material's
//         baseColorFactor / baseColorTexture (metallic 0). Coordinates are written as they are,
//         under an identity node: glTF readers (three.js) take +Y as up and one unit as one metre,
//         so write a model in the Y-up frame (anamorph/model/up_axis.h) for them. The exporter
//         (assimp, which enforces JoinIdenticalVertices here) renumbers vertices: identical ones
//         are joined and unreferenced ones dropped; triangles keep their order and corners.
//   .ply  ASCII (positions, UVs as s/t, 8-bit RGBA colours; no texture)
//   .off  positions and triangles only (all meshes in one)
// Files with siblings are exported into a temporary folder and renamed into place main file last.
// Throws InputError for an empty list or an inconsistent mesh (index out of range, NaN, attribute
// row counts), FormatError for an unknown extension, IoError when the folder is not writable.
void write_meshes(const std::filesystem::path& path, const std::vector<TriMesh>& meshes);

}  // namespace anamorph
