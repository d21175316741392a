// Handle scripts from Python objects, with the semantics of the CLI's --handles files
// (anamorph/rig/handle_script.h), and the headless GL renderer the module shares between calls.
#pragma once

#include <pybind11/pybind11.h>

#include <mutex>

#include "anamorph/project/pipeline.h"
#include "anamorph/render/renderer.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/view/headless.h"

namespace anamorph::python {

namespace py = pybind11;

// A handle script from a dict {"handles": [...]}, a list of dicts {"at": (x, y), "translate": (dx, dy),
// "rotate_deg": a}, or an array (N, 2) (points pinned at rest), (N, 4) (x, y, dx, dy) or (N, 5)
// (… rotate_deg), validated against a width × height image exactly as a script file is (unknown keys,
// points outside the image, NaNs and duplicates are errors naming the entry). Throws FormatError /
// InputError naming "handles".
// auto_mirror_line: the line of "mirror_line": "auto" (see parse_handle_script).
HandleScript handle_script(py::handle obj, int width, int height,
                           const MirrorLineSource& auto_mirror_line = {});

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

// The module's one headless renderer (anamorph/view/headless.h: context, renderer, model upload),
// created on first use; hold the lock while using it (GL calls are serialised; the context follows
// the calling thread, and is released from it when the lock goes).
class Gl : public HeadlessRenderer {
 public:
  static Gl& instance();
  GlLock lock();

 private:
  Gl() = default;
  std::mutex mutex_;
};

}  // namespace anamorph::python
