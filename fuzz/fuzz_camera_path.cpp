// Fuzz target: camera path files (read_camera_path: our keyframe file, nerfstudio camera_path.json,
// SuperSplat settings/document, glTF .gltf/.glb with an animated camera; the format is told by
// content). An accepted path must give finite, rigid poses at its frames and between them, cameras
// for them, and write and read back as our keyframe file with the same number of keys.
#include <algorithm>
#include <cmath>

#include "anamorph/anim/camera_path.h"
#include "anamorph/anim/camera_path_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const auto path = fuzz::write_temp(data, size, ".json");
  fuzz::expect_clean("camera_path", [&] {
    CameraPathReadOptions options;
    options.default_target = Eigen::Vector3d(0, 0.5, 0);
    options.default_radius = 3.0;
    const CameraPath p = read_camera_path(path, options);
    const int frames = p.frame_count();
    if (frames < 1) fuzz::fail("camera_path", "an accepted path has no frames");
    for (const int f : {0, frames / 2, frames - 1}) {
      for (const double dt : {0.0, 0.37}) {
        const CameraPose pose = p.pose_at(p.frame_time(f) + dt / p.fps);
        if (!pose.eye.allFinite() || !pose.rotation.allFinite() || !std::isfinite(pose.fov_y))
          fuzz::fail("camera_path", "a pose of an accepted path is not finite");
        const double det = pose.rotation.determinant();
        if (std::abs(det - 1.0) > 1e-2) fuzz::fail("camera_path", "a pose's rotation is not rigid");
        const Camera cam = camera_at(pose, 64, 48);
        if (!cam.R.allFinite() || !cam.t.allFinite()) fuzz::fail("camera_path", "a camera is not finite");
      }
    }
    const auto again = fuzz::temp_path(".again.json");
    write_camera_path(again, p);
    const CameraPath q = read_camera_path(again, options);
    if (q.keys.size() != p.keys.size())
      fuzz::fail("camera_path", "written and read back, the key count differs");
  });
  return 0;
}
