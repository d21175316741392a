// Shot frames: cameras and field views along a camera path (see anamorph/project/shot.h).
#include "anamorph/project/shot.h"

#include <cstdio>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

FieldView shot_field_view(const CameraPose& pose, const Camera& cam, const Eigen::Vector3d& framed_target) {
  if (pose.orbit_view) return FieldView(*pose.orbit_view, cam.eye());
  const Eigen::Vector3d about = pose.target ? *pose.target : framed_target;
  const Eigen::Vector3d d = pose.eye - about;
  // The eye on the point it turns about: the direction it looks from (against its view axis).
  const OrbitView v = d.norm() > 1e-12 * std::max(1.0, pose.eye.norm())
                          ? orbit_view_of(d)
                          : orbit_view_of(-pose.rotation.row(2).transpose());
  return FieldView(v, cam.eye());
}

namespace {
bool parse_int(const std::string& s, int* out) {
  if (s.empty() || s.size() > 9) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  *out = std::stoi(s);
  return true;
}
}  // namespace

FrameRange parse_frame_range(const std::string& text, int frame_count, const std::string& option) {
  const std::string all = "0:" + std::to_string(frame_count - 1);
  if (frame_count < 1) throw InputError(option + ": the shot has no frames");
  if (text.empty()) return {0, frame_count - 1};
  const size_t colon = text.find(':');
  FrameRange r{0, frame_count - 1};
  bool ok = true;
  if (colon == std::string::npos) {
    ok = parse_int(text, &r.first);
    r.last = r.first;
  } else {
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    if (!a.empty()) ok = ok && parse_int(a, &r.first);
    if (!b.empty()) ok = ok && parse_int(b, &r.last);
  }
  if (!ok)
    throw InputError(option + " '" + text + "': expected FIRST:LAST (inclusive frame numbers, e.g. " + all +
                     ")");
  if (r.first > r.last || r.last >= frame_count)
    throw InputError(option + " " + text + ": outside the shot's frames " + all);
  return r;
}

std::vector<ShotFrame> shot_frames(const CameraPath& path, const FrameRange& range, int width, int height,
                                   const Eigen::Vector3d& framed_target) {
  const int count = path.frame_count();
  if (range.first < 0 || range.first > range.last || range.last >= count)
    throw InputError("shot: frames " + std::to_string(range.first) + ":" + std::to_string(range.last) +
                     " are outside the path's frames 0:" + std::to_string(count - 1));
  std::vector<ShotFrame> frames;
  frames.reserve(static_cast<size_t>(range.last - range.first + 1));
  for (int i = range.first; i <= range.last; ++i) {
    const double t = path.frame_time(i);
    const CameraPose pose = path.pose_at(t);
    const Camera cam = camera_at(pose, width, height);
    frames.push_back({.number = i,
                      .t = t,
                      .pose = pose,
                      .camera = cam,
                      .view = shot_field_view(pose, cam, framed_target)});
  }
  return frames;
}

std::string shot_frame_file(const std::string& dir, const std::string& stem, int number,
                            const std::string& ext, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%0*d", digits, number);
  std::string d = dir;
  if (!d.empty() && d.back() != '/') d += '/';
  return d + stem + "_" + buf + ext;
}

}  // namespace anamorph
