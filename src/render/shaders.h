// GLSL sources of the renderer (raw string literals in shaders.cpp; no files at run time).
#pragma once

namespace anamorph::shaders {

// Splats, pass 1 (compute): per sorted visible splat, EWA projection, extent, SH colour.
extern const char* const kSplatProject;
// Splats, pass 2: instanced quads (4 vertices per splat) and the Gaussian fragment.
extern const char* const kSplatVertex;
extern const char* const kSplatFragment;
// Meshes.
extern const char* const kMeshVertex;
extern const char* const kMeshFragment;

}  // namespace anamorph::shaders
