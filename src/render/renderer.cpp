// The renderer: set-up, framebuffer, frame orchestration (near/far planes, passes) and read-back.
// The passes: splat_pass.cpp and mesh_pass.cpp. Conventions: anamorph/render/renderer.h.
#include "anamorph/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "renderer_impl.h"
#include "shaders.h"

namespace anamorph {

namespace {

constexpr int kMaxImageSide = 16384;

void validate_camera(const Camera& c) {
  if (c.width < 1 || c.height < 1 || c.width > kMaxImageSide || c.height > kMaxImageSide)
    throw InputError("renderer: image size must be between 1 and " + std::to_string(kMaxImageSide) +
                     " px per side, got " + std::to_string(c.width) + "x" + std::to_string(c.height));
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy) || !std::isfinite(c.cx) ||
      !std::isfinite(c.cy))
    throw InputError("renderer: camera intrinsics must be finite with fx, fy > 0, got fx=" +
                     std::to_string(c.fx) + " fy=" + std::to_string(c.fy));
  if (!c.R.allFinite() || !c.t.allFinite()) throw InputError("renderer: camera pose must be finite");
}

// GL projection from K: a camera-space point lands at pixel camera.project(p), rows flipped so that
// image row 0 (top) is GL's last row; depth maps [n, f] to [-1, 1].
Eigen::Matrix4f projection_from_intrinsics(const Camera& c, float n, float f) {
  Eigen::Matrix4f P = Eigen::Matrix4f::Zero();
  P(0, 0) = static_cast<float>(2.0 * c.fx / c.width);
  P(0, 2) = static_cast<float>(2.0 * c.cx / c.width - 1.0);
  P(1, 1) = static_cast<float>(-2.0 * c.fy / c.height);
  P(1, 2) = static_cast<float>(1.0 - 2.0 * c.cy / c.height);
  P(2, 2) = (f + n) / (f - n);
  P(2, 3) = -2.f * f * n / (f - n);
  P(3, 2) = 1.f;
  return P;
}

}  // namespace

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  if (epoxy_gl_version() < 45)
    throw Error("renderer: needs a current OpenGL 4.5 context, got version " +
                std::to_string(epoxy_gl_version()) +
                " (headless: use HeadlessContext; packages "
                "libegl1 libegl-mesa0 libgl1-mesa-dri)");
  impl_->splat_project = gl::make_compute_program("splat projection", shaders::kSplatProject);
  impl_->splat_draw = gl::make_program("splat quads", shaders::kSplatVertex, shaders::kSplatFragment);
  impl_->mesh_program = gl::make_program("mesh", shaders::kMeshVertex, shaders::kMeshFragment);
  for (const auto& [format, program] :
       {std::pair{"rgba16f", &impl_->splat_tiles_f16}, std::pair{"rgba8", &impl_->splat_tiles_u8}}) {
    std::string src = shaders::kSplatTiles;
    src.replace(src.find("IMAGE_FORMAT"), 12, format);
    for (size_t at = src.find("TILE_SIZE"); at != std::string::npos; at = src.find("TILE_SIZE"))
      src.replace(at, 9, std::to_string(shaders::kTileSize));
    *program = gl::make_compute_program("splat tiles", src.c_str());
  }
  const char* gl_renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const std::string name = gl_renderer ? gl_renderer : "";
  impl_->software_gl = name.find("llvmpipe") != std::string::npos ||
                       name.find("softpipe") != std::string::npos ||
                       name.find("SwiftShader") != std::string::npos;
  impl_->empty_vao = gl::make_vertex_array();
  glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &impl_->max_dispatch_x);
  glGetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &impl_->max_texture_buffer);
  gl::check_error("initialisation");
}

Renderer::~Renderer() = default;

bool Renderer::software_gl() const { return impl_->software_gl; }

const RendererStats& Renderer::stats() const { return impl_->stats; }
void Renderer::set_profiling(bool on) { impl_->profiling = on; }
void Renderer::set_default_splat_rasterizer(SplatRasterizer method) { impl_->default_rasterizer = method; }
unsigned int Renderer::color_texture() const { return impl_->color.get(); }
unsigned int Renderer::framebuffer() const { return impl_->fbo.get(); }

void Renderer::upload(const Model& model) {
  upload_splats(model.splats);
  const double splat_ms = impl_->stats.upload_ms;
  upload_meshes(model.meshes);
  impl_->stats.upload_ms += splat_ms;
}

void Renderer::share_model(const Renderer& source) {
  if (&source == this) return;
  const auto t0 = Clock::now();
  impl_->share_splats(*source.impl_);
  impl_->share_meshes(*source.impl_);
  impl_->stats.upload_ms = ms_since(t0);
}

void Renderer::Impl::ensure_framebuffer(int w, int h, bool use_float) {
  if (fbo.get() && w == fb_width && h == fb_height && use_float == fb_float) return;
  GLint max_rb = 0, max_tex = 0, vp[2] = {0, 0};
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_tex);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, vp);
  const int limit = std::min({max_rb, max_tex, vp[0], vp[1]});
  if (w > limit || h > limit)
    throw InputError("renderer: image size " + std::to_string(w) + "x" + std::to_string(h) +
                     " exceeds this GL's limit of " + std::to_string(limit) + " px per side");
  fbo.reset();
  color.reset();
  depth.reset();
  color = gl::make_texture(GL_TEXTURE_2D);
  glTextureStorage2D(color.get(), 1, use_float ? GL_RGBA16F : GL_RGBA8, w, h);
  glTextureParameteri(color.get(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(color.get(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  depth = gl::make_texture(GL_TEXTURE_2D);
  glTextureStorage2D(depth.get(), 1, GL_DEPTH_COMPONENT32F, w, h);
  glTextureParameteri(depth.get(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);  // complete: the tiles read it
  glTextureParameteri(depth.get(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  GLuint id = 0;
  glCreateFramebuffers(1, &id);
  fbo = gl::Framebuffer(id);
  glNamedFramebufferTexture(id, GL_COLOR_ATTACHMENT0, color.get(), 0);
  glNamedFramebufferTexture(id, GL_DEPTH_ATTACHMENT, depth.get(), 0);
  const GLenum status = glCheckNamedFramebufferStatus(id, GL_FRAMEBUFFER);
  gl::check_error("creating the framebuffer");
  if (status != GL_FRAMEBUFFER_COMPLETE)
    throw Error("renderer: framebuffer " + std::to_string(w) + "x" + std::to_string(h) +
                " is incomplete (status " + std::to_string(status) + ")");
  fb_width = w;
  fb_height = h;
  fb_float = use_float;
}

void Renderer::draw(const Camera& cam, const RenderOptions& opt) {
  validate_camera(cam);
  if (opt.depth_range) {
    const Eigen::Vector2f r = *opt.depth_range;
    if (!r.allFinite() || r[0] < 0.f || !(r[0] < r[1]))
      throw InputError("renderer: depth range must satisfy 0 <= near < far, got [" + std::to_string(r[0]) +
                       ", " + std::to_string(r[1]) + "]");
  }
  if (!opt.background.allFinite()) throw InputError("renderer: background colour must be finite");
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  m.stats.sort_ms = 0;
  m.stats.splat_project_ms = 0;
  m.stats.splats_culled = m.stats.splats_drawn = 0;
  m.drawn_count = 0;
  m.ensure_framebuffer(cam.width, cam.height, opt.float_framebuffer);
  m.background = opt.background;

  GLint prev_draw = 0, prev_read = 0, prev_vp[4] = {0, 0, 0, 0};
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &prev_draw);
  glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &prev_read);
  glGetIntegerv(GL_VIEWPORT, prev_vp);
  glBindFramebuffer(GL_FRAMEBUFFER, m.fbo.get());
  glViewport(0, 0, cam.width, cam.height);
  glDisable(GL_SCISSOR_TEST);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDepthMask(GL_TRUE);
  const float clear_color[4] = {0.f, 0.f, 0.f, 0.f};
  glClearNamedFramebufferfv(m.fbo.get(), GL_COLOR, 0, clear_color);
  glClearNamedFramebufferfi(m.fbo.get(), GL_DEPTH_STENCIL, 0, 1.f, 0);

  // Near and far planes: enclose what was uploaded (camera z of its bounding box), cut to the range.
  const bool meshes = opt.draw_meshes && !m.meshes.empty();
  const bool splats = opt.draw_splats && m.splat_positions.rows() > 0;
  Bounds b;
  if (meshes && m.mesh_bounds.valid) {
    b.extend(m.mesh_bounds.min);
    b.extend(m.mesh_bounds.max);
  }
  if (splats && m.splat_bounds.valid) {
    b.extend(m.splat_bounds.min);
    b.extend(m.splat_bounds.max);
  }
  float z_lo = std::numeric_limits<float>::infinity(), z_hi = -z_lo;
  if (b.valid)
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? b.max.x() : b.min.x(), (c & 2) ? b.max.y() : b.min.y(),
                                   (c & 4) ? b.max.z() : b.min.z());
      const float z = static_cast<float>(cam.to_camera(corner).z());
      z_lo = std::min(z_lo, z);
      z_hi = std::max(z_hi, z);
    }
  float range_lo = 0.f, range_hi = std::numeric_limits<float>::infinity();
  if (opt.depth_range) {
    range_lo = (*opt.depth_range)[0];
    range_hi = (*opt.depth_range)[1];
  }
  float f = std::min(z_hi, range_hi) * 1.01f + 1e-6f;
  float n = std::max({z_lo * 0.99f, range_lo * 0.999f, f * 1e-5f});
  if (b.valid && z_hi > 0.f && n < f) {
    const Eigen::Matrix4f proj = projection_from_intrinsics(cam, n, f);
    if (meshes) m.draw_meshes(cam, proj, opt, range_lo, range_hi);
    if (splats) m.draw_splats(cam, n, f, opt, meshes);
  }
  glFinish();
  gl::check_error("drawing");
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(prev_draw));
  glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(prev_read));
  glViewport(prev_vp[0], prev_vp[1], prev_vp[2], prev_vp[3]);
  glUseProgram(0);
  m.has_frame = true;
  m.stats.draw_ms = ms_since(t0) - m.stats.sort_ms;
}

std::vector<uint32_t> Renderer::draw_order() const {
  const Impl& m = *impl_;
  std::vector<uint32_t> ids(m.drawn_count);
  if (!ids.empty())
    glGetNamedBufferSubData(m.order.buffer(), 0, static_cast<GLsizeiptr>(ids.size() * sizeof(uint32_t)),
                            ids.data());
  gl::check_error("reading the draw order back");
  return ids;
}

RenderResult Renderer::read_back() {
  Impl& m = *impl_;
  if (!m.has_frame) throw Error("renderer: read_back() before any draw()");
  const auto t0 = Clock::now();
  const int w = m.fb_width, h = m.fb_height;
  std::vector<float> px(static_cast<size_t>(w) * h * 4);
  GLint prev_read = 0;
  glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &prev_read);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m.fbo.get());
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, px.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(prev_read));
  gl::check_error("reading pixels back");
  RenderResult r;
  r.rgba = Image(w, h, 4);
  r.mask = Image(w, h, 1);
  const Eigen::Vector3f bg = m.background.cwiseMax(0.f).cwiseMin(1.f);
  auto to_byte = [](float v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f)); };
  tbb::parallel_for(tbb::blocked_range<int>(0, h, 16), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      const float* src = px.data() + static_cast<size_t>(h - 1 - y) * w * 4;  // GL row 0 is the bottom
      uint8_t* dst = r.rgba.pixel(0, y);
      uint8_t* msk = r.mask.pixel(0, y);
      for (int x = 0; x < w; ++x, src += 4, dst += 4) {
        const float a = std::clamp(src[3], 0.f, 1.f);
        for (int c = 0; c < 3; ++c) dst[c] = to_byte(src[c] + (1.f - a) * bg[c]);
        dst[3] = to_byte(a);
        msk[x] = dst[3];
      }
    }
  });
  m.stats.readback_ms = ms_since(t0);
  return r;
}

RenderResult Renderer::render(const Model& model, const Camera& camera, const RenderOptions& options) {
  validate_camera(camera);
  upload(model);
  draw(camera, options);
  return read_back();
}

RenderResult Renderer::render(const Model& model, const OrbitView& view, const OrbitParams& params,
                              const RenderOptions& options) {
  return render(model, make_orbit_camera(view, params), options);
}

RenderResult render_headless(const Model& model, const Camera& camera, const RenderOptions& options) {
  validate_camera(camera);
  HeadlessContext context;
  Renderer renderer;
  return renderer.render(model, camera, options);
}

}  // namespace anamorph
