// The studio's time axis: the Shot panel's actions (the document's camera path: keys, interpolation,
// scrubbing, playback, load and save) and the Timeline panel's (a skinned character's clip, time,
// playback, loop and frame rate). The panels that call them are in panels.cpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "anamorph/anim/camera_path_io.h"
#include "anamorph/core/error.h"
#include "anamorph/studio/shot_edit.h"
#include "app.h"

namespace anamorph::studio {

// ---- the Shot panel's actions ----

void App::shot_add_key(std::optional<double> t) {
  if (busy()) return;
  const double at = t.value_or(shot_time_);
  try {
    const bool replace = key_at(doc_->shot(), at).has_value();
    size_t index = 0;
    CameraPath p = with_key(doc_->shot(), at, orbit_pose(free_view_, free_params()), &index);
    doc_->execute(make_set_shot(std::move(p), replace ? "replace key" : "add key"));
    shot_time_ = at, shot_key_ = index;
    char text[160];
    std::snprintf(text, sizeof text, "%s %zu at %.3f s: the free camera at %.1f°, %.1f°",
                  replace ? "replaced key" : "key", index, at, rad_to_deg(free_view_.azimuth),
                  rad_to_deg(free_view_.polar));
    message(text);
  } catch (const Error& e) {
    message(std::string("add key: ") + e.what(), true);
  }
}

void App::shot_move_key(size_t key, double t, bool merge) {
  if (busy()) return;
  try {
    size_t index = 0;
    CameraPath p = with_key_moved(doc_->shot(), key, t, &index);
    doc_->execute(make_set_shot(std::move(p), "move key", true), merge);
    shot_key_ = index;
  } catch (const Error& e) {
    message(std::string("move key: ") + e.what(), true);
  }
}

void App::shot_delete_key(size_t key) {
  if (busy()) return;
  try {
    doc_->execute(make_set_shot(without_key(doc_->shot(), key), "delete key"));
    shot_key_.reset();
    message("deleted key " + std::to_string(key) + " (" + std::to_string(doc_->shot().keys.size()) +
            " keys left)");
  } catch (const Error& e) {
    message(std::string("delete key: ") + e.what(), true);
  }
}

void App::shot_set_interpolation(PathInterpolation interpolation) {
  if (busy() || doc_->shot().interpolation == interpolation) return;
  CameraPath p = doc_->shot();
  p.interpolation = interpolation;
  doc_->execute(make_set_shot(std::move(p), "set interpolation"));
}

void App::shot_set_time(double t) {
  shot_time_ = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, shot_end(doc_->shot()));
  shot_view_ = !doc_->shot().keys.empty();
}

void App::shot_play(bool play) {
  if (play && doc_->shot().keys.size() < 2) {
    message("play: the shot needs two keys", true);
    return;
  }
  if (play && shot_time_ >= shot_end(doc_->shot())) shot_time_ = 0;  // from the start again
  if (!play && shot_playing_) {
    char text[64];
    std::snprintf(text, sizeof text, "shot paused at %.4f s", shot_time_);
    message(text);
  }
  shot_playing_ = play;
  if (play) shot_view_ = true, shot_clock_ = Clock::now(), shot_clock_time_ = shot_time_;
}

void App::tick_shot() {
  if (!shot_playing_) return;
  const CameraPath& path = doc_->shot();
  // Scripts advance one frame of the shot per UI frame (deterministic); the UI by the wall clock.
  const double t = script_
                       ? shot_time_ + 1.0 / path.fps
                       : shot_clock_time_ + std::chrono::duration<double>(Clock::now() - shot_clock_).count();
  shot_set_time(t);
  if (t >= shot_end(path)) shot_playing_ = false;
}

void App::shot_load(const std::string& path) {
  if (busy()) return;
  try {
    CameraPathReadOptions o;
    o.up = doc_->project().up;
    o.default_target = framing_.target;
    o.default_radius = framing_.radius;
    CameraPath p = read_camera_path(path, o);
    const size_t keys = p.keys.size();
    const char* format = camera_path_format_name(detect_camera_path_format(path));
    doc_->execute(make_set_shot(std::move(p), "load path"));
    shot_key_.reset();
    shot_set_time(0);
    message("loaded the " + std::string(format) + " camera path " + path + " (" + std::to_string(keys) +
            " keys, " + std::to_string(shot_end(doc_->shot())) + " s)");
  } catch (const Error& e) {
    message(std::string("load path: ") + e.what(), true);
  }
}

void App::shot_save(const std::string& path, bool nerfstudio) {
  try {
    const CameraPath& p = doc_->shot();
    if (p.keys.empty()) throw InputError("the shot has no keys");
    if (nerfstudio) {
      const OrbitParams fp = free_params();
      write_nerfstudio_camera_path(path, p, p.render_width.value_or(fp.width),
                                   p.render_height.value_or(fp.height), doc_->project().up);
    } else {
      write_camera_path(path, p, doc_->project().up);
    }
    message(std::string("saved the shot (") + std::to_string(p.keys.size()) + " keys) as " +
            (nerfstudio ? "a nerfstudio camera path " : "a keyframe file ") + path);
  } catch (const Error& e) {
    message(std::string("save shot: ") + e.what(), true);
  }
}

// ---- the Timeline panel's actions ----

void App::timeline_clip(const std::string& name) {
  try {
    set_timeline_clip(doc_->timeline(), doc_->model().character, name);
    message(name.empty() ? std::string("timeline: the rest pose") : "timeline: clip '" + name + "'");
  } catch (const Error& e) {
    message(e.what(), true);
  }
}

void App::timeline_time(double t) {
  try {
    set_timeline_time(doc_->timeline(), doc_->model().character, t);
  } catch (const Error& e) {
    message(e.what(), true);
  }
}

void App::timeline_play(bool play) {
  Timeline& tl = doc_->timeline();
  const double d = timeline_duration(tl, doc_->model().character);
  if (play && !(d > 0)) {
    message("play: choose a clip first (the rest pose does not move)", true);
    return;
  }
  if (play && !tl.loop && tl.time >= d) tl.time = 0;  // from the start again
  if (!play && tl.playing) {
    char text[64];
    std::snprintf(text, sizeof text, "timeline paused at %.4f s", tl.time);
    message(text);
  }
  tl.playing = play;
  timeline_clock_ = Clock::now();
}

void App::timeline_loop(bool loop) { doc_->timeline().loop = loop; }

void App::timeline_fps(double fps) {
  try {
    set_timeline_fps(doc_->timeline(), fps);
  } catch (const Error& e) {
    message(e.what(), true);
  }
}

void App::tick_timeline() {
  Timeline& tl = doc_->timeline();
  if (!tl.playing) return;
  // Scripts advance one frame per UI frame (deterministic); the UI by the wall clock.
  const auto now = Clock::now();
  const double dt = script_ ? 1.0 / tl.fps : std::chrono::duration<double>(now - timeline_clock_).count();
  timeline_clock_ = now;
  advance_timeline(tl, doc_->model().character, dt);
}

}  // namespace anamorph::studio
