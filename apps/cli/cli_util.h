// Small helpers shared by the subcommands: parsing "AZ,POLAR", "WxH", "R,G,B"; loading a model by
// name (files or the built-in demo models); choosing an orbit camera that frames the model; progress.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/model/model.h"

namespace anamorph::cli {

// "30,-10" (degrees) → OrbitView in radians. Throws InputError naming the option and the text.
OrbitView parse_view(const std::string& text, const std::string& option = "--view");
// "800x600" → (800, 600); both in [1, 16384].
std::pair<int, int> parse_size(const std::string& text, const std::string& option = "--size");
// "1,1,1" or "255,255,255" → RGB in [0,1] (values > 1 are read as 0..255).
Eigen::Vector3f parse_color(const std::string& text, const std::string& option = "--background");
// "NEAR,FAR" → (near, far) with 0 ≤ near < far.
Eigen::Vector2f parse_range(const std::string& text, const std::string& option = "--depth-range");

// A file path, or one of the built-in models: "demo" / "demo-splats" (Gaussian splats) and
// "demo-mesh" (the same character as a triangle mesh).
Model load_model_arg(const std::string& name);
bool is_builtin_model(const std::string& name);

struct FramingOptions {
  std::optional<double> radius;  // world units; default: frames the whole model
  double fov_deg = 50.0;
  int width = 800, height = 800;
};
// Orbit parameters that look at the model's bounding-box centre from far enough to see all of it.
OrbitParams frame_model(const Model& model, const FramingOptions& options);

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
