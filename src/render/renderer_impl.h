// Internal state of Renderer, shared by renderer.cpp, splat_pass.cpp and mesh_pass.cpp (not public).
#pragma once

#include <chrono>
#include <memory>
#include <vector>

#include "anamorph/render/depth_sort.h"
#include "anamorph/render/renderer.h"
#include "anamorph/render/splat_projection.h"
#include "gl_util.h"

namespace anamorph {

using Clock = std::chrono::steady_clock;
inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// What no view changes, uploaded once and shared by the renderers that draw the same model
// (Renderer::share_model): never written after the upload that made it (a new upload makes new ones).
struct SplatAttributes {
  gl::BufferTexture logit{GL_R32F}, dc{GL_RGB32F}, rest{GL_RGB32F};
  gl::BufferTexture opacity{GL_R32F};  // sigmoid(logit), −1 for invalid attributes: GPU culling
};
struct MeshAttributes {
  gl::Buffer uvs, colors, indices;
  gl::Texture texture;
  GLsizei index_count = 0;
  bool has_texture = false, has_uvs = false, has_colors = false;
  Eigen::Vector4f factor = Eigen::Vector4f::Ones();
};

// One mesh as this renderer draws it: its own vertex positions and normals (deformed per view) and
// vertex array, the shared attributes.
struct GpuMesh {
  gl::VertexArray vao;
  gl::Buffer positions, normals;
  size_t vertex_count = 0;
  std::shared_ptr<const MeshAttributes> shared;
};

struct Renderer::Impl {
  gl::Program splat_project, splat_draw, mesh_program;
  gl::Program splat_tiles_f16, splat_tiles_u8;  // tiled rasteriser for RGBA16F / RGBA8 colour
  SplatRasterizer default_rasterizer = SplatRasterizer::kAuto;
  bool software_gl = false;  // llvmpipe & co: kAuto means kTiles there
  gl::VertexArray empty_vao;

  // Splats: GPU arrays (buffer textures) and what the CPU needs per frame.
  // Centres and covariances are per renderer (a pane's view deforms them); the rest is shared.
  gl::BufferTexture pos{GL_RGB32F}, cov{GL_RGB32F};
  std::shared_ptr<const SplatAttributes> attributes;
  gl::BufferTexture sh_rotation{GL_RGBA32F};  // per splat (w, x, y, z), valid when has_sh_rotation
  bool has_sh_rotation = false;
  gl::BufferTexture order{GL_R32UI}, projected{GL_RGBA32F};
  gl::BufferTexture tile_offsets{GL_R32UI}, tile_entries{GL_R32UI};
  TileBins bins;
  RowMatrix3f splat_positions;
  SplatUploadData splat_data;
  int sh_coeffs = 1;
  Bounds splat_bounds;
  SplatCullResult cull;
  DepthSorter sorter;

  // Geometry on the GPU (update_splat_geometry_gpu): splat_positions and splat_data.cov6/extent are
  // stale, culling and sorting run on the GPU (splat_gpu_sort.cpp).
  bool gpu_geometry = false;
  size_t gpu_invalid = 0;                           // invalid splats of the GPU geometry
  size_t drawn_count = 0;                           // ids in `order` after the last draw
  gl::Program splat_keys, splat_sort, splat_order;  // compiled on first use
  gl::GrowingBuffer sort_items, counters;

  std::vector<GpuMesh> meshes;
  std::vector<Eigen::Index> uploaded_vertex_counts;  // per input mesh of the last upload_meshes
  std::vector<int> gpu_mesh_of;                      // per input mesh: index into meshes, or -1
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
  // Renderer::share_model's halves: src's per-view state copied (on the GPU), its attributes shared.
  void share_splats(const Impl& src);
  void share_meshes(const Impl& src);
  void draw_meshes(const Camera& cam, const Eigen::Matrix4f& proj, const RenderOptions& opt, float z_lo,
                   float z_hi);
  void draw_splats(const Camera& cam, float n, float f, const RenderOptions& opt, bool depth_test);
  void raster_tiles(const Camera& cam, bool depth_test);
  // splat_gpu_sort.cpp: validity and bounds of the GPU geometry (per update); the kept splats' ids
  // sorted back to front into `order` (per draw), returning how many were kept.
  void ensure_gpu_sort_programs();
  void gpu_geometry_bounds();
  size_t gpu_cull_and_sort(const Camera& cam, float z_min, float z_max);
  void raster_quads(const Camera& cam, size_t count, bool depth_test);
};

}  // namespace anamorph
