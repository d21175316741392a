// anamorph-studio: the authoring window. [SECTION] index of the implementation files:
//   app.cpp      frame loop, documents (open/save/recover), worker jobs, keyboard shortcuts
//   app_time.cpp the Shot panel's and the Timeline panel's actions (camera path; a character's time)
//   views.cpp    the four panes: rendering into the Renderer's FBOs, framing, the reference image
//   overlays.cpp pane 1's overlays (mesh, region, bones, cages, cuts, handles) and the panes' mouse input
//   app_actions.cpp  layer edits: handles and drags, regions (lasso, pick), shapes, mirror, turn layers
//   panels.cpp   menus, dialogs, the layers panel, the view-sphere widget, the status bar
//   script.cpp   the scripted session (`--script`), one command per frame through the UI's actions
// Everything that is not GL or ImGui lives in the document model (anamorph/studio/document.h).
#pragma once

#include <Eigen/Core>
#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/anim/camera_path.h"
#include "anamorph/io/video_io.h"
#include "anamorph/render/renderer.h"
#include "anamorph/rig/part_select.h"
#include "anamorph/studio/document.h"
#include "anamorph/studio/file_browser.h"
#include "anamorph/studio/script.h"
#include "anamorph/studio/session_files.h"
#include "anamorph/view/deformed_renderer.h"

struct GLFWwindow;

namespace anamorph::studio {

using Clock = std::chrono::steady_clock;

struct AppOptions {
  std::string open;          // model, project or built-in name to open at start ("" → demo)
  std::string script;        // session script to run (then the app quits at its end)
  ModelLoadOptions load;     // demo splat count
  int rig_size = 400;        // new layers' image size, px
  int pane_size = 400;       // render size of the free panes, px (maximised: up to 2×)
  double autosave_s = 30.0;  // autosave interval, seconds
  bool recent = true;        // keep ~/.config/anamorph/recent.json
  SplatRasterizer rasterizer = SplatRasterizer::kAuto;  // of the panes' renderers
  size_t preview_splats = 200000;  // while dragging/orbiting draw at most this many splats (0: always all)
  int preview_downscale = 2;       // and render the panes at 1/N of their size (1: full size)
  double frame_budget_ms = 100;    // interactive frames above it make the next preview smaller (0: off)
  FieldPath field = FieldPath::kAuto;  // where the panes evaluate the field (View > Field, `field`)
};

// One pane's renderer and what it last drew, so it re-renders only when something changed.
// The model is uploaded once for all panes (and its preview once more): the first pane to draw it
// uploads it, the others share that upload (DeformedRenderer::share_model) and keep only their own
// deformed geometry; per frame only that geometry is handed over.
struct PaneRender {
  std::unique_ptr<Renderer> renderer, preview_renderer;  // full model; its preview (created when needed)
  std::unique_ptr<DeformedRenderer> full, preview;
  uint64_t full_gen = 0, preview_gen = 0;  // App::model_gen_ / preview_gen_ each one holds (0: nothing)
  Renderer* shown = nullptr;               // the renderer that drew last (its texture is displayed)
  uint64_t uploaded_key = ~0ull, drawn_key = ~0ull;
  Camera camera;
  int display_width = 0;  // the pane's size in image px (camera.width is less while interactive)
  double deform_ms = 0, upload_ms = 0, draw_ms = 0, readback_ms = 0;
  FieldPath field_path = FieldPath::kCpu;  // the path the last deformation took
  // A skinned character is posed and deformed on the CPU (deform_character_model) and its meshes handed
  // to `renderer` directly: uploaded once per model (character_gen = App::model_gen_), then only their
  // vertices; character_key says what the renderer holds (the field's revision, view, clip and time).
  uint64_t character_gen = 0, character_key = ~0ull;
};

// A long task on a worker thread, applied on the UI thread when ready.
struct Job {
  std::string label;
  std::future<std::function<void()>> result;  // the returned function applies the result
  std::chrono::steady_clock::time_point started;
};

// The file dialog on screen (File > Open, Save as, Bake, Export turntable, View > Reference image):
// the in-window browser and what the dialog does with its answer (App::finish_file_dialog).
struct FileDialog {
  explicit FileDialog(FileBrowser b) : browser(std::move(b)) {}
  FileBrowser browser;
  std::string selected;              // the entry clicked once (open dialogs: what "Open" takes)
  std::vector<BrowserPlace> places;  // home and the folders of the recent files
  std::string path_field;            // the folder shown, editable (Enter goes there or takes the file)
  std::filesystem::path shown;       // the folder path_field was last set from
  std::optional<std::filesystem::path> confirm;  // the file the overwrite question is about
  std::string question;                          // that question
  std::string error;                             // the last problem, shown in red
  int frames = 72;                               // export: turntable frames
  float opacity = 0.5f;                          // reference: the image's opacity
  bool opened = false, close = false;            // the popup is up; it closes at its next frame
};

struct Drag {
  size_t layer = 0, handle = 0;
  Eigen::Vector2d start_translation = Eigen::Vector2d::Zero();
  double start_rotation = 0;
  bool moved = false;
};

class App {
 public:
  App(GLFWwindow* window, AppOptions options);
  ~App();
  // Runs until quit; returns the process exit code.
  int run();

  // ---- actions shared by the UI and the script (app.cpp / app_actions.cpp / views.cpp) ----
  void open(const std::string& path_or_name);  // asks about unsaved changes first (UI), see force
  void open_now(const std::string& path_or_name);
  void save(const std::string& path);  // "" → current path (Save As when untitled)
  void new_layer_here(const std::string& name);
  void add_handle_at_screen(const Eigen::Vector2d& px);  // px in the layer image, as shown (deformed)
  void begin_drag(size_t handle);
  void update_drag(const Eigen::Vector2d& delta_px, double delta_rotation);
  void end_drag();
  void remove_handle(size_t handle);
  // Pane 1's region tools: restrict the selected layer to a lasso polygon or to the part under a pixel
  // (px in the layer image), or lift the restriction; one undoable step each.
  void set_region(const RegionRequest& region);
  void lasso_region(std::vector<Eigen::Vector2d> polygon);  // the lasso tool released (layer px)
  void pick_part(const Eigen::Vector2d& px);                // the "pick part" tool clicked (layer px)
  // Layer > Mirror handle: the selected handle gets a partner across `line` (layer px; none: the
  // model's symmetry plane projected into the layer's image), moving mirrored with it.
  void mirror_selected_handle(std::optional<std::array<Eigen::Vector2d, 2>> line);
  // Layer > Mirror layer: the selected layer's mirror image through `plane` (auto, x, y, z, nx,ny,nz,d)
  // added on top.
  void mirror_selected_layer(const std::string& plane);
  // "Turn toward the camera": a turn layer of the selected layer's region (Document::new_turn_layer).
  void add_turn_layer(const TurnRequest& request);
  // Pane 1's bone, cage and cut tools (layer px, at rest): add them to the selected layer (a worker
  // job: re-mesh and weights; one undoable step), and turn a bone so that its tip points at px (a drag
  // of its tip: one undoable step per drag).
  void add_rig_shapes(RigShapes shapes);
  void drag_bone_tip(size_t bone, const Eigen::Vector2d& px);
  // The free view's radius, × the default framing's (the mouse wheel), clamped to [0.02, 20].
  void set_zoom(double radius_scale);
  void select_layer(std::optional<size_t> layer);
  void set_free_view(const OrbitView& v);
  // "Frame this": a double-click at px (image px of the pane at its full size) in pane 2 (the layer's
  // view), 3 or 4 (the free view): the free view orbits about the point of the model shown there
  // (pick_surface on the model as that pane draws it), keeping its direction (pane 2: the layer's) and
  // standing at the point's depth, so the point slides to the pane's centre at the same size. Nothing
  // there: a status message and no change. Returns whether the view moved.
  bool frame_point(int pane, const Eigen::Vector2d& px);
  // The free view fits what the selected layer acts on (its region, else its silhouette; the bulk
  // rule), keeping its direction (View > Frame region, F).
  void frame_region();
  // Back to the model's default framing (frame_model: the bulk's centre and radius; View > Frame all,
  // Home).
  void frame_all();
  const Eigen::Vector3d& free_target() const { return free_target_; }
  void go_to_layer_view(size_t layer);
  void undo();
  void redo();
  void request_quit();
  // A reference image (concept art, a photo) drawn over the layer panes; "" removes it.
  void set_reference(const std::string& path, float opacity);
  void bake(const std::string& path);                         // the model deformed for the free view (worker)
  void start_turntable(const std::string& path, int frames);  // one frame per UI frame, progress bar
  bool busy() const { return job_.has_value() || turntable_.has_value(); }
  void message(const std::string& text, bool error = false);
  // The file dialogs (panels.cpp): open one (in the folder it was last left in, else the project's,
  // else the current one); accept a typed path or a picked name as its Open/Save button or a
  // double-click does (returns what happened: a folder entered, the dialog done, the overwrite
  // question asked, or an error, also shown in the dialog); answer the overwrite question; cancel.
  void open_file_dialog(BrowsePurpose purpose);
  BrowseOutcome::Kind file_dialog_accept(const std::string& typed);
  BrowseOutcome::Kind file_dialog_accept_folder();  // export: the frames into the folder shown
  void file_dialog_confirm(bool replace);
  void file_dialog_cancel();
  // The Shot panel (app_time.cpp / panels.cpp): the document's camera path (Document::shot), every edit one
  // undoable command. Keying adds the free camera (its orbit pose) as a key at `t` (default: the
  // current shot time), replacing a key at that time. Scrubbing (shot_set_time) and playing fly panes 3
  // and 4 along the path: they draw the path's camera at the shot time, the field evaluated for it,
  // and the free orbit follows the path, so that orbiting by hand (which leaves the shot) starts there.
  void shot_add_key(std::optional<double> t = std::nullopt);
  void shot_move_key(size_t key, double t, bool merge = false);
  void shot_delete_key(size_t key);
  void shot_set_interpolation(PathInterpolation interpolation);
  void shot_set_time(double t);  // clamped to [0, last key]; shows the shot in panes 3 and 4
  void shot_play(bool play);
  void shot_load(const std::string& path);                   // any format read_camera_path reads
  void shot_save(const std::string& path, bool nerfstudio);  // our keyframe file / camera_path.json
  bool shot_view() const { return shot_view_ && !doc_->shot().keys.empty(); }
  void leave_shot_view() { shot_view_ = false, shot_playing_ = false; }
  // The Timeline panel (skinned characters; app_time.cpp / panels.cpp): the clip ("" = the rest pose), the
  // time (clamped to the clip), play / pause (the wall clock; a script: one frame per UI frame), loop,
  // the frame rate. The panes draw the character posed at the timeline's time with the field live; a
  // new layer is authored there. Errors (an unknown clip, no character) are status messages.
  void timeline_clip(const std::string& name);
  void timeline_time(double t);
  void timeline_play(bool play);
  void timeline_loop(bool loop);
  void timeline_fps(double fps);
  // The layer panel's anchor joint of the selected layer ("" = the root); one undoable step.
  void set_anchor(const std::string& joint);
  // Where the panes evaluate the field: auto (GPU on a hardware GL), cpu or gpu (View > Field).
  void set_field_path(FieldPath path);
  // GPU transfers of the document's model (its splats; its preview counted too) by the panes' and the
  // turntables' renderers since it was opened: 1 (2 with a preview) when the panes share one upload.
  size_t model_uploads() const;

 private:
  friend class ScriptRunner;
  // app.cpp
  void frame();
  void poll_job();
  void start_job(std::string label, std::function<std::function<void()>()> work);
  void shortcuts();
  void tick_autosave();
  void after_open();
  void refresh_model();  // framing, preview and uploads of the document's model (new or turned)
  void set_up_axis(UpAxis up);
  void export_turntable_step();
  // views.cpp
  void update_renders();
  DeformedRenderer* model_holder(bool preview);  // a pane's renderer already holding the model
  void adapt_preview();  // after an interaction: a preview that keeps the next one within the budget
  size_t splat_uploads_total() const;
  void draw_panes();
  void draw_pane(int pane, const char* title, float w, float h);
  OrbitParams free_params() const;
  OrbitParams free_params_at(int size) const;  // the free camera at size × size px (new layers: rig size)
  Image pane_image(int pane);
  // overlays.cpp
  void draw_layer_overlay(const Eigen::Vector2f& origin, float scale);
  void pane_input(int pane, const Eigen::Vector2f& origin, float scale);
  std::optional<size_t> handle_near(const Eigen::Vector2d& px, double radius_px) const;
  // panels.cpp
  void draw_menu();
  void draw_layers_panel();
  void draw_view_sphere();
  void draw_shot_panel();
  void tick_shot();  // playback: advance the shot time (app_time.cpp)
  void draw_timeline_panel();
  void tick_timeline();  // playback: advance the character's time (app_time.cpp)
  // A pane of a character: posed at the timeline's time, deformed at fv (deform) or not.
  void update_character_pane(PaneRender& p, const FieldView& fv, const Camera& cam, int display_width,
                             bool deform);
  void draw_status_bar();
  void draw_dialogs();
  void draw_file_dialog();
  void finish_file_dialog(const std::filesystem::path& path);

  GLFWwindow* window_;
  AppOptions options_;
  MaskRenderer mask_renderer_;
  std::unique_ptr<Renderer> mask_gl_;            // renders layer masks
  std::unique_ptr<DeformedRenderer> mask_draw_;  // on mask_gl_: the document's model, shared with the panes
  uint64_t mask_gen_ = 0;
  std::unique_ptr<Document> doc_;
  PaneRender layer_pane_, free_pane_, original_pane_;
  OrbitView free_view_{0.0, 0.17};
  double free_radius_scale_ = 1.0;  // the free view's radius, × framing_.radius (wheel, "frame this")
  Eigen::Vector3d free_target_ = Eigen::Vector3d::Zero();  // its orbit target (framing_'s at open)
  OrbitParams framing_;                                    // frame_model of the document's model at rig size
  Model preview_;              // preview_model of the document's model (empty: not needed)
  size_t preview_target_ = 0;  // its splat count (--preview-splats, lowered by adapt_preview)
  uint64_t preview_gen_ = 0;   // bumped when preview_ is rebuilt
  std::vector<double>
      interactive_ms_;               // wall times of the frames drawn from the preview since the last settle
  bool interactive_frame_ = false;   // this frame draws from the preview
  Clock::time_point last_change_{};  // last handle / camera change, for the preview to settle
  uint64_t seen_revision_ = 0;
  uint64_t model_gen_ = 0;            // bumped when a model is opened or turned (the panes upload it again)
  uint64_t seen_model_revision_ = 0;  // the document's model_revision() that model_gen_ reflects
  OrbitView seen_view_{};
  unsigned int reference_texture_ = 0;  // GL texture of the reference image (0: none)
  float reference_opacity_ = 0.5f;
  std::string reference_path_;
  bool share_free_ = false;  // pane 3 shows pane 2's render (same view and camera)
  int maximized_ = 0;        // 0: the 2×2 grid, else the pane shown alone
  std::optional<Drag> drag_;
  enum class PaneTool { kHandles, kLasso, kPick, kBone, kCage, kCut };
  PaneTool tool_ = PaneTool::kHandles;             // what a left click in pane 1 does
  SelectMode select_mode_ = SelectMode::kGrabCut;  // how "pick part" selects (grabcut / connected)
  double select_depth_ = 0.0;                      // GrabCut's depth threshold, world units (0: automatic)
  std::vector<Eigen::Vector2d> lasso_;             // the lasso being drawn, layer px
  std::vector<Eigen::Vector2d> poly_;  // the bone (its first point), cage or cut being drawn, layer px
  std::optional<size_t> tip_bone_;     // the bone whose tip is being dragged
  std::optional<Job> job_;
  std::optional<std::chrono::steady_clock::time_point> job_done_at_;
  std::unique_ptr<Autosaver> autosaver_;
  std::unique_ptr<RecentFiles> recent_;
  std::string status_, last_error_;
  double frame_ms_ = 0, last_job_ms_ = 0;
  std::vector<int> folds_;  // folded triangles of the selected layer
  bool quit_ = false, quit_requested_ = false;
  std::string pending_open_;  // waiting for the unsaved-changes answer
  bool ask_unsaved_ = false, ask_recover_ = false;
  std::optional<std::string> offer_recovery_;
  std::optional<FileDialog> dialog_;
  // The Shot panel's state (the path itself is the document's).
  double shot_time_ = 0;    // seconds
  bool shot_view_ = false;  // panes 3 and 4 show the shot's camera at shot_time_
  bool shot_playing_ = false;
  Clock::time_point shot_clock_{};  // playback: when shot_time_ was shot_clock_time_
  double shot_clock_time_ = 0;
  std::optional<size_t> shot_key_;      // the key selected in the panel
  Clock::time_point timeline_clock_{};  // timeline playback: the wall clock of the last advance
  std::vector<std::pair<BrowsePurpose, std::filesystem::path>> dialog_folders_;  // where each was left
  int exit_code_ = 0;
  // Turntable export in progress: one frame per UI frame.
  struct Turntable {
    std::unique_ptr<VideoWriter> writer;
    int frames = 72, done = 0, size = 400;
    std::string path;
    std::unique_ptr<Renderer> gl;            // its own renderer: the model is uploaded once
    std::unique_ptr<DeformedRenderer> draw;  // and deformed per frame
  };
  std::optional<Turntable> turntable_;
  std::unique_ptr<class ScriptRunner> script_;
  std::vector<std::string> pending_screenshots_;        // "paneN|window FILE", done after the frame is drawn
  std::vector<std::string> dropped_;                    // files dropped on the window (GLFW callback)
  size_t uploads_at_open_ = 0, turntable_uploads_ = 0;  // for model_uploads()
};

}  // namespace anamorph::studio
