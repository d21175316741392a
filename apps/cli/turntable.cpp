// Turntables and contact sheets.
#include "turntable.h"

#include <cstdio>
#include <cstring>

#include "anamorph/anim/skinning.h"
#include "anamorph/core/error.h"
#include "anamorph/io/shot_gltf.h"
#include "anamorph/io/video_io.h"
#include "anamorph/project/pipeline.h"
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

namespace {

void check_turntable_options(const TurntableOptions& o) {
  if (o.frames < 1 || o.frames > 100000)
    throw InputError("--frames must lie in [1, 100000], got " + std::to_string(o.frames));
  if (std::abs(o.polar_deg) > 90) throw InputError("--polar must lie in [-90, 90] degrees");
}

OrbitParams turntable_params(const ProjectSession& s, const TurntableOptions& o) {
  return frame_model(
      s.model,
      {.radius = o.radius, .fov_deg = o.fov_deg, .width = o.width, .height = o.height, .target = o.target});
}

// Frame i's view: the azimuth steps 360° / frames from --start, at --polar.
OrbitView turntable_view(const TurntableOptions& o, int i) {
  return {wrap_angle(deg_to_rad(o.start_azimuth_deg + 360.0 * i / o.frames)), deg_to_rad(o.polar_deg)};
}

}  // namespace

void write_turntable(Gl& gl, const ProjectSession& s, const std::string& out, const TurntableOptions& o) {
  check_turntable_options(o);
  const OrbitParams params = turntable_params(s, o);
  VideoWriter writer(out, o.fps);
  Progress progress("turntable", static_cast<size_t>(o.frames));
  if (!s.model.character.empty()) {  // a skinned character: posed per frame, the field on it
    const std::unique_ptr<CharacterField> character = session_character_field(s);
    SceneRenderer scene(gl, s.model, &s.field, character.get(), o.field);
    for (int i = 0; i < o.frames; ++i) {
      const OrbitView v = turntable_view(o, i);
      const Camera cam = make_orbit_camera(v, params);
      const CharacterTime now = time_at_frame(s.model.character, o.start_time, i, o.fps);
      Image frame = scene.render(FieldView(v, cam.eye()), cam, now).rgba;
      if (o.side_by_side) frame = hconcat({scene.render_rest(cam, now).rgba, frame});
      writer.add_frame(frame);
      progress.step(static_cast<size_t>(i) + 1);
    }
    progress.finish();
    writer.finish();
    return;
  }
  const std::unique_ptr<DeformedRenderer> deformed = gl.deformed(s.model, o.field);  // one upload
  DeformedRenderer& dr = *deformed;  // the field evaluated per frame
  for (int i = 0; i < o.frames; ++i) {
    const OrbitView v = turntable_view(o, i);
    const Camera cam = make_orbit_camera(v, params);
    Image frame = dr.render(s.field, v, cam).rgba;
    if (o.side_by_side) frame = hconcat({dr.render_rest(cam).rgba, frame});
    writer.add_frame(frame);
    progress.step(static_cast<size_t>(i) + 1);
  }
  progress.finish();
  writer.finish();
}

void write_turntable_glb(const ProjectSession& s, const std::string& out, const TurntableOptions& o) {
  check_turntable_options(o);
  if (static_cast<size_t>(o.frames) > kMaxShotGlbFrames)
    throw InputError("--bake-glb holds at most " + std::to_string(kMaxShotGlbFrames) + " frames, got " +
                     std::to_string(o.frames));
  if (!s.model.has_meshes())
    throw InputError("--bake-glb needs a mesh model; " + s.project.model_path +
                     " has splats only (bake splats frame by frame with `anamorph bake`)");
  if (s.model.has_splats())
    std::fprintf(stderr, "anamorph: note: %s has splats too; shot.glb holds the meshes only\n",
                 s.project.model_path.c_str());
  const OrbitParams params = turntable_params(s, o);
  Model meshes;
  meshes.meshes = s.model.meshes;
  const std::unique_ptr<CharacterField> character = session_character_field(s);
  // A character's vertex cache holds the posed meshes (its rest shape: the first frame's pose).
  if (character) {
    const CharacterTime& t = o.start_time;
    const Clip* clip = t.is_rest() ? nullptr : &s.model.character.clips[static_cast<size_t>(t.clip)];
    for (TriMesh& m : meshes.meshes) m = pose_mesh(m, s.model.character, clip, t.time);
  }
  ShotGlbWriter writer(out, meshes.meshes, {.fps = o.fps});
  Progress progress("shot.glb", static_cast<size_t>(o.frames));
  Model bind;  // a character's bind-pose meshes, posed per frame
  bind.meshes = s.model.meshes;
  bind.character = s.model.character;
  Model deformed;
  for (int i = 0; i < o.frames; ++i) {
    const OrbitView v = turntable_view(o, i);
    const Camera cam = make_orbit_camera(v, params);
    // As the turntable's render evaluates it: each layer's view about its target from cam's eye.
    if (character)
      deform_character_model(*character, FieldView(v, cam.eye()),
                             time_at_frame(s.model.character, o.start_time, i, o.fps), bind, deformed);
    else
      deform_model(s.field, FieldView(v, cam.eye()), meshes, deformed);
    writer.add_frame(cam, deformed.meshes);
    progress.step(static_cast<size_t>(i) + 1);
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
