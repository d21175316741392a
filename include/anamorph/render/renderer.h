// OpenGL 4.5 renderer for splats and meshes (the only GL code of the project besides the studio).
// It draws into its own framebuffer, so the same code serves headless runs (HeadlessContext, EGL
// surfaceless) and the studio's window (its GLFW context): it needs a current GL 4.5 context.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/model/model.h"

namespace anamorph {

struct RenderOptions {
  Eigen::Vector3f background = Eigen::Vector3f::Ones();  // RGB in [0,1], default white
  // Only geometry whose camera depth z lies in [near, far] is drawn (the paper's "cutting plane").
  std::optional<Eigen::Vector2f> depth_range;
};

struct RenderResult {
  Image rgba;  // width × height × 4, straight (non-premultiplied) colour over the background
  Image mask;  // width × height × 1, coverage (accumulated alpha) 0..255; 0 where nothing was drawn
};

// Creates and owns a headless GL 4.5 core context (EGL, surfaceless Mesa or a GPU) and makes it
// current on the calling thread. Throws anamorph::Error with a clear message when none can be had.
class HeadlessContext {
 public:
  HeadlessContext();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;
  void make_current();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class Renderer {
 public:
  Renderer();  // needs a current GL context
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders the model (splats and meshes together, depth-composited) and reads the image back.
  RenderResult render(const Model& model, const Camera& camera, const RenderOptions& options = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace anamorph
