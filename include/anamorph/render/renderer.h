// OpenGL 4.5 renderer for splats and meshes (the only GL code of the project besides the studio).
// It draws into its own framebuffer, so the same code serves headless runs (HeadlessContext, EGL
// surfaceless) and the studio's window (its GLFW context): it needs a current GL 4.5 context.
//
// Splats follow the reference 3DGS rasteriser: Σ = R S Sᵀ Rᵀ, EWA projection Σ₂ = J W Σ Wᵀ Jᵀ + 0.3 I
// (J at the camera-space mean, x/z and y/z clamped to 1.3× the frustum), α = o·exp(−½ dᵀΣ₂⁻¹d)
// clamped to 0.99 and discarded below 1/255, colour from SH (degree ≤ 3) along (μ − eye)/|μ − eye|
// plus 0.5 clamped at 0, back-to-front sorted by camera depth and blended with premultiplied colour.
// Per frame: CPU culling and a TBB radix sort by camera depth (GPU culling and a bitonic sort for
// geometry left on the GPU: update_splat_geometry_gpu), a compute pass that projects the
// sorted splats (Σ₂, extent, SH colour), then one of two rasterisers (SplatRasterizer), same image:
// kQuads (default on hardware): one instanced quad per splat, an oriented rectangle along the
// eigenvectors of Σ₂ that bounds exactly the ellipse where α ≥ 1/255 (nothing is cut that the
// reference would keep, little is shaded that it would discard); kTiles (default on software GL):
// per-tile lists walked front to back in a compute shader. Splats with the mean at z ≤ 0.2 (camera
// space) are culled, as in the reference, and so are splats whose footprint lies outside the image.
//
// Meshes: vertex colours × base-colour texture (sampled at (u, 1 − v): OBJ's v is up) × the material
// factor, Lambert shading with a headlight plus ambient, both windings, depth-tested. A fragment whose
// alpha is below 0.5 is discarded (alpha cut-out); meshes are otherwise opaque. Meshes are drawn first
// with depth writes, splats after them, depth-tested against the meshes without depth writes.
//
// Bad input: image sizes outside [1, 16384] (or above the GL limits) and non-finite cameras throw
// InputError; mesh faces with out-of-range vertex indices throw InputError. Splats with non-finite
// position, scale, rotation, opacity or SH, and mesh faces with a non-finite vertex, are SKIPPED
// (not drawn) and counted in RendererStats. Colours are used as stored (no sRGB conversion).
// Deformed splats can be drawn per frame without a new upload: update_splat_geometry replaces centres
// and covariances and sets a per-splat rotation of the SH frame (the SH coefficients stay uploaded).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/model/model.h"

namespace anamorph {

// How splats are rasterised. Both give the same image (within 8-bit rounding; tested).
enum class SplatRasterizer {
  kAuto,   // the renderer's default (set_default_splat_rasterizer), else kTiles on software GL
           // (llvmpipe, softpipe, SwiftShader) and kQuads on hardware
  kQuads,  // instanced quads, hardware rasterisation and blending, back to front
  kTiles,  // compute shader per 8×8 tile, front to back, stopping when T < 1e-4 (the reference's
           // method); splats binned on the CPU. Falls back to quads when the bins would not fit.
};

struct RenderOptions {
  Eigen::Vector3f background = Eigen::Vector3f::Ones();  // RGB in [0,1], default white
  // Only geometry whose camera depth z lies in [near, far] is drawn (the paper's "cutting plane"):
  // per fragment for meshes, by the mean's depth for splats. Must satisfy 0 ≤ near < far.
  std::optional<Eigen::Vector2f> depth_range = std::nullopt;  // default: no cut
  bool draw_splats = true;                                    // default true
  bool draw_meshes = true;                                    // default true
  bool mesh_shading = true;       // Lambert + headlight; false: unlit (albedo only). Default true
  float ambient = 0.3f;           // ambient term of the mesh shading, [0, 1]. Default 0.3
  bool float_framebuffer = true;  // RGBA16F accumulation (default) or RGBA8
  SplatRasterizer splat_rasterizer = SplatRasterizer::kAuto;
};

struct RenderResult {
  Image rgba;  // width × height × 4: colour composited over options.background, A = coverage
  Image mask;  // width × height × 1, coverage (accumulated alpha 1 − Π(1 − α)) 0..255; 0 = nothing
};

// What the last upload/draw did, for benchmarks and the studio's status line. Times in milliseconds.
struct RendererStats {
  size_t splats_uploaded = 0;
  size_t splats_skipped_invalid = 0;  // non-finite position/scale/rotation/opacity/SH
  size_t splats_culled = 0;           // behind, outside the depth range or the image, o < 1/255
  size_t splats_drawn = 0;            // drawn instances (after CPU culling)
  size_t tile_entries = 0;            // tiled rasteriser: (splat, tile) pairs of the last draw
  bool used_tiles = false;            // the last draw used the tiled rasteriser
  size_t mesh_triangles = 0;          // triangles uploaded
  size_t mesh_faces_skipped = 0;      // faces with a non-finite vertex
  // Transfers of a model to the GPU since construction: upload_splats / upload_meshes calls (the
  // fallback of update_mesh_vertices included); share_model and geometry updates do not count.
  size_t splat_uploads = 0, mesh_uploads = 0;
  double upload_ms = 0;           // last upload: CPU preparation (covariances) + buffer transfers
  double geometry_update_ms = 0;  // last update_splat_geometry: CPU pass + buffer transfers
  double sort_ms = 0;             // last draw: CPU culling and radix sort (+ tile binning with kTiles)
  double draw_ms = 0;             // last draw: everything else until glFinish (GPU work included)
  double splat_project_ms = 0;    // part of draw_ms: the splat projection pass (with set_profiling)
  double readback_ms = 0;         // last read_back: glReadPixels + conversion
};

// Creates and owns a headless GL 4.5 core context (EGL, surfaceless Mesa or a GPU) and makes it
// current on the calling thread. Throws anamorph::Error with a clear message when none can be had.
// Order of attempts: EGL devices (EGL_EXT_platform_device), Mesa surfaceless, the default display.
class HeadlessContext {
 public:
  HeadlessContext();
  ~HeadlessContext();
  HeadlessContext(const HeadlessContext&) = delete;
  HeadlessContext& operator=(const HeadlessContext&) = delete;
  void make_current();
  // Makes no context current on the calling thread, so that another thread may make this one current
  // (EGL refuses a context current in another thread).
  void release_current();
  // Which platform and GL renderer were obtained, e.g. "EGL device 0: llvmpipe (...), OpenGL 4.5 ...".
  const std::string& description() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Renders models with the current GL context. All methods must be called with the same context
// current as at construction. The renderer changes GL state (program, VAO, blend, depth, bound
// buffers) and restores only the draw/read framebuffer bindings and the viewport.
class Renderer {
 public:
  Renderer();  // needs a current GL 4.5 context; throws anamorph::Error otherwise
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // One call: uploads the model (splats and meshes), draws it from the camera, reads the image back.
  RenderResult render(const Model& model, const Camera& camera, const RenderOptions& options = {});
  // The same from an orbit view (make_orbit_camera(view, params)).
  RenderResult render(const Model& model, const OrbitView& view, const OrbitParams& params,
                      const RenderOptions& options = {});

  // Split interface for the interactive studio: upload once per model change, draw per frame.
  // upload() replaces everything uploaded before; the covariances are computed here (CPU, parallel).
  void upload(const Model& model);
  void upload_splats(const SplatCloud& splats);
  void upload_meshes(const std::vector<TriMesh>& meshes);
  // Draws what `source` last uploaded without uploading it again: its splat attributes (opacity, SH)
  // and mesh attributes (indices, UVs, colours, textures) are shared, its current centres,
  // covariances, SH rotations and mesh vertices copied on the GPU into this renderer's own buffers,
  // which geometry updates then change for this renderer only. For several views of one model in one
  // GL context (the studio's panes). A later upload on either renderer makes new buffers and leaves the
  // other drawing the old ones. Both renderers must use the same context (or share objects with it).
  void share_model(const Renderer& source);
  // For meshes deformed every frame: the same meshes as the last upload_meshes (same count, same
  // vertex counts, same faces) with new vertex positions (and normals, else recomputed); only
  // those buffers are rewritten, textures and indices are kept. Falls back to upload_meshes when
  // the shapes differ or a vertex is non-finite.
  void update_mesh_vertices(const std::vector<TriMesh>& meshes);
  // For splats deformed every frame (cheaper than upload_splats of a rewritten cloud): for the n
  // splats of the last upload_splats (n must equal its count, else InputError), replaces the centres
  // (positions: n × 3, world) and covariances (cov6: n × 6, Σ' upper triangle xx xy xz yy yz zz,
  // world units²), and sets a per-splat SH frame rotation R (sh_rotation_wxyz: n × 4 quaternions
  // w, x, y, z, normalised on use; null: none). With R, the uploaded SH are evaluated along Rᵀd
  // instead of d = (μ' − eye)/|μ' − eye|, which draws exactly the cloud whose SH were rotated by R
  // (anamorph/model/sh_rotation.h) without rewriting them. Opacity, DC and higher-order SH stay as
  // uploaded. Splats with a non-finite value are skipped and counted (stats().splats_skipped_invalid),
  // as are those invalid by their attributes at upload. upload_splats resets the rotation to none.
  // The arrays are copied; they need not outlive the call.
  void update_splat_geometry(const float* positions, const float* cov6, const float* sh_rotation_wxyz,
                             size_t n);
  // The same with the new geometry in GL buffers of this context (e.g. GpuField's outputs: positions
  // n × 3, cov6 n × 6, sh_rotation_wxyz n × 4 floats or 0 for none), copied on the GPU: nothing comes
  // back to the CPU but a few counters (invalid splats, bounds). Draws of such geometry cull and sort
  // on the GPU: a compute pass of depth keys with the culling of cull_splats, a bitonic sort of
  // (key, id) pairs giving the CPU radix sort's order (depth descending, ties by id), then the
  // projection pass as usual, rasterised with quads (SplatRasterizer::kTiles bins on the CPU, so it is
  // not used for GPU geometry). update_splat_geometry or upload_splats go back to the CPU path.
  void update_splat_geometry_gpu(unsigned int positions, unsigned int cov6, unsigned int sh_rotation_wxyz,
                                 size_t n);
  // Draws the uploaded content into the renderer's framebuffer (camera.width × camera.height).
  // Throws InputError for a bad camera (size outside [1, 16384], non-finite) or depth range.
  void draw(const Camera& camera, const RenderOptions& options = {});
  // The ids (in upload order) of the splats the last draw kept after culling, back to front as
  // blended (read from the GPU: for tests and diagnostics).
  std::vector<uint32_t> draw_order() const;
  // Reads the last draw back (rows flipped: row 0 at the top), composited over options.background.
  RenderResult read_back();
  // GL names of the last draw's colour texture (premultiplied RGBA, GL row order: row 0 at the
  // bottom) and of the framebuffer object holding it, e.g. for the studio to blit or sample.
  unsigned int color_texture() const;
  unsigned int framebuffer() const;

  const RendererStats& stats() const;
  // Whether the GL is a software one (llvmpipe, softpipe, SwiftShader), by GL_RENDERER.
  bool software_gl() const;
  // What RenderOptions::splat_rasterizer = kAuto means for this renderer (kAuto: by GL renderer).
  void set_default_splat_rasterizer(SplatRasterizer method);
  // Profiling: a glFinish after the splat projection pass, so that stats().splat_project_ms is
  // measured (costs a pipeline stall; off by default).
  void set_profiling(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One call without any GL set-up: creates a HeadlessContext, renders, and returns the image.
// Slower than keeping a Renderer when rendering many frames.
RenderResult render_headless(const Model& model, const Camera& camera, const RenderOptions& options = {});

}  // namespace anamorph
