// The deformation field as GLSL: the one source (src/render/shaders/field.glsl, compiled into the
// library) and the per-target preambles that make it a GLSL 4.50 shader for our renderer or a GLSL ES
// 3.00 shader for WebGL2. No GL calls here: the strings are also what a web export writes.
#pragma once

#include <string>

namespace anamorph {

enum class ShaderTarget {
  kGl450,    // "#version 450 core"
  kGles300,  // "#version 300 es" with highp defaults (WebGL2)
};

enum class FieldEntry {
  kLibrary,    // the functions only (field_eval, field_polar_rotation, field_quaternion, …)
  kSplats,     // the splat transform-feedback vertex main (ANAMORPH_FIELD_SPLATS)
  kMesh,       // the mesh vertex main (ANAMORPH_FIELD_MESH)
  kCharacter,  // a skinned character mesh's vertex main (ANAMORPH_FIELD_CHARACTER)
};

// The source exactly as in src/render/shaders/field.glsl (ASCII only, no #version line).
const char* field_glsl();
// The preamble for a target: the #version line and, for ES, precision statements.
std::string shader_preamble(ShaderTarget target);
// A complete vertex shader: preamble, the entry's define, field_glsl().
std::string field_vertex_shader(ShaderTarget target, FieldEntry entry);
// A fragment shader that writes nothing useful, for linking the transform-feedback programs (ES
// requires a fragment shader in every program; the pass runs with rasterisation discarded).
std::string field_null_fragment_shader(ShaderTarget target);

}  // namespace anamorph
