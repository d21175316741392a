// A shot: a camera path sampled at its frames, each frame's camera and the view the field is evaluated
// at (docs/design.md, "Time: camera paths and shots"). GL-free: the CLI (`anamorph shot`), the Python
// module and the studio draw these frames with DeformedRenderer, or bake them with deform_model.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/anim/camera_path.h"
#include "anamorph/core/camera.h"
#include "anamorph/field/field_view.h"
#include "anamorph/model/mesh.h"
#include "anamorph/model/model.h"
#include "anamorph/model/up_axis.h"

namespace anamorph {

// The view the field is evaluated at for a pose drawn through `cam` (= camera_at(pose, …)): the
// direction of the pose's eye about its target, or about `framed_target` (the model's framed target,
// frame_model) where the pose has none, with cam's eye, so that each layer's weight follows the eye
// about the layer's own target (field/field_view.h) exactly as `render -p` does for an orbit camera.
// A pose with an exact orbit view (a view key) gives that view: FieldView(v, cam.eye()) as `render -p`.
FieldView shot_field_view(const CameraPose& pose, const Camera& cam, const Eigen::Vector3d& framed_target);

struct ShotFrame {
  int number = 0;  // the shot's own frame number (0 = the path's first frame)
  double t = 0.0;  // seconds
  CameraPose pose;
  Camera camera;
  FieldView view{OrbitView{}};
};

// An inclusive range of a shot's frame numbers.
struct FrameRange {
  int first = 0;
  int last = 0;
};

// "A:B" (inclusive), "A:" (to the end), ":B", or "A" (one frame) of a shot with `frame_count` frames;
// "" is every frame. Throws InputError naming `option` for bad text or a range outside [0, count).
FrameRange parse_frame_range(const std::string& text, int frame_count,
                             const std::string& option = "--frames");

// The frames range.first … range.last of the path at width × height px. Throws InputError for a range
// outside the path's frames or a bad size.
std::vector<ShotFrame> shot_frames(const CameraPath& path, const FrameRange& range, int width, int height,
                                   const Eigen::Vector3d& framed_target);

// A shot's path as read for a model: the path, the frame size and the model's framing at that size.
struct ShotSetup {
  CameraPath path;
  int width = 400, height = 400;  // px
  OrbitParams framed;             // frame_model(model) at width × height (50°)
};
struct ShotPathOptions {
  UpAxis up = UpAxis::kPlusY;  // the project's up axis
  std::optional<int> width =
      std::nullopt;  // the frame size, px; default the path's render size, else 400 × 400
  std::optional<int> height = std::nullopt;
  std::optional<double> fps =
      std::nullopt;  // resample the path at this rate (the same duration); glTF's rate
};
// Reads the path with the model's framing as the default target and radius of view keys (and the point
// poses without a target turn about), at the size the options or the path give. Throws what
// read_camera_path throws, and InputError for a bad size or fps.
ShotSetup read_shot_path(const std::filesystem::path& file, const Model& model,
                         const ShotPathOptions& options = {});

// Digits of the frame numbers in a shot's file names: 4, more past frame 9999 (the same for every chunk
// of one shot, so that a farm's chunks sort together).
int shot_frame_digits(int frame_count);

// A numbered file of a shot's frame: dir / (stem + "_" + frame number zero-padded to `digits` + ext),
// e.g. frame_0120.png — the shot's own frame numbers, so a farm's chunks land side by side.
std::string shot_frame_file(const std::string& dir, const std::string& stem, int number,
                            const std::string& ext, int digits = 4);

}  // namespace anamorph
