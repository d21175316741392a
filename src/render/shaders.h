// GLSL sources of the renderer (raw string literals in shaders.cpp; no files at run time).
#pragma once

namespace anamorph::shaders {

// Splats, pass 1 (compute): per sorted visible splat, EWA projection, extent, SH colour.
extern const char* const kSplatProject;
// Splats, pass 2: instanced quads (4 vertices per splat) and the Gaussian fragment.
extern const char* const kSplatVertex;
extern const char* const kSplatFragment;
// Splats, tiled alternative to pass 2 (compute): one work group per tile walks the tile's splats
// front to back and stops when the transmittance falls below 1e-4 (the reference's algorithm).
// Spliced in before compiling: "IMAGE_FORMAT" (rgba16f or rgba8) and "TILE_SIZE" (kTileSize).
constexpr int kTileSize = 8;  // px; smaller tiles waste fewer pixel evaluations on llvmpipe than 16
extern const char* const kSplatTiles;
// Splats whose geometry is on the GPU: validity/bounds and culling/depth keys (compute), a bitonic
// sort of (key, id) pairs (compute, shared memory for the steps within 1024 items), the sorted ids
// into the order buffer of pass 1.
extern const char* const kSplatKeys;
extern const char* const kSplatSort;
extern const char* const kSplatOrder;
// Meshes.
extern const char* const kMeshVertex;
extern const char* const kMeshFragment;

}  // namespace anamorph::shaders
