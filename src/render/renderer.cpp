// The renderer: framebuffer, splat pass (CPU cull + radix sort, GPU projection, instanced quads),
// mesh pass, and read-back. See anamorph/render/renderer.h for the conventions.
#include "anamorph/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/render/depth_sort.h"
#include "anamorph/render/splat_projection.h"
#include "gl_util.h"
#include "shaders.h"

namespace anamorph {

namespace {

constexpr int kMaxImageSide = 16384;

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct GpuMesh {
  gl::VertexArray vao;
  gl::Buffer positions, normals, uvs, colors, indices;
  gl::Texture texture;
  GLsizei index_count = 0;
  bool has_texture = false, has_uvs = false, has_colors = false;
  Eigen::Vector4f factor = Eigen::Vector4f::Ones();
};

void validate_camera(const Camera& c) {
  if (c.width < 1 || c.height < 1 || c.width > kMaxImageSide || c.height > kMaxImageSide)
    throw InputError("renderer: image size must be between 1 and " + std::to_string(kMaxImageSide) +
                     " px per side, got " + std::to_string(c.width) + "x" + std::to_string(c.height));
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy) ||
      !std::isfinite(c.cx) || !std::isfinite(c.cy))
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

void upload_texture(GpuMesh& gm, const Image& img, const std::string& mesh_name) {
  if (img.empty()) return;
  const size_t expected = static_cast<size_t>(img.width) * img.height * img.channels;
  if (img.channels < 1 || img.channels > 4 || img.data.size() != expected)
    throw InputError("renderer: base-colour texture of mesh '" + mesh_name + "' is malformed (" +
                     std::to_string(img.width) + "x" + std::to_string(img.height) + "x" +
                     std::to_string(img.channels) + ", " + std::to_string(img.data.size()) + " bytes)");
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (img.width > max_size || img.height > max_size)
    throw InputError("renderer: texture of mesh '" + mesh_name + "' is larger than GL_MAX_TEXTURE_SIZE (" +
                     std::to_string(max_size) + ")");
  static constexpr GLenum kInternal[4] = {GL_R8, GL_RG8, GL_RGB8, GL_RGBA8};
  static constexpr GLenum kFormat[4] = {GL_RED, GL_RG, GL_RGB, GL_RGBA};
  gm.texture = gl::make_texture(GL_TEXTURE_2D);
  const GLuint tex = gm.texture.get();
  const int levels = 1 + static_cast<int>(std::floor(std::log2(std::max(img.width, img.height))));
  glTextureStorage2D(tex, levels, kInternal[img.channels - 1], img.width, img.height);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  // Image row 0 (top) goes to t = 0; sampling at (u, 1 − v) puts OBJ's v = 1 at the top.
  glTextureSubImage2D(tex, 0, 0, 0, img.width, img.height, kFormat[img.channels - 1], GL_UNSIGNED_BYTE,
                      img.data.data());
  if (img.channels == 1) {
    const GLint swz[4] = {GL_RED, GL_RED, GL_RED, GL_ONE};
    glTextureParameteriv(tex, GL_TEXTURE_SWIZZLE_RGBA, swz);
  } else if (img.channels == 2) {
    const GLint swz[4] = {GL_RED, GL_RED, GL_RED, GL_GREEN};
    glTextureParameteriv(tex, GL_TEXTURE_SWIZZLE_RGBA, swz);
  }
  glGenerateTextureMipmap(tex);
  glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_T, GL_REPEAT);
  gm.has_texture = true;
}

// Attaches a float attribute array (count × comps floats) to the VAO at `location`.
void attach_attribute(GLuint vao, gl::Buffer& buf, GLuint location, int comps, const float* data,
                      size_t count) {
  buf = gl::make_buffer();
  glNamedBufferData(buf.get(), static_cast<GLsizeiptr>(count * comps * sizeof(float)), data, GL_STATIC_DRAW);
  glVertexArrayVertexBuffer(vao, location, buf.get(), 0, static_cast<GLsizei>(comps * sizeof(float)));
  glVertexArrayAttribFormat(vao, location, comps, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(vao, location, location);
  glEnableVertexArrayAttrib(vao, location);
}

}  // namespace

struct Renderer::Impl {
  gl::Program splat_project, splat_draw, mesh_program;
  gl::VertexArray empty_vao;

  // Splats: GPU arrays (buffer textures) and what the CPU needs per frame.
  gl::BufferTexture pos{GL_RGB32F}, cov{GL_RGB32F}, logit{GL_R32F}, dc{GL_RGB32F}, rest{GL_RGB32F};
  gl::BufferTexture order{GL_R32UI}, projected{GL_RGBA32F};
  RowMatrix3f splat_positions;
  SplatUploadData splat_data;
  int sh_coeffs = 1;
  Bounds splat_bounds;
  SplatCullResult cull;
  DepthSorter sorter;

  std::vector<GpuMesh> meshes;
  Bounds mesh_bounds;

  gl::Framebuffer fbo;
  gl::Texture color, depth;
  int fb_width = 0, fb_height = 0;
  bool fb_float = true;
  bool has_frame = false;
  Eigen::Vector3f background = Eigen::Vector3f::Ones();

  RendererStats stats;
  GLint max_dispatch_x = 65535;
  bool profiling = false;
  GLint max_texture_buffer = 0;

  void ensure_framebuffer(int w, int h, bool use_float);
  void draw_meshes(const Camera& cam, const Eigen::Matrix4f& proj, const RenderOptions& opt, float z_lo,
                   float z_hi);
  void draw_splats(const Camera& cam, float n, float f, const RenderOptions& opt, bool depth_test);
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {
  if (epoxy_gl_version() < 45)
    throw Error("renderer: needs a current OpenGL 4.5 context, got version " +
                std::to_string(epoxy_gl_version()) + " (headless: use HeadlessContext; packages "
                "libegl1 libegl-mesa0 libgl1-mesa-dri)");
  impl_->splat_project = gl::make_compute_program("splat projection", shaders::kSplatProject);
  impl_->splat_draw = gl::make_program("splat quads", shaders::kSplatVertex, shaders::kSplatFragment);
  impl_->mesh_program = gl::make_program("mesh", shaders::kMeshVertex, shaders::kMeshFragment);
  impl_->empty_vao = gl::make_vertex_array();
  glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &impl_->max_dispatch_x);
  glGetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &impl_->max_texture_buffer);
  gl::check_error("initialisation");
}

Renderer::~Renderer() = default;

const RendererStats& Renderer::stats() const { return impl_->stats; }
void Renderer::set_profiling(bool on) { impl_->profiling = on; }
unsigned int Renderer::color_texture() const { return impl_->color.get(); }
unsigned int Renderer::framebuffer() const { return impl_->fbo.get(); }

void Renderer::upload(const Model& model) {
  upload_splats(model.splats);
  const double splat_ms = impl_->stats.upload_ms;
  upload_meshes(model.meshes);
  impl_->stats.upload_ms += splat_ms;
}

void Renderer::upload_splats(const SplatCloud& s) {
  const auto t0 = Clock::now();
  Impl& m = *impl_;
  const size_t n = s.size();
  const int coeffs = sh_coeff_count(s.sh_degree);
  if (s.sh_degree < 0 || s.sh_degree > 3)
    throw InputError("renderer: SH degree must be 0..3, got " + std::to_string(s.sh_degree));
  const auto rows = static_cast<Eigen::Index>(n);
  if (s.log_scales.rows() != rows || s.rotations.rows() != rows || s.opacity_logits.size() != rows ||
      s.sh_dc.rows() != rows || s.sh_rest.rows() != rows || s.sh_rest.cols() != 3 * (coeffs - 1))
    throw InputError("renderer: splat arrays disagree in size (" + std::to_string(n) +
                     " positions, SH degree " + std::to_string(s.sh_degree) + ", " +
                     std::to_string(s.sh_rest.cols()) + " higher-order SH columns)");
  const size_t rest_texels = n * static_cast<size_t>(coeffs - 1);
  if (static_cast<double>(std::max(rest_texels, 2 * n)) > static_cast<double>(m.max_texture_buffer))
    throw InputError("renderer: " + std::to_string(n) + " splats of SH degree " +
                     std::to_string(s.sh_degree) + " exceed GL_MAX_TEXTURE_BUFFER_SIZE (" +
                     std::to_string(m.max_texture_buffer) + " texels)");
  m.splat_data = prepare_splats(s);
  m.splat_positions = s.positions;
  m.sh_coeffs = coeffs;
  m.splat_bounds = Bounds{};
  for (Eigen::Index i = 0; i < rows; ++i)
    if (!std::isnan(m.splat_data.extent[static_cast<size_t>(i)]))
      m.splat_bounds.extend(s.positions.row(i).transpose());
  // SoA arrays go to the GPU as they are (row-major Eigen storage is contiguous).
  m.pos.upload(s.positions.data(), n * 3 * sizeof(float));
  m.cov.upload(m.splat_data.cov6.data(), n * 6 * sizeof(float));
  m.logit.upload(s.opacity_logits.data(), n * sizeof(float));
  m.dc.upload(s.sh_dc.data(), n * 3 * sizeof(float));
  m.rest.upload(s.sh_rest.data(), rest_texels * 3 * sizeof(float));
  gl::check_error("uploading splats");
  m.stats.splats_uploaded = n;
  m.stats.splats_skipped_invalid = m.splat_data.invalid;
  m.stats.upload_ms = ms_since(t0);
}

void Renderer::upload_meshes(const std::vector<TriMesh>& meshes) {
  const auto t0 = Clock::now();
  Impl& m = *impl_;
  m.meshes.clear();
  m.mesh_bounds = Bounds{};
  m.stats.mesh_triangles = 0;
  m.stats.mesh_faces_skipped = 0;
  for (const TriMesh& mesh : meshes) {
    if (mesh.empty() || mesh.faces.rows() == 0) continue;
    const Eigen::Index nv = mesh.vertices.rows();
    std::vector<uint32_t> idx;
    idx.reserve(static_cast<size_t>(mesh.faces.rows()) * 3);
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      bool finite = true;
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.faces(f, k);
        if (v < 0 || v >= nv)
          throw InputError("renderer: mesh '" + mesh.name + "' face " + std::to_string(f) +
                           " refers to vertex " + std::to_string(v) + " of " + std::to_string(nv));
        finite = finite && mesh.vertices.row(v).allFinite();
      }
      if (!finite) {
        ++m.stats.mesh_faces_skipped;
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        idx.push_back(static_cast<uint32_t>(mesh.faces(f, k)));
        m.mesh_bounds.extend(mesh.vertices.row(mesh.faces(f, k)).transpose());
      }
    }
    if (idx.empty()) continue;
    GpuMesh gm;
    gm.vao = gl::make_vertex_array();
    const GLuint vao = gm.vao.get();
    const auto count = static_cast<size_t>(nv);
    attach_attribute(vao, gm.positions, 0, 3, mesh.vertices.data(), count);
    if (mesh.normals.rows() == nv) {
      attach_attribute(vao, gm.normals, 1, 3, mesh.normals.data(), count);
    } else {
      const auto normals = compute_vertex_normals(mesh);
      attach_attribute(vao, gm.normals, 1, 3, normals.data(), count);
    }
    const bool has_uvs = mesh.uvs.rows() == nv;
    gm.has_uvs = has_uvs;
    if (has_uvs) attach_attribute(vao, gm.uvs, 2, 2, mesh.uvs.data(), count);
    gm.has_colors = mesh.colors.rows() == nv;
    if (gm.has_colors) attach_attribute(vao, gm.colors, 3, 4, mesh.colors.data(), count);
    gm.indices = gl::make_buffer();
    glNamedBufferData(gm.indices.get(), static_cast<GLsizeiptr>(idx.size() * sizeof(uint32_t)), idx.data(),
                      GL_STATIC_DRAW);
    glVertexArrayElementBuffer(vao, gm.indices.get());
    gm.index_count = static_cast<GLsizei>(idx.size());
    if (has_uvs) upload_texture(gm, mesh.base_color_texture, mesh.name);
    gm.factor = mesh.base_color_factor;
    m.stats.mesh_triangles += idx.size() / 3;
    m.meshes.push_back(std::move(gm));
  }
  gl::check_error("uploading meshes");
  m.stats.upload_ms = ms_since(t0);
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

void Renderer::Impl::draw_meshes(const Camera& cam, const Eigen::Matrix4f& proj, const RenderOptions& opt,
                                 float z_lo, float z_hi) {
  const GLuint p = mesh_program.get();
  glUseProgram(p);
  const Eigen::Matrix3f W = cam.R.cast<float>();
  const Eigen::Vector3f t = cam.t.cast<float>();
  glUniformMatrix3fv(glGetUniformLocation(p, "u_W"), 1, GL_FALSE, W.data());
  glUniform3fv(glGetUniformLocation(p, "u_t"), 1, t.data());
  glUniformMatrix4fv(glGetUniformLocation(p, "u_proj"), 1, GL_FALSE, proj.data());
  glUniform1i(glGetUniformLocation(p, "u_shading"), opt.mesh_shading ? 1 : 0);
  glUniform1f(glGetUniformLocation(p, "u_ambient"), std::clamp(opt.ambient, 0.f, 1.f));
  glUniform2f(glGetUniformLocation(p, "u_range"), z_lo, z_hi);
  const GLint loc_has_tex = glGetUniformLocation(p, "u_has_tex");
  const GLint loc_factor = glGetUniformLocation(p, "u_factor");
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  for (const GpuMesh& gm : meshes) {
    glBindVertexArray(gm.vao.get());
    if (!gm.has_uvs) glVertexAttrib2f(2, 0.f, 0.f);
    if (!gm.has_colors) glVertexAttrib4f(3, 1.f, 1.f, 1.f, 1.f);
    glUniform1i(loc_has_tex, gm.has_texture ? 1 : 0);
    glUniform4fv(loc_factor, 1, gm.factor.data());
    if (gm.has_texture) glBindTextureUnit(0, gm.texture.get());
    glDrawElements(GL_TRIANGLES, gm.index_count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
}

void Renderer::Impl::draw_splats(const Camera& cam, float n, float f, const RenderOptions& opt,
                                 bool depth_test) {
  const auto t0 = Clock::now();
  const float z_min = opt.depth_range ? (*opt.depth_range)[0] : 0.f;
  const float z_max = opt.depth_range ? (*opt.depth_range)[1] : std::numeric_limits<float>::infinity();
  cull_splats(splat_positions, splat_data, cam, z_min, z_max, cull);
  sorter.sort(cull.depths, cull.ids);
  stats.sort_ms = ms_since(t0);
  const size_t count = cull.ids.size();
  stats.splats_culled = splat_positions.rows() - splat_data.invalid - count;
  stats.splats_drawn = count;
  if (count == 0) return;

  order.upload(cull.ids.data(), count * sizeof(uint32_t));
  projected.upload(nullptr, count * 4 * 4 * sizeof(float));

  // Pass 1: project the sorted splats.
  const GLuint cp = splat_project.get();
  glUseProgram(cp);
  const Eigen::Matrix3f W = cam.R.cast<float>();
  const Eigen::Vector3f t = cam.t.cast<float>();
  const Eigen::Vector3f eye = cam.eye().cast<float>();
  glUniformMatrix3fv(glGetUniformLocation(cp, "u_W"), 1, GL_FALSE, W.data());
  glUniform3fv(glGetUniformLocation(cp, "u_t"), 1, t.data());
  glUniform3fv(glGetUniformLocation(cp, "u_eye"), 1, eye.data());
  glUniform4f(glGetUniformLocation(cp, "u_intr"), static_cast<float>(cam.fx), static_cast<float>(cam.fy),
              static_cast<float>(cam.cx), static_cast<float>(cam.cy));
  glUniform2f(glGetUniformLocation(cp, "u_size"), static_cast<float>(cam.width),
              static_cast<float>(cam.height));
  const float k = kSplatFrustumClamp;
  glUniform4f(glGetUniformLocation(cp, "u_tan"), static_cast<float>(-k * cam.cx / cam.fx),
              static_cast<float>(k * (cam.width - cam.cx) / cam.fx), static_cast<float>(-k * cam.cy / cam.fy),
              static_cast<float>(k * (cam.height - cam.cy) / cam.fy));
  glUniform1i(glGetUniformLocation(cp, "u_coeffs"), sh_coeffs);
  glUniform2f(glGetUniformLocation(cp, "u_depth"), (f + n) / (f - n), 2.f * f * n / (f - n));
  glUniform1ui(glGetUniformLocation(cp, "u_count"), static_cast<GLuint>(count));
  glBindTextureUnit(0, pos.texture());
  glBindTextureUnit(1, cov.texture());
  glBindTextureUnit(2, logit.texture());
  glBindTextureUnit(3, dc.texture());
  glBindTextureUnit(4, rest.texture());
  glBindTextureUnit(5, order.texture());
  glBindImageTexture(0, projected.texture(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32F);
  const GLint offset_loc = glGetUniformLocation(cp, "u_offset");
  constexpr size_t kGroup = 128;  // local_size_x of the shader
  const size_t max_per_dispatch = static_cast<size_t>(max_dispatch_x) * kGroup;
  for (size_t off = 0; off < count; off += max_per_dispatch) {
    const size_t todo = std::min(count - off, max_per_dispatch);
    glUniform1ui(offset_loc, static_cast<GLuint>(off));
    glDispatchCompute(static_cast<GLuint>((todo + kGroup - 1) / kGroup), 1, 1);
  }
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  if (profiling) {
    glFinish();
    stats.splat_project_ms = ms_since(t0) - stats.sort_ms;
  }

  // Pass 2: instanced quads, back to front, premultiplied "over".
  const GLuint dp = splat_draw.get();
  glUseProgram(dp);
  glUniform2f(glGetUniformLocation(dp, "u_size"), static_cast<float>(cam.width),
              static_cast<float>(cam.height));
  glBindTextureUnit(0, projected.texture());
  glBindVertexArray(empty_vao.get());
  if (depth_test) {
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
  } else {
    glDisable(GL_DEPTH_TEST);
  }
  glDepthMask(GL_FALSE);
  glDisable(GL_CULL_FACE);
  glEnable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(count));
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  glBindVertexArray(0);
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

OrbitParams frame_model(const Model& model, int width, int height, double fov_y, double fill) {
  const Bounds b = model.bounds();
  if (!b.valid) throw InputError("frame_model: the model has no finite splat or vertex to frame");
  if (width < 1 || height < 1)
    throw InputError("frame_model: image size must be positive, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(fov_y > 0 && fov_y < 3.14159))
    throw InputError("frame_model: vertical field of view must lie in (0, pi) radians, got " +
                     std::to_string(fov_y));
  if (!(fill > 0 && fill <= 1)) throw InputError("frame_model: fill must lie in (0, 1], got " + std::to_string(fill));
  const double fov_x = 2.0 * std::atan(std::tan(0.5 * fov_y) * width / height);
  const double half = 0.5 * std::min(fov_x, fov_y);
  const double r = std::max(static_cast<double>(b.radius()), 1e-6);
  OrbitParams p;
  p.target = b.center().cast<double>();
  // The sphere's silhouette subtends asin(r/d): make it `fill` of the half field of view.
  p.radius = r / std::sin(std::min(half * fill, 1.5));
  p.fov_y = fov_y;
  p.width = width;
  p.height = height;
  return p;
}

}  // namespace anamorph
