// The headless drawing facade of the CLI and the Python module: one offscreen GL context
// (HeadlessContext, EGL) and one Renderer on it, both created on first use — a command or a call
// that never draws opens no GL — and the model upload every deformed draw starts with.
//
// Not thread-safe: one thread at a time may use it (the Python module holds a lock around each use
// and releases the context from the thread after it). The context is made current again whenever the
// calling thread differs from the last one, or after release_current().
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <thread>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/model/model.h"
#include "anamorph/render/renderer.h"
#include "anamorph/view/deformed_renderer.h"

namespace anamorph {

class HeadlessRenderer {
 public:
  HeadlessRenderer();
  ~HeadlessRenderer();
  HeadlessRenderer(const HeadlessRenderer&) = delete;
  HeadlessRenderer& operator=(const HeadlessRenderer&) = delete;

  // The renderer, its context current on the calling thread. Creates both on the first call; throws
  // anamorph::Error when no GL context can be made (HeadlessContext's message).
  Renderer& renderer();
  // Coverage masks of the renderer (RenderResult::mask) drawing only camera depths in depth_range
  // when set: the MaskRenderer that author_layer takes (anamorph/project/pipeline.h; the same
  // std::function type). It calls renderer() when called, not now.
  std::function<Image(const Model&, const Camera&, const std::optional<Eigen::Vector2f>&)> mask_renderer();
  // A DeformedRenderer on renderer() holding `model` (uploaded once) and drawing with the field on
  // `path`: the start of `render -p`, turntables and contact sheets. It must not outlive this object.
  std::unique_ptr<DeformedRenderer> deformed(const Model& model, FieldPath path = FieldPath::kAuto);
  // Releases the context from the calling thread, so that another thread may make it current (EGL
  // refuses a context current elsewhere); the next renderer() makes it current again. No-op before
  // the first renderer().
  void release_current();

 private:
  std::unique_ptr<HeadlessContext> context_;
  std::unique_ptr<Renderer> renderer_;
  std::thread::id thread_;  // where context_ was last made current
};

}  // namespace anamorph
