// The studio's timeline for skinned characters (anamorph/studio/timeline.h).
#include "anamorph/studio/timeline.h"

#include <algorithm>
#include <cmath>

#include "anamorph/core/error.h"

namespace anamorph::studio {

double timeline_duration(const Timeline& tl, const Character& character) {
  if (tl.clip < 0 || static_cast<size_t>(tl.clip) >= character.clips.size()) return 0.0;
  return character.clips[static_cast<size_t>(tl.clip)].duration();
}

CharacterTime timeline_time(const Timeline& tl) {
  CharacterTime t;
  t.clip = tl.clip;
  t.time = tl.clip < 0 ? 0.0 : tl.time;
  return t;
}

void set_timeline_clip(Timeline& tl, const Character& character, const std::string& name) {
  tl.clip = find_clip_or_throw(character, name, "clip");
  if (tl.clip < 0) {
    tl.time = 0.0, tl.playing = false;
    return;
  }
  tl.time = std::clamp(tl.time, 0.0, timeline_duration(tl, character));
}

void set_timeline_time(Timeline& tl, const Character& character, double t) {
  if (!std::isfinite(t)) throw InputError("time: not a finite number of seconds");
  if (tl.clip < 0) {
    if (t != 0.0) throw InputError("time: the rest pose has no time axis (choose a clip first)");
    tl.time = 0.0;
    return;
  }
  tl.time = std::clamp(t, 0.0, timeline_duration(tl, character));
}

void set_timeline_fps(Timeline& tl, double fps) {
  if (!(fps >= 1.0 && fps <= 1000.0))
    throw InputError("frame rate: must lie in [1, 1000] frames per second, got " + std::to_string(fps));
  tl.fps = fps;
}

int timeline_frame(const Timeline& tl) { return static_cast<int>(std::floor(tl.time * tl.fps + 1e-9)); }

int timeline_frame_count(const Timeline& tl, const Character& character) {
  return std::max(1, static_cast<int>(std::ceil(timeline_duration(tl, character) * tl.fps - 1e-9)));
}

void advance_timeline(Timeline& tl, const Character& character, double dt) {
  const double d = timeline_duration(tl, character);
  if (!tl.playing || tl.clip < 0 || d <= 0.0 || !(dt >= 0.0) || !std::isfinite(dt)) return;
  const double t = tl.time + dt;
  if (t <= d) {
    tl.time = t;
  } else if (tl.loop) {
    tl.time = std::fmod(t, d);
  } else {
    tl.time = d;
    tl.playing = false;
  }
}

}  // namespace anamorph::studio
