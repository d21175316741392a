// Turntables and contact sheets.
#include "turntable.h"

#include <cstring>

#include "anamorph/core/error.h"
#include "anamorph/io/video_io.h"
#include "anamorph/view/deformed_renderer.h"

namespace anamorph::cli {

Image hconcat(const std::vector<Image>& images) {
  int w = 0;
  for (const auto& im : images) w += im.width;
  Image out(w, images[0].height, images[0].channels, 255);
  int ox = 0;
  for (const auto& im : images) {
    for (int y = 0; y < im.height; ++y)
      std::memcpy(out.pixel(ox, y), im.pixel(0, y), static_cast<size_t>(im.width) * im.channels);
    ox += im.width;
  }
  return out;
}

Image vconcat(const std::vector<Image>& images) {
  Image out;
  out.width = images[0].width;
  out.channels = images[0].channels;
  for (const auto& im : images) {
    out.data.insert(out.data.end(), im.data.begin(), im.data.end());
    out.height += im.height;
  }
  return out;
}

void write_turntable(Gl& gl, const ProjectSession& s, const std::string& out, const TurntableOptions& o) {
  if (o.frames < 1 || o.frames > 100000)
    throw InputError("--frames must lie in [1, 100000], got " + std::to_string(o.frames));
  if (std::abs(o.polar_deg) > 90) throw InputError("--polar must lie in [-90, 90] degrees");
  const OrbitParams params = frame_model(
      s.model,
      {.radius = o.radius, .fov_deg = o.fov_deg, .width = o.width, .height = o.height, .target = o.target});
  VideoWriter writer(out, o.fps);
  Progress progress("turntable", static_cast<size_t>(o.frames));
  const std::unique_ptr<DeformedRenderer> deformed = gl.deformed(s.model, o.field);  // one upload
  DeformedRenderer& dr = *deformed;  // the field evaluated per frame
  for (int i = 0; i < o.frames; ++i) {
    const OrbitView v{wrap_angle(deg_to_rad(o.start_azimuth_deg + 360.0 * i / o.frames)),
                      deg_to_rad(o.polar_deg)};
    const Camera cam = make_orbit_camera(v, params);
    Image frame = dr.render(s.field, v, cam).rgba;
    if (o.side_by_side) frame = hconcat({dr.render_rest(cam).rgba, frame});
    writer.add_frame(frame);
    progress.step(static_cast<size_t>(i + 1));
  }
  progress.finish();
  writer.finish();
}

Image contact_sheet(Gl& gl, const ProjectSession& s, const std::vector<OrbitView>& views, int width,
                    int height, double fov_deg, bool with_original) {
  const OrbitParams params = frame_model(s.model, {.fov_deg = fov_deg, .width = width, .height = height});
  std::vector<Image> top, bottom;
  const std::unique_ptr<DeformedRenderer> deformed = gl.deformed(s.model);
  DeformedRenderer& dr = *deformed;
  for (const auto& v : views) {
    const Camera cam = make_orbit_camera(v, params);
    bottom.push_back(dr.render(s.field, v, cam).rgba);
    if (with_original) top.push_back(dr.render_rest(cam).rgba);
  }
  if (!with_original) return hconcat(bottom);
  return vconcat({hconcat(top), hconcat(bottom)});
}

}  // namespace anamorph::cli
