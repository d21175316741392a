// Splat pass: upload (SoA buffers, covariances), per-frame geometry updates (centres, covariances, SH
// frame rotations), per frame CPU culling and radix sort, the GPU projection pass, then instanced
// quads or the tiled compute rasteriser.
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
  if (static_cast<double>(std::max(rest_texels, 4 * n)) > static_cast<double>(m.max_texture_buffer))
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
  // New attribute buffers: renderers sharing the previous ones (share_model) keep drawing those.
  auto attributes = std::make_shared<SplatAttributes>();
  attributes->logit.upload(s.opacity_logits.data(), n * sizeof(float));
  attributes->dc.upload(s.sh_dc.data(), n * 3 * sizeof(float));
  attributes->rest.upload(s.sh_rest.data(), rest_texels * 3 * sizeof(float));
  std::vector<float> opacity(m.splat_data.opacity);
  for (size_t i = 0; i < n; ++i)
    if (m.splat_data.attributes_invalid[i]) opacity[i] = -1.f;
  attributes->opacity.upload(opacity.data(), n * sizeof(float));
  m.attributes = std::move(attributes);
  gl::check_error("uploading splats");
  ++m.stats.splat_uploads;
  m.has_sh_rotation = false;
  m.gpu_geometry = false;
  m.stats.splats_uploaded = n;
  m.stats.splats_skipped_invalid = m.splat_data.invalid;
  m.stats.upload_ms = ms_since(t0);
}

void Renderer::Impl::share_splats(const Impl& src) {
  const size_t n = static_cast<size_t>(src.splat_positions.rows());
  splat_data = src.splat_data;
  splat_positions = src.splat_positions;
  sh_coeffs = src.sh_coeffs;
  splat_bounds = src.splat_bounds;
  attributes = src.attributes;
  if (n > 0) {
    pos.copy_from(src.pos, n * 3 * sizeof(float));
    cov.copy_from(src.cov, n * 6 * sizeof(float));
  }
  has_sh_rotation = src.has_sh_rotation;
  if (has_sh_rotation) sh_rotation.copy_from(src.sh_rotation, n * 4 * sizeof(float));
  gpu_geometry = src.gpu_geometry;
  gpu_invalid = src.gpu_invalid;
  gl::check_error("sharing splats");
  stats.splats_uploaded = src.stats.splats_uploaded;
  stats.splats_skipped_invalid = gpu_geometry ? gpu_invalid : splat_data.invalid;
}

void Renderer::update_splat_geometry(const float* positions, const float* cov6, const float* sh_rotation_wxyz,
                                     size_t n) {
  const auto t0 = Clock::now();
  Impl& m = *impl_;
  const size_t uploaded = static_cast<size_t>(m.splat_positions.rows());
  if (n != uploaded)
    throw InputError("renderer: update_splat_geometry got " + std::to_string(n) +
                     " splats, but the last upload_splats had " + std::to_string(uploaded) +
                     " (upload the cloud again when its size changes)");
  update_splat_geometry_data(positions, cov6, sh_rotation_wxyz, n, m.splat_data, m.splat_positions,
                             m.splat_bounds);
  m.pos.upload(m.splat_positions.data(), n * 3 * sizeof(float));
  m.cov.upload(m.splat_data.cov6.data(), n * 6 * sizeof(float));
  m.has_sh_rotation = sh_rotation_wxyz != nullptr && n > 0;
  if (m.has_sh_rotation) m.sh_rotation.upload(sh_rotation_wxyz, n * 4 * sizeof(float));
  m.gpu_geometry = false;
  gl::check_error("updating splat geometry");
  m.stats.splats_skipped_invalid = m.splat_data.invalid;
  m.stats.geometry_update_ms = ms_since(t0);
}

void Renderer::update_splat_geometry_gpu(unsigned int positions, unsigned int cov6,
                                         unsigned int sh_rotation_wxyz, size_t n) {
  const auto t0 = Clock::now();
  Impl& m = *impl_;
  const size_t uploaded = static_cast<size_t>(m.splat_positions.rows());
  if (n != uploaded)
    throw InputError("renderer: update_splat_geometry_gpu got " + std::to_string(n) +
                     " splats, but the last upload_splats had " + std::to_string(uploaded));
  if (n > 0 && (!positions || !cov6))
    throw InputError("renderer: update_splat_geometry_gpu needs position and covariance buffers");
  if (n > 0) {
    m.pos.copy_from_buffer(positions, n * 3 * sizeof(float));
    m.cov.copy_from_buffer(cov6, n * 6 * sizeof(float));
  }
  m.has_sh_rotation = sh_rotation_wxyz != 0 && n > 0;
  if (m.has_sh_rotation) m.sh_rotation.copy_from_buffer(sh_rotation_wxyz, n * 4 * sizeof(float));
  m.gpu_geometry = true;
  m.gpu_geometry_bounds();
  m.stats.splats_skipped_invalid = m.gpu_invalid;
  m.stats.geometry_update_ms = ms_since(t0);
}

void Renderer::Impl::draw_splats(const Camera& cam, float n, float f, const RenderOptions& opt,
                                 bool depth_test) {
  const auto t0 = Clock::now();
  const float z_min = opt.depth_range ? (*opt.depth_range)[0] : 0.f;
  const float z_max = opt.depth_range ? (*opt.depth_range)[1] : std::numeric_limits<float>::infinity();
  size_t count = 0;
  if (gpu_geometry) {
    count = gpu_cull_and_sort(cam, z_min, z_max);
    stats.splats_culled = splat_positions.rows() - gpu_invalid - count;
  } else {
    cull_splats(splat_positions, splat_data, cam, z_min, z_max, cull);
    sorter.sort(cull.depths, cull.ids);
    count = cull.ids.size();
    stats.splats_culled = splat_positions.rows() - splat_data.invalid - count;
    if (count > 0) order.upload(cull.ids.data(), count * sizeof(uint32_t));
  }
  stats.sort_ms = ms_since(t0);
  stats.splats_drawn = count;
  drawn_count = count;
  if (count == 0) return;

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
  glUniform1i(glGetUniformLocation(cp, "u_has_sh_rotation"), has_sh_rotation ? 1 : 0);
  glBindTextureUnit(0, pos.texture());
  glBindTextureUnit(1, cov.texture());
  glBindTextureUnit(2, attributes->logit.texture());
  glBindTextureUnit(3, attributes->dc.texture());
  glBindTextureUnit(4, attributes->rest.texture());
  glBindTextureUnit(5, order.texture());
  glBindTextureUnit(6, has_sh_rotation ? sh_rotation.texture() : 0);
  glBindImageTexture(0, projected.texture(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA32F);
  const GLint offset_loc = glGetUniformLocation(cp, "u_offset");
  constexpr size_t kGroup = 128;  // local_size_x of the shader
  const size_t max_per_dispatch = static_cast<size_t>(max_dispatch_x) * kGroup;
  for (size_t off = 0; off < count; off += max_per_dispatch) {
    const size_t batch = std::min(count - off, max_per_dispatch);
    glUniform1ui(offset_loc, static_cast<GLuint>(off));
    glDispatchCompute(static_cast<GLuint>((batch + kGroup - 1) / kGroup), 1, 1);
  }
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  if (profiling) {
    glFinish();
    stats.splat_project_ms = ms_since(t0) - stats.sort_ms;
  }

  SplatRasterizer method = opt.splat_rasterizer;
  if (method == SplatRasterizer::kAuto) method = default_rasterizer;
  // Software GL rasterises quads slowly and tiles stop early once a pixel is opaque, so tiles win there
  // (figures: docs/performance.md, "Rendering"); on hardware rasterisation, quads.
  if (method == SplatRasterizer::kAuto)
    method = software_gl ? SplatRasterizer::kTiles : SplatRasterizer::kQuads;
  // Tiles are binned on the CPU, which does not hold GPU geometry: quads then.
  const bool tiles = method == SplatRasterizer::kTiles && !gpu_geometry;
  stats.used_tiles = tiles;
  stats.tile_entries = 0;
  if (tiles) {
    try {
      raster_tiles(cam, depth_test);
    } catch (const InputError&) {  // too many (splat, tile) pairs (huge splats): quads cope
      stats.used_tiles = false;
      stats.tile_entries = 0;
      raster_quads(cam, count, depth_test);
    }
  } else {
    raster_quads(cam, count, depth_test);
  }
}

// Pass 2, quads: instanced, back to front, premultiplied "over".
void Renderer::Impl::raster_quads(const Camera& cam, size_t count, bool depth_test) {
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

// Pass 2, tiles: bin the sorted splats on the CPU, then one work group per tile, front to back.
void Renderer::Impl::raster_tiles(const Camera& cam, bool depth_test) {
  const auto t0 = Clock::now();
  bin_splats(splat_positions, splat_data, cam, cull.ids, shaders::kTileSize, bins,
             std::min<size_t>(size_t{1} << 28, static_cast<size_t>(max_texture_buffer)));
  stats.sort_ms += ms_since(t0);
  stats.tile_entries = bins.entries.size();
  tile_offsets.upload(bins.offsets.data(), bins.offsets.size() * sizeof(uint32_t));
  tile_entries.upload(bins.entries.data(), std::max<size_t>(bins.entries.size(), 1) * sizeof(uint32_t));
  const GLuint p = fb_float ? splat_tiles_f16.get() : splat_tiles_u8.get();
  glUseProgram(p);
  glUniform2i(glGetUniformLocation(p, "u_size"), cam.width, cam.height);
  glUniform1i(glGetUniformLocation(p, "u_tiles_x"), bins.tiles_x);
  glUniform1i(glGetUniformLocation(p, "u_use_depth"), depth_test ? 1 : 0);
  glBindTextureUnit(0, projected.texture());
  glBindTextureUnit(1, tile_offsets.texture());
  glBindTextureUnit(2, tile_entries.texture());
  glBindTextureUnit(3, depth.get());
  glBindImageTexture(0, color.get(), 0, GL_FALSE, 0, GL_READ_WRITE, fb_float ? GL_RGBA16F : GL_RGBA8);
  // Colour and depth were written by the mesh pass through the framebuffer.
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_FETCH_BARRIER_BIT);
  glDispatchCompute(static_cast<GLuint>(bins.tiles_x), static_cast<GLuint>(bins.tiles_y), 1);
  glMemoryBarrier(GL_ALL_BARRIER_BITS);
  glBindTextureUnit(3, 0);
}

}  // namespace anamorph
