// Internal to anamorph::io: Gaussian splats in glTF 2.0 (.glb / .gltf) with the KHR_gaussian_splatting
// extension (src/io/splat_gltf.cpp), as @playcanvas/splat-transform writes them. The file's frame is
// the PLY convention turned half a turn about Z (x, y negated), as splat-transform stores it; the reader
// turns it back, so a .glb of a capture loads like its PLY.
#pragma once

#include <filesystem>
#include <vector>

#include "anamorph/io/splat_io.h"
#include "anamorph/model/mesh.h"
#include "file_probe.h"

namespace anamorph::splat_detail {

// What a glTF file holds, from its JSON alone (the binary chunk is not read): primitives with the
// KHR_gaussian_splatting extension (splats) and primitives without it (meshes). Both false when the
// file is not glTF or its JSON does not parse (the mesh reader then says why).
struct GltfContent {
  bool splats = false;
  bool meshes = false;
};
GltfContent probe_gltf(const std::filesystem::path& path);

// Whether the first bytes look like glTF: the GLB magic, or JSON ('{') in a file named .gltf.
bool looks_like_gltf(const std::filesystem::path& path, const std::string& head);

// Reads every KHR_gaussian_splatting primitive of the file (concatenated, in file order). Throws
// FormatError naming the file and the item (accessor, attribute, buffer) at fault.
SplatCloud read_gltf(const std::filesystem::path& path, const io_detail::FileBytes& bytes,
                     SplatReadInfo* info);

// Writes `cloud` as one KHR_gaussian_splatting point primitive; `meshes` (may be empty) go in the same
// file through the mesh writer, turned like the splats so that both keep their places. Atomic.
void write_gltf(const std::filesystem::path& path, const SplatCloud& cloud,
                const std::vector<TriMesh>& meshes);

// The half turn about Z between Anamorph's (PLY) frame and a splat glTF's, for meshes that share a
// file with splats: x and y negated (its own inverse, exact).
void turn_meshes_half_z(std::vector<TriMesh>& meshes);

}  // namespace anamorph::splat_detail
