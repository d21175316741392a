// Internal to anim: the glTF 2.0 camera animation reader (gltf_camera_path.cpp).
#pragma once

#include <filesystem>
#include <string>

#include "anamorph/anim/camera_path.h"
#include "path_turn.h"

namespace anamorph::anim_detail {

// True when the bytes are a GLB container or a glTF JSON document (an "asset" object).
bool looks_like_gltf(const std::string& bytes);

// The path of the first perspective camera node that an animation moves (or the first camera node,
// a still), sampled at `fps` from t = 0 to the animation's end, turned by `turn`. Throws FormatError /
// InputError naming the file.
CameraPath read_gltf_camera_path(const std::string& bytes, const std::filesystem::path& file, double fps,
                                 const Turn& turn);

}  // namespace anamorph::anim_detail
