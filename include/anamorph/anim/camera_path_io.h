// Reading and writing camera paths (docs/shots.md has each format's conventions):
// - nerfstudio `camera_path.json` (one key per frame, OpenGL camera axes),
// - SuperSplat: the viewer's `settings.json` (animTracks[]) and a project's document.json (poseSets[]),
// - glTF 2.0 (.gltf / .glb): an animated camera node, sampled once per frame,
// - our own keyframe file {"fps": F, "keys": [...]} (look-at keys and orbit-view keys).
// The format is told by the file's content, not its name. Coordinates in the file are in the frame of
// the scene's model file; `up` turns them to Anamorph's Y-up frame as the model is turned (model/up_axis.h).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>

#include "anamorph/anim/camera_path.h"
#include "anamorph/model/up_axis.h"

namespace anamorph {

enum class CameraPathFormat { kAnamorph, kNerfstudio, kSuperSplatSettings, kSuperSplatDocument, kGltf };
const char* camera_path_format_name(CameraPathFormat format);  // "anamorph", "nerfstudio", ...

struct CameraPathReadOptions {
  UpAxis up = UpAxis::kPlusY;  // the scene's up axis (the project's)
  // Where an orbit-view key has no target / radius: the model's framed orbit (frame_model), Y-up. A
  // view key without either and no default here is an InputError.
  std::optional<Eigen::Vector3d> default_target = std::nullopt;
  std::optional<double> default_radius = std::nullopt;
  double gltf_fps = 24.0;  // glTF has no frame rate: its animation is sampled at this rate
};

// The format of a camera path file from its content; FormatError naming the file when none fits.
CameraPathFormat detect_camera_path_format(const std::filesystem::path& file);

// Reads and validates a camera path. Throws IoError when the file cannot be read, FormatError /
// InputError naming the file and the frame or key for malformed content (no frames, a non-finite or
// non-rigid camera matrix, fov outside (0, 180), times not increasing, an unknown format).
CameraPath read_camera_path(const std::filesystem::path& file, const CameraPathReadOptions& options = {});

// Our keyframe file: one look-at key per path key ({"t", "position", "target", "up", "fov"}; a key
// without a target looks 1 unit ahead), the fps, frames and render size; coordinates turned back to the
// frame of `up`. Written to a temporary and renamed.
std::string camera_path_json(const CameraPath& path, UpAxis up = UpAxis::kPlusY);
void write_camera_path(const std::filesystem::path& file, const CameraPath& path, UpAxis up = UpAxis::kPlusY);

// A nerfstudio camera_path.json: the path sampled at each of its frames, width × height px.
std::string nerfstudio_camera_path_json(const CameraPath& path, int width, int height,
                                        UpAxis up = UpAxis::kPlusY);
void write_nerfstudio_camera_path(const std::filesystem::path& file, const CameraPath& path, int width,
                                  int height, UpAxis up = UpAxis::kPlusY);

}  // namespace anamorph
