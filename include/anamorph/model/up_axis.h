// The up axis of a model file. Anamorph works Y-up (front +Z, see docs/design.md §5); many files
// are not: scenes trained with the reference 3DGS code from COLMAP poses are usually Y-down, and CAD
// or Blender exports are often Z-up. A project records its model's up axis; the model is turned to
// Y-up when it is loaded and back to its own frame when a deformed copy is baked, so that the baked
// file lines up with the original in the user's other tools.
//
// Turning a model rotates everything that has a direction: splat centres, their rotations
// (q' = q_R ⊗ q, the stored length of q kept), SH coefficients of degree 1–3 and normals; mesh
// vertices and normals. "-y" (a half turn about X) only flips signs, so it is undone bit for bit;
// "+z" (a quarter turn) rotates the SH bands in float (to ~1e-7).
#pragma once

#include <Eigen/Core>
#include <string>

#include "anamorph/model/model.h"

namespace anamorph {

enum class UpAxis { kPlusY, kMinusY, kPlusZ };

// "+y" / "y", "-y", "+z" / "z" (case-insensitive); InputError naming the value otherwise.
UpAxis parse_up_axis(const std::string& text);
std::string up_axis_name(UpAxis up);  // "+y", "-y", "+z"
// The rotation from the file's frame to Anamorph's Y-up frame.
Eigen::Matrix3f up_axis_rotation(UpAxis up);

void to_y_up(Model& model, UpAxis up);    // after loading a file with this up axis
void from_y_up(Model& model, UpAxis up);  // before writing a model back to that frame

}  // namespace anamorph
