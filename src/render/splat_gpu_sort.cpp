// Culling and depth sorting of splats on the GPU, for geometry that the GPU field left on the GPU
// (Renderer::update_splat_geometry_gpu): no read-back of the splats, only of a few counters.
// Per draw: a compute pass writes (depth key, id) for every splat (culled ones sort last), a bitonic
// sort orders the pairs (the CPU radix sort's order: depth descending, ties by id), and the kept ids
// go to the order buffer that the projection pass reads. Shaders: kSplatKeys, kSplatSort, kSplatOrder.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "renderer_impl.h"
#include "shaders.h"

namespace anamorph {

namespace {

constexpr size_t kSortBlock = 1024;  // items sorted in shared memory by one work group of kSplatSort

struct Counters {
  uint32_t visible = 0, invalid = 0;
  std::array<uint32_t, 3> lo{~0u, ~0u, ~0u}, hi{0u, 0u, 0u};
};

float from_order_key(uint32_t k) { return std::bit_cast<float>((k & 0x80000000u) ? (k & 0x7FFFFFFFu) : ~k); }

void reset_counters(gl::GrowingBuffer& b) {
  const Counters c;
  b.upload(&c, sizeof c);
}

Counters read_counters(const gl::GrowingBuffer& b) {
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  Counters c;
  glGetNamedBufferSubData(b.get(), 0, sizeof c, &c);
  return c;
}

size_t groups(size_t items, size_t per_group) { return (items + per_group - 1) / per_group; }

}  // namespace

void Renderer::Impl::ensure_gpu_sort_programs() {
  if (splat_keys.get()) return;
  splat_keys = gl::make_compute_program("splat keys", shaders::kSplatKeys);
  splat_sort = gl::make_compute_program("splat sort", shaders::kSplatSort);
  splat_order = gl::make_compute_program("splat order", shaders::kSplatOrder);
}

void Renderer::Impl::gpu_geometry_bounds() {
  ensure_gpu_sort_programs();
  const size_t n = static_cast<size_t>(splat_positions.rows());
  reset_counters(counters);
  sort_items.upload(nullptr, std::max<size_t>(n, 1) * 8);  // unused by mode 0, bound for completeness
  const GLuint p = splat_keys.get();
  glUseProgram(p);
  glUniform1i(glGetUniformLocation(p, "u_mode"), 0);
  glUniform1ui(glGetUniformLocation(p, "u_n"), static_cast<GLuint>(n));
  glUniform1ui(glGetUniformLocation(p, "u_padded"), static_cast<GLuint>(n));
  glUniform1i(glGetUniformLocation(p, "u_has_sh_rotation"), has_sh_rotation ? 1 : 0);
  glBindTextureUnit(0, pos.texture());
  glBindTextureUnit(1, cov.texture());
  glBindTextureUnit(2, attributes->opacity.texture());
  glBindTextureUnit(3, has_sh_rotation ? sh_rotation.texture() : 0);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, sort_items.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, counters.get());
  if (n > 0) glDispatchCompute(static_cast<GLuint>(groups(n, 256)), 1, 1);
  const Counters c = read_counters(counters);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, 0);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, 0);
  gl::check_error("GPU splat bounds");
  gpu_invalid = c.invalid;
  splat_bounds = Bounds{};
  if (c.invalid < n) {
    for (int k = 0; k < 3; ++k) {
      splat_bounds.min[k] = from_order_key(c.lo[static_cast<size_t>(k)]);
      splat_bounds.max[k] = from_order_key(c.hi[static_cast<size_t>(k)]);
    }
    splat_bounds.valid = true;
  }
}

size_t Renderer::Impl::gpu_cull_and_sort(const Camera& cam, float z_min, float z_max) {
  ensure_gpu_sort_programs();
  const size_t n = static_cast<size_t>(splat_positions.rows());
  const size_t padded = std::max(kSortBlock, std::bit_ceil(std::max<size_t>(n, 1)));
  if (padded / 2 > static_cast<size_t>(max_dispatch_x) * 256)
    throw InputError("renderer: " + std::to_string(n) + " splats are too many for the GPU sort of this GL");
  sort_items.upload(nullptr, padded * 8);
  reset_counters(counters);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, sort_items.get());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, counters.get());

  // Keys: the culling of cull_splats (same constants and bound).
  const GLuint kp = splat_keys.get();
  glUseProgram(kp);
  const Eigen::Matrix3f W = cam.R.cast<float>();
  const Eigen::Vector3f t = cam.t.cast<float>();
  // The footprint bound of cull_splats, computed the same way (float limits of the J clamp).
  const float k = kSplatFrustumClamp;
  const float x_lo = static_cast<float>(-k * cam.cx / cam.fx),
              x_hi = static_cast<float>(k * (cam.width - cam.cx) / cam.fx);
  const float y_lo = static_cast<float>(-k * cam.cy / cam.fy),
              y_hi = static_cast<float>(k * (cam.height - cam.cy) / cam.fy);
  const float tx = std::max(std::abs(x_lo), std::abs(x_hi)), ty = std::max(std::abs(y_lo), std::abs(y_hi));
  const float gain = std::max(static_cast<float>(cam.fx) * std::sqrt(1.f + tx * tx),
                              static_cast<float>(cam.fy) * std::sqrt(1.f + ty * ty));
  glUniform1i(glGetUniformLocation(kp, "u_mode"), 1);
  glUniform1ui(glGetUniformLocation(kp, "u_n"), static_cast<GLuint>(n));
  glUniform1ui(glGetUniformLocation(kp, "u_padded"), static_cast<GLuint>(padded));
  glUniform1i(glGetUniformLocation(kp, "u_has_sh_rotation"), has_sh_rotation ? 1 : 0);
  glUniformMatrix3fv(glGetUniformLocation(kp, "u_W"), 1, GL_FALSE, W.data());
  glUniform3fv(glGetUniformLocation(kp, "u_t"), 1, t.data());
  glUniform4f(glGetUniformLocation(kp, "u_intr"), static_cast<float>(cam.fx), static_cast<float>(cam.fy),
              static_cast<float>(cam.cx), static_cast<float>(cam.cy));
  glUniform2f(glGetUniformLocation(kp, "u_size"), static_cast<float>(cam.width),
              static_cast<float>(cam.height));
  glUniform2f(glGetUniformLocation(kp, "u_z"), std::max(z_min, kSplatNearZ),
              std::min(z_max, std::numeric_limits<float>::max()));
  glUniform1f(glGetUniformLocation(kp, "u_gain"), gain);
  glBindTextureUnit(0, pos.texture());
  glBindTextureUnit(1, cov.texture());
  glBindTextureUnit(2, attributes->opacity.texture());
  glBindTextureUnit(3, has_sh_rotation ? sh_rotation.texture() : 0);
  glDispatchCompute(static_cast<GLuint>(groups(padded, 256)), 1, 1);
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);

  // Bitonic sort: blocks of 1024 in shared memory, then per stage the global steps and a local finish.
  const GLuint sp = splat_sort.get();
  glUseProgram(sp);
  const GLint loc_mode = glGetUniformLocation(sp, "u_mode"), loc_k = glGetUniformLocation(sp, "u_k"),
              loc_j = glGetUniformLocation(sp, "u_j");
  const auto blocks = static_cast<GLuint>(padded / kSortBlock);
  glUniform1i(loc_mode, 0);
  glDispatchCompute(blocks, 1, 1);
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  for (size_t stage = 2 * kSortBlock; stage <= padded; stage *= 2) {
    glUniform1ui(loc_k, static_cast<GLuint>(stage));
    glUniform1i(loc_mode, 1);
    for (size_t j = stage / 2; j >= kSortBlock; j /= 2) {
      glUniform1ui(loc_j, static_cast<GLuint>(j));
      glDispatchCompute(static_cast<GLuint>(groups(padded / 2, 512)), 1, 1);
      glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
    }
    glUniform1i(loc_mode, 2);
    glDispatchCompute(blocks, 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  }

  // The kept count (4 bytes back: the projection and the draw are sized by it), then the ids.
  const size_t count = read_counters(counters).visible;
  if (count > 0) {
    order.upload(nullptr, count * sizeof(uint32_t));
    const GLuint op = splat_order.get();
    glUseProgram(op);
    glUniform1ui(glGetUniformLocation(op, "u_count"), static_cast<GLuint>(count));
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, order.buffer());
    glDispatchCompute(static_cast<GLuint>(groups(count, 256)), 1, 1);
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  }
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, 0);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, 0);
  gl::check_error("GPU splat culling and sort");
  return count;
}

}  // namespace anamorph
