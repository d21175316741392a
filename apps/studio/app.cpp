// The studio's frame loop, document handling (open, save, recover), worker jobs and shortcuts.
#include "app.h"

#include <epoxy/gl.h>
// epoxy first: GLFW must not pull in the system GL header.
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "script_runner.h"

namespace anamorph::studio {

namespace fs = std::filesystem;

App::App(GLFWwindow* window, AppOptions options) : window_(window), options_(std::move(options)) {
  glfwSetWindowUserPointer(window_, this);
  glfwSetDropCallback(window_, [](GLFWwindow* w, int count, const char** paths) {
    auto* app = static_cast<App*>(glfwGetWindowUserPointer(w));
    for (int i = 0; i < count; ++i) app->dropped_.emplace_back(paths[i]);
  });
  mask_gl_ = std::make_unique<Renderer>();
  layer_pane_.renderer = std::make_unique<Renderer>();
  free_pane_.renderer = std::make_unique<Renderer>();
  original_pane_.renderer = std::make_unique<Renderer>();
  for (PaneRender* p : {&layer_pane_, &free_pane_, &original_pane_}) {
    p->renderer->set_default_splat_rasterizer(options_.rasterizer);
    p->full = std::make_unique<DeformedRenderer>(*p->renderer);
    p->full->set_field_path(options_.field);
    p->shown = p->renderer.get();
  }
  mask_renderer_ = [this](const Model& m, const Camera& c, const std::optional<Eigen::Vector2f>& range) {
    RenderOptions o;
    o.depth_range = range;
    // The document's own model (no layer acts at the new layer's view) draws from the panes' upload;
    // a deformed copy of it is a model of its own.
    if (DeformedRenderer* from = doc_ && &m == &doc_->model() ? model_holder(false) : nullptr) {
      if (!mask_draw_) mask_draw_ = std::make_unique<DeformedRenderer>(*mask_gl_);
      if (mask_gen_ != model_gen_) mask_draw_->share_model(*from), mask_gen_ = model_gen_;
      mask_draw_->update_rest();
      mask_gl_->draw(c, o);
      return mask_gl_->read_back().mask;
    }
    mask_gen_ = 0;  // mask_gl_ now holds another model: share again next time
    return mask_gl_->render(m, c, o).mask;
  };
  autosaver_ = std::make_unique<Autosaver>(AutosaveOptions{.interval_s = options_.autosave_s});
  if (options_.recent) {
    try {
      recent_ = std::make_unique<RecentFiles>(config_folder() / "recent.json");
      recent_->load();
    } catch (const Error& e) {
      message(std::string("recent files: ") + e.what(), true);
    }
  }
  if (!options_.script.empty()) script_ = std::make_unique<ScriptRunner>(*this, load_script(options_.script));
  open_now(options_.open.empty() ? "demo" : options_.open);
}

App::~App() {
  glfwSetDropCallback(window_, nullptr);
  if (reference_texture_) glDeleteTextures(1, &reference_texture_);
}

void App::message(const std::string& text, bool error) {
  status_ = text;
  if (error) last_error_ = text;
  std::fprintf(error ? stderr : stdout, "%s%s\n", error ? "anamorph-studio: " : "", text.c_str());
  std::fflush(error ? stderr : stdout);
}

void App::open(const std::string& path_or_name) {
  if (doc_ && doc_->dirty()) {
    pending_open_ = path_or_name;
    ask_unsaved_ = true;
    return;
  }
  open_now(path_or_name);
}

void App::open_now(const std::string& path_or_name) {
  try {
    auto d = std::make_unique<Document>(Document::open(path_or_name, options_.load, mask_renderer_));
    doc_ = std::move(d);
    if (recent_) {
      recent_->add(path_or_name);
      try {
        recent_->save();
      } catch (const Error& e) {
        message(std::string("recent files: ") + e.what(), true);
      }
    }
    after_open();
    message("opened " + path_or_name + " (" + std::to_string(doc_->model().splats.size()) + " splats, " +
            std::to_string(doc_->model().meshes.size()) + " meshes, " +
            std::to_string(doc_->project().layers.size()) + " layers)");
    if (!doc_->path().empty()) {
      if (auto rec = recovery_candidate(doc_->path())) {
        offer_recovery_ = rec->string(), ask_recover_ = true;
        message("an autosave newer than the project exists: " + rec->string() + " (offered for recovery)");
      }
      if (!model_matches_checksum(doc_->project(), doc_->path()))
        message("the model changed since the project was saved (checksum differs)", true);
    }
  } catch (const Error& e) {
    message(std::string("cannot open ") + path_or_name + ": " + e.what(), true);
    if (!doc_) throw;  // nothing to show at all
  }
}

void App::refresh_model() {
  framing_ = frame_model(doc_->model(), framing_options(options_.rig_size));
  free_target_ = framing_.target;
  free_radius_scale_ = 1.0;
  preview_target_ = options_.preview_splats;
  preview_ = preview_target_ > 0 && doc_->model().splats.size() > preview_target_
                 ? preview_model(doc_->model(), preview_target_)
                 : Model{};
  interactive_ms_.clear();
  ++model_gen_;
  ++preview_gen_;
  uploads_at_open_ = splat_uploads_total();  // model_uploads() counts from here
  seen_model_revision_ = doc_->model_revision();
  layer_pane_.uploaded_key = free_pane_.uploaded_key = original_pane_.uploaded_key = ~0ull;
  layer_pane_.drawn_key = free_pane_.drawn_key = original_pane_.drawn_key = ~0ull;
}

void App::set_up_axis(UpAxis up) {
  if (busy()) return;
  try {
    doc_->execute(make_set_up_axis(up));
    message("model up axis " + up_axis_name(up) + " (undo to go back)");
  } catch (const Error& e) {
    message(e.what(), true);
  }
}

void App::after_open() {
  refresh_model();
  drag_.reset();
  leave_shot_view();
  shot_time_ = 0;
  shot_key_.reset();
  if (!doc_->project().layers.empty()) {
    select_layer(0);
    go_to_layer_view(0);
  } else {
    select_layer(std::nullopt);
  }
}

void App::save(const std::string& path) {
  if (path.empty() && doc_->path().empty()) {
    open_file_dialog(BrowsePurpose::kSaveProject);
    return;
  }
  try {
    const fs::path old = doc_->path();
    doc_->save(path);
    Autosaver::discard(*doc_);
    if (!old.empty() && old != doc_->path()) {
      std::error_code ec;
      fs::remove(autosave_path(old), ec);
    }
    if (recent_) {
      recent_->add(doc_->path().string());
      recent_->save();
    }
    message("saved " + doc_->path().string());
  } catch (const Error& e) {
    message(std::string("cannot save: ") + e.what(), true);
  }
}

void App::start_job(std::string label, std::function<std::function<void()>()> work) {
  if (job_) {
    message("busy: " + job_->label, true);
    return;
  }
  job_ = Job{std::move(label), std::async(std::launch::async, std::move(work)), Clock::now()};
}

void App::poll_job() {
  if (!job_ || job_->result.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  Job job = std::move(*job_);
  job_.reset();
  last_job_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - job.started).count();
  try {
    job.result.get()();  // apply on the UI thread
  } catch (const Error& e) {
    message(job.label + ": " + e.what(), true);
  } catch (const std::exception& e) {
    message(job.label + " failed: " + e.what(), true);
  }
}

void App::new_layer_here(const std::string& name) {
  if (busy()) return;
  LayerRequest r;
  r.name = name;
  r.view = free_view_;
  r.camera = free_params_at(options_.rig_size);  // the free camera: target, radius and zoom
  if (doc_->has_character()) {  // authored at the timeline's clip and time, anchored at the root
    r.clip = doc_->clip_name();
    r.time = r.clip.empty() ? 0.0 : doc_->timeline().time;
  }
  LayerSeed seed;
  try {
    seed = doc_->seed_layer(r);  // renders the mask: GL, UI thread
  } catch (const Error& e) {
    message(std::string("new layer: ") + e.what(), true);
    return;
  }
  start_job("building the rig", [seed = std::move(seed), this]() -> std::function<void()> {
    auto layer = std::make_shared<ProjectLayer>(build_layer(seed));  // worker thread
    return [this, layer] {
      const size_t index = doc_->project().layers.size();
      doc_->execute(make_add_layer(index, *layer));
      select_layer(index);
      char pose[96] = "";
      if (!layer->clip.empty())
        std::snprintf(pose, sizeof pose, ", at %.3f s of clip '%s'", layer->time, layer->clip.c_str());
      message("new layer '" + layer->name + "': " + std::to_string(layer->rig.mesh.vertices.rows()) +
              " vertices, " + std::to_string(layer->rig.mesh.triangles.rows()) + " triangles" + pose + " (" +
              std::to_string(static_cast<int>(last_job_ms_)) + " ms)");
    };
  });
}

void App::select_layer(std::optional<size_t> layer) {
  if (layer && *layer >= doc_->project().layers.size()) layer.reset();
  doc_->selection() = {layer, std::nullopt};
  drag_.reset();
  folds_.clear();
  if (layer) folds_ = folded_triangles(doc_->project().layers[*layer].rig);
}

void App::set_free_view(const OrbitView& v) {
  leave_shot_view();
  free_view_.azimuth = wrap_angle(v.azimuth);
  free_view_.polar = std::clamp(v.polar, -1.55, 1.55);
}

void App::go_to_layer_view(size_t layer) {
  if (layer >= doc_->project().layers.size()) return;
  const Rig& rig = doc_->project().layers[layer].rig;
  set_free_view(rig.view);           // leaves the shot
  free_target_ = rig.camera.target;  // a layer keeps its own camera
  free_radius_scale_ = rig.camera.radius / framing_.radius;
  if (doc_->has_character()) {  // and to the pose it was authored at
    const ProjectLayer& l = doc_->project().layers[layer];
    Timeline& tl = doc_->timeline();
    tl.playing = false;
    try {
      set_timeline_clip(tl, doc_->model().character, l.clip);
      set_timeline_time(tl, doc_->model().character, l.clip.empty() ? 0.0 : l.time);
    } catch (const Error& e) {
      message(std::string("layer's pose: ") + e.what(), true);
    }
  }
}

void App::set_anchor(const std::string& joint) {
  if (busy()) return;
  const auto l = doc_->selection().layer;
  try {
    if (!l) throw InputError("anchor: no layer is selected");
    doc_->set_anchor(*l, joint);
    message("layer '" + doc_->project().layers[*l].name + "' anchored to " +
            (joint.empty() ? std::string("the root") : "joint '" + joint + "'"));
  } catch (const Error& e) {
    message(e.what(), true);
  }
}

void App::undo() {
  if (busy() || !doc_->can_undo()) return;
  const std::string l = doc_->undo_label();
  doc_->undo();
  select_layer(doc_->selection().layer);
  message("undo " + l);
}

void App::redo() {
  if (busy() || !doc_->can_redo()) return;
  const std::string l = doc_->redo_label();
  doc_->redo();
  select_layer(doc_->selection().layer);
  message("redo " + l);
}

void App::request_quit() {
  if (doc_->dirty() && !script_) {
    pending_open_.clear();
    quit_requested_ = true;
    ask_unsaved_ = true;
    return;
  }
  quit_ = true;
}

void App::shortcuts() {
  ImGuiIO& io = ImGui::GetIO();
  if (io.WantTextInput || dialog_) return;  // a file dialog takes the keys (Esc cancels it)
  const bool ctrl = io.KeyCtrl, shift = io.KeyShift;
  if (ctrl && ImGui::IsKeyPressed(GLFW_KEY_Z, false)) shift ? redo() : undo();
  if (ctrl && ImGui::IsKeyPressed(GLFW_KEY_Y, false)) redo();
  if (ctrl && ImGui::IsKeyPressed(GLFW_KEY_S, false))
    shift ? open_file_dialog(BrowsePurpose::kSaveProject) : save("");
  if (ctrl && ImGui::IsKeyPressed(GLFW_KEY_O, false)) open_file_dialog(BrowsePurpose::kOpen);
  if (ctrl && ImGui::IsKeyPressed(GLFW_KEY_Q, false)) request_quit();
  if (!ctrl && ImGui::IsKeyPressed(GLFW_KEY_N, false)) new_layer_here("");
  if (!ctrl && ImGui::IsKeyPressed(GLFW_KEY_F, false)) frame_region();
  if (!ctrl && ImGui::IsKeyPressed(GLFW_KEY_HOME, false)) frame_all();
  if (!ctrl && ImGui::IsKeyPressed(GLFW_KEY_DELETE, false) && doc_->selection().layer &&
      doc_->selection().handle)
    remove_handle(*doc_->selection().handle);
  if (ImGui::IsKeyPressed(GLFW_KEY_ESCAPE, false)) maximized_ = 0;
}

void App::tick_autosave() {
  try {
    if (auto p = autosaver_->tick(*doc_)) status_ = "autosaved to " + p->string();
  } catch (const Error& e) {
    message(std::string("autosave failed: ") + e.what(), true);
  }
}

void App::bake(const std::string& path) {
  const OrbitView v = free_view_;
  const FieldView fv(v, free_params());
  auto model = std::make_shared<Model>();
  start_job("baking", [this, v, fv, model, path]() -> std::function<void()> {
    doc_->deformed(fv, *model);             // read-only use of the document: edits are locked while busy
    from_y_up(*model, doc_->project().up);  // back to the model file's own frame
    save_model(path, *model);
    return [this, path, v] {
      message("baked the model as seen from " + std::to_string(rad_to_deg(v.azimuth)) + ", " +
              std::to_string(rad_to_deg(v.polar)) + " degrees to " + path);
    };
  });
}

void App::start_turntable(const std::string& path, int frames) {
  if (busy()) return;
  try {
    if (frames < 1 || frames > 10000)
      throw InputError("turntable: frames must lie in [1, 10000], got " + std::to_string(frames));
    Turntable t{
        std::make_unique<VideoWriter>(path, 24.0), frames, 0, options_.pane_size, path, nullptr, nullptr};
    t.gl = std::make_unique<Renderer>();
    t.gl->set_default_splat_rasterizer(options_.rasterizer);
    t.draw = std::make_unique<DeformedRenderer>(*t.gl);
    t.draw->set_field_path(options_.field);
    DeformedRenderer* from = model_holder(false);
    if (doc_->has_character()) {
      // a character is posed and deformed per frame (export_turntable_step)
    } else if (from) {
      t.draw->share_model(*from);  // no second upload
    } else {
      t.draw->set_model(doc_->model());
    }
    turntable_ = std::move(t);
  } catch (const Error& e) {
    message(std::string("turntable: ") + e.what(), true);
  }
}

void App::export_turntable_step() {
  if (!turntable_) return;
  Turntable& t = *turntable_;
  try {
    const OrbitView v{wrap_angle(free_view_.azimuth + 2 * M_PI * t.done / t.frames), free_view_.polar};
    OrbitParams p = free_params();
    p.width = p.height = t.size;
    const Camera cam = make_orbit_camera(v, p);
    const Image img = doc_->has_character()  // the character at the timeline's time, the field live
                          ? t.gl->render(doc_->scene(FieldView(v, cam.eye())), cam).rgba
                          : t.draw->render(doc_->field(), FieldView(v, p), cam).rgba;  // at this view
    t.writer->add_frame(img);
    if (++t.done == t.frames) {
      t.writer->finish();
      message("wrote turntable " + t.path + " (" + std::to_string(t.frames) + " frames)");
      turntable_uploads_ += t.gl->stats().splat_uploads;
      turntable_.reset();
    }
  } catch (const Error& e) {
    message(std::string("turntable: ") + e.what(), true);
    turntable_uploads_ += t.gl->stats().splat_uploads;
    turntable_.reset();
  }
}

// Frame time grows with the preview's splats (fixed costs aside): after an interaction whose median
// frame went over the budget, the next preview gets proportionally fewer splats (down to 1/16 of
// --preview-splats, at least 10000); well under it, twice as many (up to --preview-splats).
void App::adapt_preview() {
  std::vector<double> t = std::move(interactive_ms_);
  interactive_ms_.clear();
  if (options_.frame_budget_ms <= 0 || t.size() < 3 || !preview_.has_splats()) return;
  std::sort(t.begin(), t.end());
  const double median = t[t.size() / 2], budget = options_.frame_budget_ms;
  const size_t floor =
      std::max<size_t>(std::min<size_t>(10000, options_.preview_splats), options_.preview_splats / 16);
  size_t target = preview_target_;
  if (median > budget)
    target = std::max(floor, static_cast<size_t>(0.9 * budget / median * preview_target_));
  else if (median < 0.4 * budget)
    target = std::min(options_.preview_splats, 2 * preview_target_);
  if (target == preview_target_ || (target > 0.9 * preview_target_ && target < 1.1 * preview_target_)) return;
  preview_target_ = target;
  preview_ = preview_model(doc_->model(), preview_target_);
  ++preview_gen_;
  message("interactive preview: " + std::to_string(preview_.splats.size()) +
          " splats (the last interaction's " + "median frame took " +
          std::to_string(static_cast<int>(median)) + " ms, budget " +
          std::to_string(static_cast<int>(budget)) + " ms)");
}

void App::set_field_path(FieldPath path) {
  options_.field = path;
  for (PaneRender* p : {&layer_pane_, &free_pane_, &original_pane_}) {
    if (p->full) p->full->set_field_path(path);
    if (p->preview) p->preview->set_field_path(path);
    p->uploaded_key = p->drawn_key = ~0ull;  // deform again on the new path
  }
  if (turntable_) turntable_->draw->set_field_path(path);
  message(std::string("field: ") + field_path_name(path) +
          (path == FieldPath::kAuto ? " (GPU on a hardware GL with rig warps, else CPU)" : ""));
}

size_t App::model_uploads() const { return splat_uploads_total() - uploads_at_open_; }

size_t App::splat_uploads_total() const {
  size_t n = turntable_uploads_;
  for (const PaneRender* p : {&layer_pane_, &free_pane_, &original_pane_})
    for (const Renderer* r : {p->renderer.get(), p->preview_renderer.get()})
      if (r) n += r->stats().splat_uploads;
  if (turntable_) n += turntable_->gl->stats().splat_uploads;
  return n;
}

namespace {
// CPU time of the whole process (all threads, llvmpipe's included), ms: with other processes on the
// machine, a frame's wall time says little, its CPU time what the frame costs.
double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
}  // namespace

void App::frame() {
  const auto t0 = Clock::now();
  const double cpu0 = process_cpu_ms();
  // Idle: wait for input (at most 50 ms); never while work is pending.
  if (job_ || script_ || turntable_ || drag_)
    glfwPollEvents();
  else
    glfwWaitEventsTimeout(0.05);
  if (glfwWindowShouldClose(window_)) {
    glfwSetWindowShouldClose(window_, GLFW_FALSE);
    request_quit();
  }
  poll_job();
  tick_shot();
  tick_timeline();
  if (!dropped_.empty() && !busy()) {
    const std::string last = dropped_.back();  // several files: the last one
    dropped_.clear();
    open(last);
  }
  if (script_ && !busy()) script_->step();
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  shortcuts();
  if (doc_->model_revision() != seen_model_revision_) refresh_model();  // turned (up axis), or its undo
  update_renders();
  draw_menu();
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  const float menu_h = ImGui::GetFrameHeight(), status_h = ImGui::GetFrameHeightWithSpacing() + 6;
  const float panel_w = 330;
  ImGui::SetNextWindowPos(ImVec2(vp->Pos.x, vp->Pos.y + menu_h));
  ImGui::SetNextWindowSize(ImVec2(panel_w, vp->Size.y - menu_h - status_h));
  ImGui::Begin("Layers", nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  draw_layers_panel();
  draw_view_sphere();
  draw_timeline_panel();
  draw_shot_panel();
  ImGui::End();
  ImGui::SetNextWindowPos(ImVec2(vp->Pos.x + panel_w, vp->Pos.y + menu_h));
  ImGui::SetNextWindowSize(ImVec2(vp->Size.x - panel_w, vp->Size.y - menu_h - status_h));
  ImGui::Begin("Views", nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse |
                   ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoScrollbar);
  draw_panes();
  ImGui::End();
  draw_status_bar();
  draw_dialogs();
  ImGui::Render();
  int w, h;
  glfwGetFramebufferSize(window_, &w, &h);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glViewport(0, 0, w, h);
  glDisable(GL_SCISSOR_TEST);
  glClearColor(0.18f, 0.18f, 0.2f, 1.f);
  glClear(GL_COLOR_BUFFER_BIT);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  if (script_) script_->after_draw();
  glfwSwapBuffers(window_);
  export_turntable_step();
  tick_autosave();
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  frame_ms_ = frame_ms_ == 0 ? ms : 0.9 * frame_ms_ + 0.1 * ms;
  if (interactive_frame_) interactive_ms_.push_back(ms);
  if (script_) script_->frame_time(ms, process_cpu_ms() - cpu0);
}

int App::run() {
  while (!quit_) frame();
  if (job_) job_->result.wait();
  if (!doc_->dirty()) Autosaver::discard(*doc_);
  return script_ ? script_->exit_code() : exit_code_;
}

}  // namespace anamorph::studio
