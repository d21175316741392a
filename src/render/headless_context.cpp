// Headless OpenGL 4.5 core context through EGL: a GPU (EGL device platform) first, then Mesa's
// surfaceless platform (llvmpipe on machines without a GPU), then the default display.
#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/renderer.h"

namespace anamorph {

struct HeadlessContext::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  EGLSurface surface = EGL_NO_SURFACE;  // a 1×1 pbuffer, only when surfaceless contexts are missing
  std::string description;
  // The EGL context current on this thread before ours (restored when ours goes away).
  EGLDisplay prev_display = EGL_NO_DISPLAY;
  EGLContext prev_context = EGL_NO_CONTEXT;
  EGLSurface prev_draw = EGL_NO_SURFACE, prev_read = EGL_NO_SURFACE;
};

namespace {

// EGL displays are process-wide singletons per platform: eglTerminate would destroy the contexts of
// every other HeadlessContext on the same display, so displays are reference counted here.
std::mutex g_display_mutex;
std::map<EGLDisplay, int> g_display_refs;

void release_display(EGLDisplay dpy) {
  std::lock_guard lock(g_display_mutex);
  auto it = g_display_refs.find(dpy);
  if (it != g_display_refs.end() && --it->second > 0) return;
  if (it != g_display_refs.end()) g_display_refs.erase(it);
  eglTerminate(dpy);
}

std::string egl_error_string(EGLint e) {
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default:
      return "EGL error " + std::to_string(e);
  }
}

// Tries to create a GL 4.5 core context on an already obtained display; on success fills impl.
bool try_display(EGLDisplay dpy, const std::string& what, HeadlessContext::Impl& impl, std::string& log) {
  if (dpy == EGL_NO_DISPLAY) {
    log += "  " + what + ": no display\n";
    return false;
  }
  EGLint major = 0, minor = 0;
  if (!eglInitialize(dpy, &major, &minor)) {
    log += "  " + what + ": eglInitialize failed (" + egl_error_string(eglGetError()) + ")\n";
    return false;
  }
  {
    std::lock_guard lock(g_display_mutex);
    ++g_display_refs[dpy];
  }
  auto fail = [&](const std::string& step) {
    log += "  " + what + ": " + step + " failed (" + egl_error_string(eglGetError()) + ")\n";
    release_display(dpy);
    return false;
  };
  if (!eglBindAPI(EGL_OPENGL_API)) return fail("eglBindAPI(EGL_OPENGL_API)");
  const bool surfaceless = epoxy_has_egl_extension(dpy, "EGL_KHR_surfaceless_context");
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE,
                                   surfaceless ? 0 : EGL_PBUFFER_BIT,
                                   EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT,
                                   EGL_RED_SIZE,
                                   8,
                                   EGL_GREEN_SIZE,
                                   8,
                                   EGL_BLUE_SIZE,
                                   8,
                                   EGL_NONE};
  EGLConfig config = nullptr;
  EGLint n_configs = 0;
  if (!eglChooseConfig(dpy, config_attribs, &config, 1, &n_configs) || n_configs < 1) {
    if (!epoxy_has_egl_extension(dpy, "EGL_KHR_no_config_context") || !surfaceless)
      return fail("eglChooseConfig (no OpenGL-capable config)");
    config = nullptr;  // EGL_NO_CONFIG_KHR
  }
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                4,
                                EGL_CONTEXT_MINOR_VERSION,
                                5,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, ctx_attribs);
  if (ctx == EGL_NO_CONTEXT) return fail("eglCreateContext(OpenGL 4.5 core)");
  EGLSurface surf = EGL_NO_SURFACE;
  if (!surfaceless) {
    const EGLint pb_attribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    surf = eglCreatePbufferSurface(dpy, config, pb_attribs);
    if (surf == EGL_NO_SURFACE) {
      eglDestroyContext(dpy, ctx);
      return fail("eglCreatePbufferSurface");
    }
  }
  if (!eglMakeCurrent(dpy, surf, surf, ctx)) {
    if (surf != EGL_NO_SURFACE) eglDestroySurface(dpy, surf);
    eglDestroyContext(dpy, ctx);
    return fail("eglMakeCurrent");
  }
  if (epoxy_gl_version() < 45) {
    log += "  " + what + ": context reports OpenGL " + std::to_string(epoxy_gl_version()) + ", need 4.5\n";
    eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (surf != EGL_NO_SURFACE) eglDestroySurface(dpy, surf);
    eglDestroyContext(dpy, ctx);
    release_display(dpy);
    return false;
  }
  impl.display = dpy;
  impl.context = ctx;
  impl.surface = surf;
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const char* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  impl.description = what + ": " + (renderer ? renderer : "?") + ", OpenGL " + (version ? version : "?");
  return true;
}

}  // namespace

HeadlessContext::HeadlessContext() : impl_(std::make_unique<Impl>()) {
  impl_->prev_context = eglGetCurrentContext();
  if (impl_->prev_context != EGL_NO_CONTEXT) {
    impl_->prev_display = eglGetCurrentDisplay();
    impl_->prev_draw = eglGetCurrentSurface(EGL_DRAW);
    impl_->prev_read = eglGetCurrentSurface(EGL_READ);
  }
  std::string log;
  bool ok = false;
  // 1. EGL devices (a real GPU; Mesa also lists a software device here).
  if (epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_EXT_device_enumeration") &&
      epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_EXT_platform_device")) {
    EGLint n = 0;
    if (eglQueryDevicesEXT(0, nullptr, &n) && n > 0) {
      std::vector<EGLDeviceEXT> devices(static_cast<size_t>(n));
      eglQueryDevicesEXT(n, devices.data(), &n);
      for (EGLint i = 0; i < n && !ok; ++i) {
        EGLDisplay dpy =
            eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<size_t>(i)], nullptr);
        ok = try_display(dpy, "EGL device " + std::to_string(i), *impl_, log);
      }
    } else {
      log += "  EGL device platform: no devices\n";
    }
  } else {
    log += "  EGL device platform: not supported by this libEGL\n";
  }
  // 2. Mesa surfaceless (llvmpipe).
  if (!ok && epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay dpy = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    ok = try_display(dpy, "EGL surfaceless (Mesa)", *impl_, log);
  } else if (!ok) {
    log += "  EGL surfaceless platform: not supported by this libEGL\n";
  }
  // 3. Whatever the default display is.
  if (!ok) ok = try_display(eglGetDisplay(EGL_DEFAULT_DISPLAY), "EGL default display", *impl_, log);
  if (!ok)
    throw Error("no headless OpenGL 4.5 context available through EGL; tried:\n" + log +
                "Install a GPU driver with EGL, or Mesa's software renderer (Debian: libegl1 "
                "libegl-mesa0 libgl1-mesa-dri).");
}

HeadlessContext::~HeadlessContext() {
  if (!impl_ || impl_->display == EGL_NO_DISPLAY) return;
  const bool ours_current = eglGetCurrentContext() == impl_->context;
  if (ours_current) eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (impl_->surface != EGL_NO_SURFACE) eglDestroySurface(impl_->display, impl_->surface);
  if (impl_->context != EGL_NO_CONTEXT) eglDestroyContext(impl_->display, impl_->context);
  release_display(impl_->display);
  // Hand the thread back to whoever had a context before (e.g. render_headless inside an app).
  if (ours_current && impl_->prev_context != EGL_NO_CONTEXT)
    eglMakeCurrent(impl_->prev_display, impl_->prev_draw, impl_->prev_read, impl_->prev_context);
}

void HeadlessContext::make_current() {
  if (!eglMakeCurrent(impl_->display, impl_->surface, impl_->surface, impl_->context))
    throw Error("HeadlessContext::make_current: eglMakeCurrent failed (" + egl_error_string(eglGetError()) +
                ")");
}

void HeadlessContext::release_current() {
  if (eglGetCurrentContext() == impl_->context)
    eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

const std::string& HeadlessContext::description() const { return impl_->description; }

}  // namespace anamorph
