// Small helpers shared by the subcommands: parsing "AZ,POLAR", "WxH", "R,G,B", "X,Y,Z"; loading a model
// by name (files or the built-in demo models); the orbit camera options and framing; progress.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/render/renderer.h"
#include "anamorph/view/headless.h"

namespace CLI {  // NOLINT(readability-identifier-naming): CLI11's namespace, declared here
class App;
}

namespace anamorph::cli {

// "30,-10" (degrees) → OrbitView in radians. Throws InputError naming the option and the text.
OrbitView parse_view(const std::string& text, const std::string& option = "--view");
// "800x600" → (800, 600); both in [1, 16384].
std::pair<int, int> parse_size(const std::string& text, const std::string& option = "--size");
// "1,1,1" or "255,255,255" → RGB in [0,1] (values > 1 are read as 0..255).
Eigen::Vector3f parse_color(const std::string& text, const std::string& option = "--background");
// "A,B" → two finite numbers.
Eigen::Vector2d parse_pair(const std::string& text, const std::string& option, const std::string& expected);
// "NEAR,FAR" → (near, far) with 0 ≤ near < far.
Eigen::Vector2f parse_range(const std::string& text, const std::string& option = "--depth-range");

// "X,Y,Z" → a finite world point (an orbit target).
Eigen::Vector3d parse_target(const std::string& text, const std::string& option = "--target");

// The orbit camera of every command that takes a view (render, rig, edit, bake, turntable): one set
// of options, one parser. add_camera_options registers --target, --radius and --fov on cmd;
// camera_params frames the model with them (anamorph/model/framing.h: the bulk of the model, at the
// distance where it fits) for a width × height image, and throws InputError naming the option for a
// bad target ("X,Y,Z", finite), a radius that is not positive and finite, or a field of view outside
// (0, 180) degrees. The camera may stand inside the model: the near plane clips what is behind it.
struct CameraArgs {
  std::string target;            // "X,Y,Z", world units of the model as turned Y-up; "" = framed
  std::optional<double> radius;  // orbit radius, world units; none = framed
  double fov = 50.0;             // vertical field of view, degrees
};
void add_camera_options(CLI::App& cmd, CameraArgs& args, const std::string& whose = "camera");
OrbitParams camera_params(const Model& model, const CameraArgs& args, int width, int height);

// --blend composition|vdg (override the project's blend mode) and --field auto|cpu|gpu (where the
// field runs) of the commands that draw a project (render -p, turntable, shot): one registration.
void add_field_options(CLI::App& cmd, std::string& blend, std::string& field,
                       const std::string& field_when = "");

// The options of every command that reads models (one place, added to each subcommand by main):
// --keep-invalid (SplatReadOptions::keep_invalid). add_model_read_options registers them on cmd.
void add_model_read_options(CLI::App& cmd);
const SplatReadOptions& model_read_options();

// A file path, or one of the built-in models: "demo" / "demo-splats" (Gaussian splats) and
// "demo-mesh" (the same character as a triangle mesh). See load_model_or_builtin. Read with
// model_read_options(); the reader's warnings (bad values found, ...) go to stderr, or to *info when
// info is not null (the caller reports them).
Model load_model_arg(const std::string& name, ModelReadInfo* info = nullptr);
// save_model, with a one-line warning on stderr naming the extra PLY data the format drops
// (save_model_drops).
void save_model_arg(const std::string& path, const Model& model);
// The tail of the commands that write a model (convert, bind): save_model_arg, then "wrote PATH
// (SUMMARY)" on stdout.
void write_model_arg(const std::string& path, const Model& model, const std::string& summary);

// A project with its model and field, as the project-level commands need it.
struct ProjectSession {
  std::string path;
  Project project;
  Model model;             // the undeformed model the project refers to
  DeformationField field;  // built from the project's layers
};
// Loads the project and its model (or model_override, e.g. another resolution of the same model);
// warns on stderr when the project's model changed since the project was made (checksum).
ProjectSession load_project_session(const std::string& path, const std::string& model_override = "");

// --region FILE and --pick X,Y (either may be empty) as a RegionRequest: FILE is a polygon file when
// it ends in .json ({"polygon": [[x, y], ...]} in the layer's pixels), a mask image otherwise. Throws
// InputError for both given, IoError / FormatError naming the file when it cannot be read.
RegionRequest region_arg(const std::string& region_file, const std::string& pick);

// One line saying what the silhouette left out (faint splats, specks) and the region, for stdout and
// the --preview caption.
std::string silhouette_report(const Rig& rig, const SilhouetteOptions& options, double min_opacity,
                              size_t faint);

// The headless GL context and renderer, created on first use (commands that never render need no GL):
// the library's facade (anamorph/view/headless.h), shared with the Python module. gl.renderer(),
// gl.mask_renderer() for author_layer, gl.deformed(model, path) for a DeformedRenderer.
using Gl = HeadlessRenderer;

// A one-line progress bar on stderr ("label [#####     ] 12/40"), silent when stderr is no terminal
// unless force is set.
class Progress {
 public:
  Progress(std::string label, size_t total);
  void step(size_t done);
  void finish();

 private:
  std::string label_;
  size_t total_;
  bool tty_;
  int last_percent_ = -1;
};

}  // namespace anamorph::cli
