// Runs a studio session script (anamorph/studio/script.h) inside the real window: one command per
// frame, through the App's actions (the same code the menus, panels and mouse use).
#pragma once

#include <string>
#include <vector>

#include "anamorph/studio/script.h"

namespace anamorph::studio {

class App;

class ScriptRunner {
 public:
  ScriptRunner(App& app, std::vector<ScriptCommand> commands);
  void step();                                // at the start of a frame, when no job is running
  void after_draw();                          // after the frame is drawn, before the swap: screenshots
  void frame_time(double ms, double cpu_ms);  // the frame's wall time and the process's CPU time in it
  int exit_code() const { return exit_code_; }
  bool timing() const { return timing_left_ > 0 || timing_frame_; }  // inside time-frames

 private:
  void run(const ScriptCommand& c);
  void run_browse(const ScriptCommand& c);
  void run_shot(const ScriptCommand& c);
  void run_timeline(const ScriptCommand& c);
  void fail(const ScriptCommand& c, const std::string& message, int code = 1);
  void timing_step();

  App& app_;
  std::vector<ScriptCommand> commands_;
  size_t next_ = 0;
  int wait_frames_ = 0;
  int timing_left_ = 0, timing_total_ = 0, timing_line_ = 0;
  bool timing_frame_ = false, dragging_ = false;
  std::vector<double> times_, cpu_times_;
  std::string seen_error_;
  int exit_code_ = 0;
};

}  // namespace anamorph::studio
