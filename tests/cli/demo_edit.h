// The CLI tests' standard edit of the demo bunny: from the front (view 0,0) on a 200×200 rig, the left
// ear tip pulled 20 px to the right with the belly, the other ear, the feet and the chin pinned, so that
// the edit stays local. Written as a handle script for `edit --add-layer --view 0,0 --size 200x200`.
#pragma once

#include <Eigen/Core>
#include <fstream>
#include <string>

#include "anamorph/core/camera.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"

namespace cli_test {

inline void write_ear_pull_handles(const std::string& file) {
  using namespace anamorph;
  const Model bun = make_demo_model(false);
  const OrbitParams params = frame_model(bun, {.width = 200, .height = 200});
  const Camera cam = make_orbit_camera({0.0, 0.0}, params);
  const Eigen::Vector2d ear = cam.project(demo_feature_point("left_ear_tip").position.cast<double>() * 0.97);
  std::ofstream s(file);
  s << "{\"handles\": [{\"at\": [" << ear.x() << ", " << ear.y() << "], \"translate\": [20, 0]}";
  for (const char* pin : {"belly", "right_ear_tip", "left_foot", "right_foot", "chin"}) {
    const Eigen::Vector2d at = cam.project(demo_feature_point(pin).position.cast<double>());
    s << ", {\"at\": [" << at.x() << ", " << at.y() << "]}";
  }
  s << "]}";
}

}  // namespace cli_test
