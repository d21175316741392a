// A shot: a camera path sampled at its frames, each frame's camera and the view the field is evaluated
// at (docs/design.md, "Time: camera paths and shots"). GL-free: the CLI (`anamorph shot`), the Python
// module and the studio draw these frames with DeformedRenderer, or bake them with deform_model.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/anim/camera_path.h"
#include "anamorph/core/camera.h"
#include "anamorph/field/field_view.h"
#include "anamorph/model/mesh.h"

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

// A numbered file of a shot's frame: dir / (stem + "_" + frame number zero-padded to `digits` + ext),
// e.g. frame_0120.png — the shot's own frame numbers, so a farm's chunks land side by side.
std::string shot_frame_file(const std::string& dir, const std::string& stem, int number,
                            const std::string& ext, int digits = 4);

// The per-frame mesh vertices and cameras of a baked shot: what an animated shot.glb is written from
// (the camera and its animation, the deformation as a per-frame vertex cache).
struct ShotMeshFrames {
  std::vector<int> numbers;                  // the shot's frame numbers
  std::vector<double> times;                 // seconds
  std::vector<Camera> cameras;               // each frame's camera, Y-up world
  std::vector<std::vector<TriMesh>> meshes;  // [frame][mesh]: the model's meshes as deformed, Y-up
};

}  // namespace anamorph
