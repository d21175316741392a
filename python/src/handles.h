// Handle scripts from Python objects, with the semantics of the CLI's --handles files
// (anamorph/rig/handle_script.h), and the headless GL renderer the module shares between calls.
#pragma once

#include <pybind11/pybind11.h>

#include <mutex>

#include "anamorph/project/pipeline.h"
#include "anamorph/render/renderer.h"
#include "anamorph/rig/handle_script.h"

namespace anamorph::python {

namespace py = pybind11;

// A handle script from a dict {"handles": [...]}, a list of dicts {"at": (x, y), "translate": (dx, dy),
// "rotate_deg": a}, or an array (N, 2) (points pinned at rest), (N, 4) (x, y, dx, dy) or (N, 5)
// (… rotate_deg), validated against a width × height image exactly as a script file is (unknown keys,
// points outside the image, NaNs and duplicates are errors naming the entry). Throws FormatError /
// InputError naming "handles".
HandleScript handle_script(py::handle obj, int width, int height);

class Gl;

// Gl::lock()'s guard: while it lives the calling thread owns the GL context; when it goes, the context
// is released from this thread (so that another thread, e.g. a Dask worker's, may take it) and unlocked.
class GlLock {
 public:
  GlLock(Gl& gl, std::mutex& mutex) : gl_(gl), lock_(mutex) {}
  ~GlLock();
  GlLock(const GlLock&) = delete;
  GlLock& operator=(const GlLock&) = delete;

 private:
  Gl& gl_;
  std::unique_lock<std::mutex> lock_;
};

// The module's one headless GL context and renderer, created on first use and made current on the
// calling thread; hold the lock while using the renderer (GL calls are serialised; objects made with
// the renderer must go before the lock does).
class Gl {
 public:
  static Gl& instance();
  GlLock lock();
  Renderer& renderer();          // needs lock() held; throws anamorph::Error when no GL context can be made
  MaskRenderer mask_renderer();  // for author_layer; needs lock() held while it is used

 private:
  friend class GlLock;
  std::mutex mutex_;
  std::unique_ptr<HeadlessContext> context_;
  std::unique_ptr<Renderer> renderer_;
};

}  // namespace anamorph::python
