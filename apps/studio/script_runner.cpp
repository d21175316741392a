// The scripted session: each command calls the same App action as the corresponding UI control.
#include "script_runner.h"

#include <epoxy/gl.h>
// epoxy first: GLFW must not pull in the system GL header.
#include <GLFW/glfw3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "app.h"

namespace anamorph::studio {

ScriptRunner::ScriptRunner(App& app, std::vector<ScriptCommand> commands)
    : app_(app), commands_(std::move(commands)) {}

void ScriptRunner::fail(const ScriptCommand& c, const std::string& message, int code) {
  std::fprintf(stderr, "anamorph-studio: script line %d (%s): %s\n", c.line, c.name.c_str(), message.c_str());
  exit_code_ = code;
  app_.quit_ = true;
}

void ScriptRunner::step() {
  if (app_.quit_) return;
  if (!app_.last_error_.empty() && app_.last_error_ != seen_error_ && next_ > 0) {
    fail(commands_[next_ - 1], app_.last_error_);  // the previous command (or its job) failed
    return;
  }
  seen_error_ = app_.last_error_;
  if (wait_frames_ > 0) {
    --wait_frames_;
    return;
  }
  if (timing_left_ > 0) {
    timing_step();
    return;
  }
  if (next_ >= commands_.size()) {
    app_.quit_ = true;  // the script ended without quit
    return;
  }
  const ScriptCommand& c = commands_[next_++];
  try {
    run(c);
  } catch (const Error& e) {
    fail(c, e.what());
  }
}

void ScriptRunner::run(const ScriptCommand& c) {
  Document& doc = *app_.doc_;
  auto layer = [&]() -> size_t {
    if (!doc.selection().layer) throw InputError("no layer is selected");
    return *doc.selection().layer;
  };
  auto pane_of = [&](const std::string& s) {
    if (s.size() == 5 && s.compare(0, 4, "pane") == 0 && s[4] >= '1' && s[4] <= '4') return s[4] - '0';
    throw InputError("'" + s + "' is not pane1..pane4");
  };
  const std::string& n = c.name;
  if (n == "open")
    app_.open_now(c.args[0]);
  else if (n == "view")
    app_.set_free_view({deg_to_rad(c.number(0)), deg_to_rad(c.number(1))});
  else if (n == "layer-view")
    app_.go_to_layer_view(layer());
  else if (n == "new-layer")
    app_.new_layer_here(c.args.empty() ? "" : c.args[0]);
  else if (n == "select-layer") {
    if (static_cast<size_t>(c.integer(0)) >= doc.project().layers.size()) throw InputError("no such layer");
    app_.select_layer(static_cast<size_t>(c.integer(0)));
  } else if (n == "add-handle")
    app_.add_handle_at_screen({c.number(0), c.number(1)});
  else if (n == "drag-handle") {
    app_.begin_drag(static_cast<size_t>(c.integer(0)));
    if (!app_.drag_) throw InputError("cannot drag handle " + c.args[0]);
    app_.update_drag({c.number(1), c.number(2)}, c.args.size() > 3 ? deg_to_rad(c.number(3)) : 0.0);
    app_.end_drag();
  } else if (n == "remove-handle")
    app_.remove_handle(static_cast<size_t>(c.integer(0)));
  else if (n == "width") {
    ViewBasis b = doc.project().layers[layer()].basis;
    b.width_azimuth_deg = c.number(0), b.width_polar_deg = c.number(1);
    doc.execute(make_set_basis(layer(), b));
  } else if (n == "depth") {
    LayerDepth d = doc.project().layers[layer()].depth;
    d.use_range = c.args[0] != "off";
    if (d.use_range) d.near = c.number(0), d.far = c.number(1);
    doc.execute(make_set_depth(layer(), d));
  } else if (n == "enable" || n == "disable")
    doc.execute(make_set_layer_enabled(c.integer(0), n == "enable"));
  else if (n == "delete-layer")
    doc.execute(make_remove_layer(c.integer(0))), app_.select_layer(std::nullopt);
  else if (n == "duplicate-layer")
    doc.execute(make_duplicate_layer(c.integer(0)));
  else if (n == "move-layer")
    doc.execute(make_move_layer(c.integer(0), c.integer(1)));
  else if (n == "rename")
    doc.execute(make_rename_layer(c.integer(0), c.args[1]));
  else if (n == "up")
    app_.set_up_axis(parse_up_axis(c.args[0]));
  else if (n == "undo")
    app_.undo();
  else if (n == "redo")
    app_.redo();
  else if (n == "maximize")
    app_.maximized_ = pane_of(c.args[0]);
  else if (n == "restore")
    app_.maximized_ = 0;
  else if (n == "screenshot") {
    if (c.args[0] != "window") pane_of(c.args[0]);
    app_.pending_screenshots_.push_back(c.args[0] + " " + c.args[1]);
  } else if (n == "save")
    app_.save(c.args[0]);
  else if (n == "time-frames") {
    timing_left_ = timing_total_ = std::max(1, c.integer(0));
    timing_line_ = c.line;
    times_.clear();
    cpu_times_.clear();
  } else if (n == "expect-layers" || n == "expect-handles") {
    const size_t want = static_cast<size_t>(c.integer(0));
    const size_t have =
        n == "expect-layers" ? doc.project().layers.size() : doc.project().layers[layer()].rig.handles.size();
    if (have != want) fail(c, "expected " + std::to_string(want) + ", have " + std::to_string(have), 2);
  } else if (n == "wait")
    wait_frames_ = c.integer(0);
  else if (n == "reference")
    app_.set_reference(c.args[0] == "off" ? "" : c.args[0],
                       c.args.size() > 1 ? static_cast<float>(c.number(1)) : 0.5f);
  else if (n == "bake")
    app_.bake(c.args[0]);
  else if (n == "turntable")
    app_.start_turntable(c.args[0], c.integer(1));
  else if (n == "field")
    app_.set_field_path(parse_field_path(c.args[0], "field"));
  else if (n == "expect-uploads") {
    const size_t want = static_cast<size_t>(c.integer(0)), have = app_.model_uploads();
    if (have != want)
      fail(c,
           "expected the model uploaded " + std::to_string(want) + " times, it was uploaded " +
               std::to_string(have) + " times",
           2);
  } else if (n == "lasso") {
    std::vector<Eigen::Vector2d> polygon;
    for (size_t i = 0; i < c.args.size(); ++i) polygon.push_back(c.point(i));
    app_.lasso_region(std::move(polygon));
  } else if (n == "pick")
    app_.pick_part({c.number(0), c.number(1)});
  else if (n == "select") {
    app_.select_mode_ = parse_select_mode(c.args[0]);
    if (c.args.size() > 1) {
      if (!(c.number(1) >= 0)) throw InputError("the depth threshold must be >= 0");
      app_.select_depth_ = c.number(1);
    }
  } else if (n == "mirror-handle") {
    const size_t h = static_cast<size_t>(c.integer(0));
    if (h >= doc.project().layers[layer()].rig.handles.size()) throw InputError("no handle " + c.args[0]);
    doc.selection().handle = h;
    std::optional<std::array<Eigen::Vector2d, 2>> line;
    if (c.args.size() == 3) line = std::array<Eigen::Vector2d, 2>{c.point(1), c.point(2)};
    app_.mirror_selected_handle(line);
  } else if (n == "mirror-layer") {
    const size_t l = static_cast<size_t>(c.integer(0));
    if (l >= doc.project().layers.size()) throw InputError("no layer " + c.args[0]);
    app_.select_layer(l);
    app_.mirror_selected_layer(c.args.size() > 1 ? c.args[1] : "auto");
  } else if (n == "add-turn-layer") {  // [GAIN_AZ [MIN_AZ MAX_AZ]]: of the selected layer's region
    TurnRequest r;
    if (!c.args.empty()) r.gain_azimuth = c.number(0);
    if (c.args.size() > 2) r.limit_azimuth_deg = {c.number(1), c.number(2)};
    app_.add_turn_layer(r);
  } else if (n == "expect-turn") {  // LAYER (1-based) is a turn layer
    const size_t k = static_cast<size_t>(c.integer(0));
    if (k < 1 || k > doc.project().layers.size() || !doc.project().layers[k - 1].turn)
      fail(c, "expected layer " + c.args[0] + " to be a turn layer", 2);
  } else if (n == "add-bone") {
    RigShapes shapes;
    RigBone bone;
    bone.from = {c.number(0), c.number(1)};
    bone.to = {c.number(2), c.number(3)};
    if (c.args.size() > 4) bone.parent = c.integer(4);
    shapes.bones.push_back(bone);
    app_.add_rig_shapes(std::move(shapes));
  } else if (n == "add-cage" || n == "add-cut") {
    std::vector<Eigen::Vector2d> pts;
    for (size_t i = 0; i < c.args.size(); ++i) pts.push_back(c.point(i));
    RigShapes shapes;
    if (n == "add-cage") {
      RigCage cage;
      cage.corners = std::move(pts);
      shapes.cages.push_back(std::move(cage));
    } else {
      shapes.cuts.push_back({std::move(pts)});
    }
    app_.add_rig_shapes(std::move(shapes));
  } else if (n == "drag-bone-tip") {
    const Rig& rig = doc.project().layers[layer()].rig;
    const size_t b = static_cast<size_t>(c.integer(0));
    if (b >= rig.bones.size()) throw InputError("no bone " + c.args[0]);
    app_.begin_drag(static_cast<size_t>(rig.bones[b].handle));
    if (!app_.drag_) throw InputError("cannot drag bone " + c.args[0]);
    app_.drag_bone_tip(b, {c.number(1), c.number(2)});
    app_.end_drag();
  } else if (n == "expect-shapes") {
    const Rig& rig = doc.project().layers[layer()].rig;
    if (rig.bones.size() != static_cast<size_t>(c.integer(0)) ||
        rig.cages.size() != static_cast<size_t>(c.integer(1)) ||
        rig.cuts.size() != static_cast<size_t>(c.integer(2)))
      fail(c,
           "expected " + c.args[0] + " bones, " + c.args[1] + " cages, " + c.args[2] +
               " cuts; the layer has " + std::to_string(rig.bones.size()) + ", " +
               std::to_string(rig.cages.size()) + ", " + std::to_string(rig.cuts.size()),
           2);
  } else if (n == "clear-region")
    app_.set_region(RegionRequest{});
  else if (n == "expect-region") {
    const SilhouetteRegion& r = doc.project().layers[layer()].rig.silhouette.region;
    const std::string have = r.empty() ? "none" : r.kind;
    if (have != c.args[0]) fail(c, "expected region " + c.args[0] + ", the layer's is " + have, 2);
  } else if (n == "double-click")
    app_.frame_point(pane_of(c.args[0]), {c.number(1), c.number(2)});
  else if (n == "frame-region")
    app_.frame_region();
  else if (n == "frame-all")
    app_.frame_all();
  else if (n == "zoom")
    app_.set_zoom(c.number(0));
  else if (n == "expect-target") {
    const Eigen::Vector3d want(c.number(0), c.number(1), c.number(2)), have = app_.free_target();
    char text[200];
    std::snprintf(text, sizeof text,
                  "the free view's target is (%.4f, %.4f, %.4f), %.4f from (%.4f, %.4f, %.4f)", have.x(),
                  have.y(), have.z(), (have - want).norm(), want.x(), want.y(), want.z());
    std::printf("expect-target: %s\n", text);
    if ((have - want).norm() > c.number(3)) fail(c, text, 2);
  } else if (n == "expect-weight") {
    const size_t i = static_cast<size_t>(c.integer(0));
    const auto w = doc.weights(FieldView(app_.free_view_, app_.free_params()));  // as the panes
    if (i >= w.size()) throw InputError("no layer " + c.args[0]);
    char text[160];
    std::snprintf(text, sizeof text, "layer %zu's weight at the free camera is %.4f, expected %.4f", i, w[i],
                  c.number(1));
    std::printf("expect-weight: %s\n", text);
    if (std::abs(w[i] - c.number(1)) > c.number(2)) fail(c, text, 2);
  } else if (n == "clip" || n == "time" || n == "fps" || n == "play" || n == "pause" || n == "loop" ||
             n == "anchor" || n.rfind("expect-time", 0) == 0 || n == "expect-anchor" ||
             n == "expect-layer-pose" || n == "expect-anchor-view") {
    run_timeline(c);
  } else if (n.rfind("browse", 0) == 0 || n == "expect-browse") {
    run_browse(c);
  } else if (n.rfind("shot-", 0) == 0 || n == "expect-keys" || n == "expect-shot-camera") {
    run_shot(c);
  } else if (n == "quit")
    app_.quit_ = true;
  else
    throw InputError("command not handled");
}

// The file dialog's commands: the same calls as its path field, list, buttons and question.
void ScriptRunner::run_browse(const ScriptCommand& c) {
  const std::string& n = c.name;
  if (n == "browse") {
    const BrowsePurpose p = parse_browse_purpose(c.args[0]);
    app_.open_file_dialog(p);
    if (c.args.size() > 1 && p == BrowsePurpose::kExport) app_.dialog_->frames = c.integer(1);
    if (c.args.size() > 1 && p == BrowsePurpose::kReference)
      app_.dialog_->opacity = static_cast<float>(c.number(1));
    return;
  }
  if (!app_.dialog_ || app_.dialog_->close) throw InputError("no file dialog is open (browse PURPOSE first)");
  FileDialog& d = *app_.dialog_;
  FileBrowser& b = d.browser;
  using Kind = BrowseOutcome::Kind;
  if (n == "browse-cd") {
    d.path_field = c.args[0];
    if (!b.go_to(c.args[0])) throw InputError(d.error = b.error());
    d.error.clear(), d.selected.clear();
  } else if (n == "browse-pick") {
    if (b.saving())
      b.file_name = c.args[0];
    else
      d.selected = c.args[0];
    if (app_.file_dialog_accept(c.args[0]) == Kind::kError) throw InputError(d.error);
  } else if (n == "browse-here") {
    if (app_.file_dialog_accept_folder() == Kind::kError) throw InputError(d.error);
  } else if (n == "browse-confirm") {
    if (!d.confirm) throw InputError("the dialog asks no question");
    app_.file_dialog_confirm(c.args[0] == "yes");
  } else if (n == "browse-filter") {
    if (static_cast<size_t>(c.integer(0)) >= b.filters().size())
      throw InputError("the dialog has " + std::to_string(b.filters().size()) + " filters");
    b.set_filter(static_cast<size_t>(c.integer(0)));
  } else if (n == "browse-hidden") {
    b.set_show_hidden(c.args[0] == "on");
  } else if (n == "browse-cancel") {
    app_.file_dialog_cancel();
  } else if (n == "expect-browse") {
    std::vector<std::string> have;
    for (const BrowserEntry& e : b.listing().entries) have.push_back(e.name + (e.folder ? "/" : ""));
    std::string text = "the dialog lists in " + b.folder().string() + ":";
    for (const std::string& h : have) text += " " + h;
    std::printf("expect-browse: %s\n", text.c_str());
    if (have != c.args) fail(c, text, 2);
  } else {
    throw InputError("command not handled");
  }
}

// The Shot panel's commands: the same calls as its buttons, scrubber and key list.
void ScriptRunner::run_shot(const ScriptCommand& c) {
  const std::string& n = c.name;
  const CameraPath& path = app_.doc_->shot();
  auto key = [&](size_t i) {
    const size_t k = static_cast<size_t>(c.integer(i));
    if (k >= path.keys.size())
      throw InputError("no key " + c.args[i] + " (the shot has " + std::to_string(path.keys.size()) + ")");
    return k;
  };
  if (n == "shot-key")
    app_.shot_add_key(c.args.empty() ? std::nullopt : std::optional<double>(c.number(0)));
  else if (n == "shot-time")
    app_.shot_set_time(c.number(0));
  else if (n == "shot-move")
    app_.shot_move_key(key(0), c.number(1));
  else if (n == "shot-delete")
    app_.shot_delete_key(key(0));
  else if (n == "shot-play")
    app_.shot_play(true);
  else if (n == "shot-pause")
    app_.shot_play(false);
  else if (n == "shot-interpolation")
    app_.shot_set_interpolation(c.args[0] == "linear" ? PathInterpolation::kLinear
                                : c.args[0] == "step" ? PathInterpolation::kStep
                                                      : PathInterpolation::kSmooth);
  else if (n == "shot-load")
    app_.shot_load(c.args[0]);
  else if (n == "shot-save" || n == "shot-save-nerfstudio")
    app_.shot_save(c.args[0], n == "shot-save-nerfstudio");
  else if (n == "expect-keys") {
    const size_t want = static_cast<size_t>(c.integer(0));
    if (path.keys.size() != want)
      fail(c, "expected " + std::to_string(want) + " keys, the shot has " + std::to_string(path.keys.size()),
           2);
  } else if (n == "expect-shot-camera") {
    const size_t k = key(0);
    if (!app_.shot_view()) {
      fail(c, "panes 3 and 4 are not on the shot", 2);
      return;
    }
    const Camera& have = app_.free_pane_.camera;
    const Camera want = camera_at(path.keys[k].pose, have.width, have.height);
    const double eye = (have.eye() - want.eye()).norm(), rot = (have.R - want.R).cwiseAbs().maxCoeff(),
                 focal = std::abs(have.fx - want.fx) / want.fx;
    char text[200];
    std::snprintf(
        text, sizeof text,
        "pane 3's camera at %.4f s is key %zu's within %.3g (eye), %.3g (rotation), %.3g (focal length)",
        app_.shot_time_, k, eye, rot, focal);
    std::printf("expect-shot-camera: %s\n", text);
    if (std::max({eye, rot, focal}) > c.number(1)) fail(c, text, 2);
  } else {
    throw InputError("command not handled");
  }
}

// The Timeline panel's and the layer panel's anchor commands (skinned characters).
void ScriptRunner::run_timeline(const ScriptCommand& c) {
  Document& doc = *app_.doc_;
  const std::string& n = c.name;
  if (!doc.has_character()) throw InputError(n + ": the model has no skeleton (open a skinned character)");
  auto selected = [&]() -> const ProjectLayer& {
    if (!doc.selection().layer) throw InputError("no layer is selected");
    return doc.project().layers[*doc.selection().layer];
  };
  if (n == "clip")
    app_.timeline_clip(c.args[0] == "rest" ? "" : c.args[0]);
  else if (n == "time")
    app_.timeline_time(c.number(0));
  else if (n == "fps")
    app_.timeline_fps(c.number(0));
  else if (n == "play" || n == "pause")
    app_.timeline_play(n == "play");
  else if (n == "loop")
    app_.timeline_loop(c.args[0] == "on");
  else if (n == "anchor")
    app_.set_anchor(c.args[0] == "root" ? "" : c.args[0]);
  else if (n == "expect-time") {
    char text[160];
    std::snprintf(text, sizeof text, "the timeline is at %.6f s of '%s', expected %.6f", doc.timeline().time,
                  doc.clip_name().c_str(), c.number(0));
    std::printf("expect-time: %s\n", text);
    if (std::abs(doc.timeline().time - c.number(0)) > c.number(1)) fail(c, text, 2);
  } else if (n == "expect-anchor") {
    const std::string want = c.args[0] == "root" ? "" : c.args[0], have = selected().anchor;
    if (have != want) fail(c, "the layer's anchor is '" + (have.empty() ? "root" : have) + "'", 2);
  } else if (n == "expect-layer-pose") {
    const ProjectLayer& l = selected();
    const std::string want = c.args[0] == "rest" ? "" : c.args[0];
    char text[200];
    std::snprintf(text, sizeof text, "layer '%s' was authored at %.6f s of '%s'", l.name.c_str(), l.time,
                  l.clip.empty() ? "rest" : l.clip.c_str());
    std::printf("expect-layer-pose: %s\n", text);
    if (l.clip != want || std::abs(l.time - c.number(1)) > 1e-9) fail(c, text, 2);
  } else if (n == "expect-anchor-view") {
    selected();
    const OrbitView v =
        doc.layer_sees(*doc.selection().layer, FieldView(app_.free_view_, app_.free_params()));
    const double az = rad_to_deg(wrap_angle(v.azimuth)), pol = rad_to_deg(v.polar);
    const double off =
        std::max(std::abs(rad_to_deg(wrap_angle(deg_to_rad(az - c.number(0))))), std::abs(pol - c.number(1)));
    char text[200];
    std::snprintf(text, sizeof text,
                  "the anchor sees the free camera at %.3f°, %.3f° (%.3f° from %.3f°, %.3f°)", az, pol, off,
                  c.number(0), c.number(1));
    std::printf("expect-anchor-view: %s\n", text);
    if (off > c.number(2)) fail(c, text, 2);
  } else {
    throw InputError("command not handled");
  }
}

// One timed frame: drag handle 0 of the selected layer by one more pixel and orbit the free view by
// one degree, so both the layer pane and the free pane re-evaluate the field.
void ScriptRunner::timing_step() {
  Document& doc = *app_.doc_;
  const int k = timing_total_ - timing_left_;
  const auto l = doc.selection().layer;
  if (l && !doc.project().layers[*l].rig.handles.empty()) {
    if (!dragging_) app_.begin_drag(0), dragging_ = true;
    const double x = (k % 40) < 20 ? (k % 20) : 20 - (k % 20);  // back and forth, 0..20 px
    app_.update_drag({x, 0.5 * x}, 0.0);
  }
  app_.set_free_view({app_.free_view_.azimuth + deg_to_rad(1.0), app_.free_view_.polar});
  timing_frame_ = true;
  if (--timing_left_ == 0 && dragging_) app_.end_drag(), dragging_ = false;
}

void ScriptRunner::frame_time(double ms, double cpu_ms) {
  if (!timing_frame_) return;
  timing_frame_ = false;
  times_.push_back(ms);
  cpu_times_.push_back(cpu_ms);
  if (timing_left_ == 0) {
    const double mean = std::accumulate(times_.begin(), times_.end(), 0.0) / times_.size();
    std::vector<double> s = times_, cpu = cpu_times_;
    std::sort(s.begin(), s.end());
    std::sort(cpu.begin(), cpu.end());
    double load[3] = {0, 0, 0};
    if (getloadavg(load, 3) < 1) load[0] = -1;
    const PaneRender& lp = app_.layer_pane_;
    std::printf(
        "time-frames: %zu frames, mean %.1f ms (median %.1f, min %.1f, max %.1f), process CPU time per frame "
        "median %.1f ms (all threads), load average %.2f, %zu splats (%zu drawn, "
        "%dx%d px), %s field, last frame: deform %.1f (layer pane) + %.1f (free pane) ms (GPU read-back "
        "%.1f + %.1f ms), upload %.1f + %.1f ms, draw %.1f + %.1f + %.1f (original) ms\n",
        times_.size(), mean, s[s.size() / 2], s.front(), s.back(), cpu[cpu.size() / 2], load[0],
        app_.doc_->model().splats.size(), lp.shown ? lp.shown->stats().splats_uploaded : size_t{0},
        lp.camera.width, lp.camera.height, field_path_name(lp.field_path), lp.deform_ms,
        app_.free_pane_.deform_ms, lp.readback_ms, app_.free_pane_.readback_ms, lp.upload_ms,
        app_.free_pane_.upload_ms, lp.draw_ms, app_.free_pane_.draw_ms, app_.original_pane_.draw_ms);
    std::fflush(stdout);
  }
}

void ScriptRunner::after_draw() {
  for (const std::string& s : app_.pending_screenshots_) {
    const size_t sp = s.find(' ');
    const std::string what = s.substr(0, sp), file = s.substr(sp + 1);
    try {
      Image img;
      if (what == "window") {
        int w, h;
        glfwGetFramebufferSize(app_.window_, &w, &h);
        Image raw(w, h, 4);
        glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
        glReadBuffer(GL_BACK);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, raw.data.data());
        img = Image(w, h, 4);
        for (int y = 0; y < h; ++y)
          std::copy_n(raw.pixel(0, h - 1 - y), static_cast<size_t>(w) * 4, img.pixel(0, y));
      } else {
        img = app_.pane_image(what[4] - '0');
      }
      write_image(file, img);
      std::printf("screenshot %s -> %s (%dx%d)\n", what.c_str(), file.c_str(), img.width, img.height);
    } catch (const Error& e) {
      std::fprintf(stderr, "anamorph-studio: screenshot %s: %s\n", what.c_str(), e.what());
      exit_code_ = 1;
      app_.quit_ = true;
    }
  }
  app_.pending_screenshots_.clear();
}

}  // namespace anamorph::studio
