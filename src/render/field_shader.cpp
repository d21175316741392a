// Preambles of the field shader (see anamorph/render/field_shader.h).
#include "anamorph/render/field_shader.h"

namespace anamorph {

std::string shader_preamble(ShaderTarget target) {
  if (target == ShaderTarget::kGl450) return "#version 450 core\n";
  return "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n"
         "precision highp usampler2D;\n";
}

std::string field_vertex_shader(ShaderTarget target, FieldEntry entry) {
  std::string s = shader_preamble(target);
  if (entry == FieldEntry::kSplats) s += "#define ANAMORPH_FIELD_SPLATS 1\n";
  if (entry == FieldEntry::kMesh) s += "#define ANAMORPH_FIELD_MESH 1\n";
  if (entry == FieldEntry::kCharacter) s += "#define ANAMORPH_FIELD_CHARACTER 1\n";
  return s + field_glsl();
}

std::string field_null_fragment_shader(ShaderTarget target) {
  return shader_preamble(target) + "out vec4 o_color;\nvoid main() { o_color = vec4(0.0); }\n";
}

}  // namespace anamorph
