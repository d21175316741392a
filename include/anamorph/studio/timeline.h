// The studio's timeline for skinned characters (docs/studio.md, "Timeline"): which clip plays, the time
// in it, playback (play / pause / loop) and the frame rate the time steps by. Plain values, no GL: the
// document holds one (Document::timeline) and the panes draw the character at timeline_time().
#pragma once

#include <string>

#include "anamorph/apply/character_field.h"
#include "anamorph/model/skeleton.h"

namespace anamorph::studio {

struct Timeline {
  int clip = -1;         // index into Character::clips; −1 = the rest pose (no clip)
  double time = 0.0;     // seconds in the clip, within [0, its duration]
  double fps = 30.0;     // frames per second: what a step and a scripted play frame advance by
  bool playing = false;  // advancing with the wall clock (the UI) or one frame per UI frame (a script)
  bool loop = true;      // playing past the end starts again at 0; else it stops at the end
};

// The clip's duration in seconds (0 for the rest pose and for a clip without keys).
double timeline_duration(const Timeline& timeline, const Character& character);
// The point of the character's time axis the timeline is at (CharacterTime: clip and time).
CharacterTime timeline_time(const Timeline& timeline);
// Chooses a clip by name ("" = the rest pose): InputError listing the clips when there is none of that
// name. The time is kept, clamped to the new clip's duration; playback stops on the rest pose.
void set_timeline_clip(Timeline& timeline, const Character& character, const std::string& name);
// Sets the time, clamped to [0, duration] (InputError for a non-finite time or for a time on the rest
// pose other than 0).
void set_timeline_time(Timeline& timeline, const Character& character, double t);
// Sets the frame rate: InputError unless 1 ≤ fps ≤ 1000.
void set_timeline_fps(Timeline& timeline, double fps);
// The frame the time falls in (floor(time · fps), exact frame times count as theirs) and the frames in
// the clip (its duration × fps rounded up, at least 1).
int timeline_frame(const Timeline& timeline);
int timeline_frame_count(const Timeline& timeline, const Character& character);
// Advances a playing timeline by dt seconds (≥ 0): past the end it wraps (loop) or stops at the end
// (playing turns false). A paused timeline, the rest pose and a clip of duration 0 stay where they are.
void advance_timeline(Timeline& timeline, const Character& character, double dt);

}  // namespace anamorph::studio
