// Internal to anamorph::io: glTF stores vertex colours (COLOR_0) and the base-colour factor in linear
// RGB; TriMesh colours are display (sRGB) values, as OBJ's, PLY's and OFF's are and as the renderer
// draws them. The glTF writers (mesh_io.cpp, shot_gltf.cpp) and the reader convert with these (alpha
// is linear in both).
#pragma once

#include <cmath>

namespace anamorph::io_detail {

inline float srgb_to_linear(float c) {
  const double x = c;
  return static_cast<float>(x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4));
}

inline float linear_to_srgb(float c) {
  const double x = c;
  return static_cast<float>(x <= 0.0031308 ? x * 12.92 : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055);
}

}  // namespace anamorph::io_detail
