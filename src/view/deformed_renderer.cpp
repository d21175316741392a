// Per-frame drawing of a deformed model (see anamorph/view/deformed_renderer.h).
#include "anamorph/view/deformed_renderer.h"

#include <chrono>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

bool same_camera(const Camera& a, const Camera& b) {
  return a.R == b.R && a.t == b.t && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy;
}
bool same_depth(const LayerDepth& a, const LayerDepth& b) {
  return a.min_depth == b.min_depth && a.min_depth_falloff == b.min_depth_falloff &&
         a.use_range == b.use_range && a.near == b.near && a.far == b.far && a.falloff == b.falloff;
}

// Whether two layers' turns (or their absence) pack the same record at the same layer views.
bool same_turn(const FieldLayer& a, const std::optional<TurnLayer>& b, const OrbitView& b_view) {
  if (a.turn.has_value() != b.has_value()) return false;
  if (!b) return true;
  const TurnLayer &x = *a.turn, &y = *b;
  return x.pivot == y.pivot && x.axis == y.axis && x.box_centre == y.box_centre &&
         x.box_frame == y.box_frame && x.box_half == y.box_half && x.falloff == y.falloff &&
         a.view.azimuth == b_view.azimuth;
}

}  // namespace

const char* field_path_name(FieldPath p) {
  return p == FieldPath::kCpu ? "cpu" : p == FieldPath::kGpu ? "gpu" : "auto";
}

FieldPath parse_field_path(const std::string& text, const std::string& what) {
  if (text == "auto") return FieldPath::kAuto;
  if (text == "cpu") return FieldPath::kCpu;
  if (text == "gpu") return FieldPath::kGpu;
  throw InputError(what + ": expected auto, cpu or gpu, got '" + text + "'");
}

// What the renderers of one model share (share_model): the rest data and the GPU field's state.
struct DeformedRenderer::Shared {
  explicit Shared(const SplatCloud& cloud) : deformer(cloud) {}
  SplatDeformer deformer;
  int sh_degree = 0;
  std::vector<TriMesh> meshes;  // rest meshes
  RowMatrix3f rest_positions;   // splat centres in the deformer's order
  DeformedSplatGeometry rest;   // rest geometry (identity rotations), built on first use
  bool rest_ready = false;
  // GPU path: the pass, the packed tables and what they were packed from, the rest splats uploaded.
  struct PackedLayer {
    const Warp2D* warp = nullptr;
    Camera camera;
    LayerDepth depth;
    std::optional<TurnLayer> turn;  // a turn layer's record depends on it and on the view's azimuth
    OrbitView view;
  };
  std::unique_ptr<GpuField> gpu;
  FieldGpuData gpu_data;
  std::vector<PackedLayer> packed;
  bool gpu_packed = false, gpu_splats = false;
  void sync_gpu_field(const DeformationField& field);
};

DeformedRenderer::DeformedRenderer(Renderer& renderer) : renderer_(renderer) {}
DeformedRenderer::~DeformedRenderer() = default;

bool DeformedRenderer::gpu_path_for(const DeformationField& field) const {
  return !renderer_.software_gl() && field_gpu_supported(field);
}

void DeformedRenderer::set_gpu_timing(bool on) { gpu_timing_ = on; }

void DeformedRenderer::set_model(const Model& model) {
  auto shared = std::make_shared<Shared>(model.splats);
  shared->sh_degree = model.splats.sh_degree;
  shared->meshes = model.meshes;
  const SplatCloud ordered = shared->deformer.reorder(model.splats);
  shared->rest_positions = ordered.positions;
  renderer_.upload_splats(ordered);
  renderer_.upload_meshes(shared->meshes);
  deformed_meshes_.clear();
  model_ = std::move(shared);
}

void DeformedRenderer::share_model(const DeformedRenderer& source) {
  if (&source == this) return;
  if (!source.model_) throw InputError("DeformedRenderer::share_model: the source has no model");
  renderer_.share_model(source.renderer_);
  deformed_meshes_.clear();
  model_ = source.model_;
}

void DeformedRenderer::apply_geometry(const DeformedSplatGeometry& g, const std::vector<TriMesh>& meshes) {
  const auto t0 = Clock::now();
  const size_t n = model_->deformer.size();
  if (n > 0)
    renderer_.update_splat_geometry(g.positions.data(), g.cov6.data(),
                                    g.sh_rotation.empty() ? nullptr : g.sh_rotation.data(), n);
  if (!meshes.empty()) renderer_.update_mesh_vertices(meshes);
  stats_.update_ms = ms_since(t0);
}

// The packed tables follow the field: a full re-pack when the layers' count, cameras or depths
// changed, else the triangle maps of the layers whose warp object was replaced.
void DeformedRenderer::Shared::sync_gpu_field(const DeformationField& field) {
  const std::vector<FieldLayer>& L = field.layers();
  bool full = !gpu_packed || L.size() != packed.size();
  for (size_t k = 0; k < L.size() && !full; ++k)
    full = !same_camera(L[k].camera, packed[k].camera) || !same_depth(L[k].depth, packed[k].depth) ||
           !same_turn(L[k], packed[k].turn, packed[k].view);
  if (!full) {
    for (size_t k = 0; k < L.size() && !full; ++k) {
      if (L[k].warp.get() == packed[k].warp || L[k].turn) continue;  // a turn's angles are per view
      AffineTriangulation t;
      if (!L[k].warp->affine_triangulation(&t) ||
          static_cast<size_t>(t.triangles.rows()) != gpu_data.info[k].tri_count) {
        full = true;  // a new rig mesh: new tables
        break;
      }
      gpu->update_layer_maps(gpu_data, repack_layer_maps(gpu_data, k, *L[k].warp));
      packed[k].warp = L[k].warp.get();
    }
  }
  if (!full) return;
  gpu_data = pack_field_gpu(field);
  gpu->set_field(gpu_data);
  packed.clear();
  for (const FieldLayer& l : L) packed.push_back({l.warp.get(), l.camera, l.depth, l.turn, l.view});
  gpu_packed = true;
}

void DeformedRenderer::update_gpu(const DeformationField& field, const FieldView& v) {
  const auto t0 = Clock::now();
  Shared& sm = *model_;
  if (!sm.gpu) sm.gpu = std::make_unique<GpuField>();
  GpuField& gpu = *sm.gpu;
  gpu.set_timing(gpu_timing_);
  sm.sync_gpu_field(field);
  gpu.set_view(field_gpu_view(field, v));
  const size_t n = sm.deformer.size();
  if (!sm.gpu_splats) {
    std::vector<float> cov(6 * n);
    for (size_t k = 0; k < n; ++k) sm.deformer.rest_covariance(k, cov.data() + 6 * k);
    gpu.set_splats(sm.rest_positions.data(), cov.data(), n);
    sm.gpu_splats = true;
  }
  double gpu_ms = 0;
  stats_.readback_ms = 0;
  if (n > 0) gpu.deform_splats();
  gpu_ms += gpu.last_pass_ms();
  double handoff_ms = 0;  // handing the splats to the renderer (part of update_ms, not of deform_ms)
  if (n > 0 && !gpu_readback_) {
    // The splats stay on the GPU: the renderer copies them there and culls and sorts them there. Done
    // before another sharer's pass overwrites the field's outputs.
    const auto h0 = Clock::now();
    renderer_.update_splat_geometry_gpu(gpu.positions_buffer(), gpu.covariances_buffer(),
                                        sm.sh_degree > 0 ? gpu.rotations_buffer() : 0, n);
    handoff_ms = ms_since(h0);
  } else if (n > 0) {
    // Read back for the renderer's CPU culling and sort (this waits for the pass).
    const auto rows = static_cast<Eigen::Index>(n);
    if (geometry_.positions.rows() != rows) geometry_.positions.resize(rows, 3);
    geometry_.cov6.resize(6 * n);
    geometry_.sh_rotation.resize(sm.sh_degree > 0 ? 4 * n : 0);
    geometry_.identity = field.is_identity(v);
    const auto r0 = Clock::now();
    gpu.read_splats(geometry_.positions.data(), geometry_.cov6.data(),
                    sm.sh_degree > 0 ? geometry_.sh_rotation.data() : nullptr);
    stats_.readback_ms = ms_since(r0);
    const auto h0 = Clock::now();
    renderer_.update_splat_geometry(geometry_.positions.data(), geometry_.cov6.data(),
                                    sm.sh_degree > 0 ? geometry_.sh_rotation.data() : nullptr, n);
    handoff_ms = ms_since(h0);
  }
  deformed_meshes_.resize(sm.meshes.size());
  for (size_t i = 0; i < sm.meshes.size(); ++i) {
    const TriMesh& m = sm.meshes[i];
    TriMesh& d = deformed_meshes_[i];
    if (d.vertices.rows() != m.vertices.rows() || d.faces.rows() != m.faces.rows())
      d = m;  // static parts once
    const bool normals = m.normals.rows() == m.vertices.rows() && m.normals.rows() > 0;
    gpu.deform_points(m.vertices.data(), normals ? m.normals.data() : nullptr,
                      static_cast<size_t>(m.vertices.rows()), d.vertices.data(),
                      normals ? d.normals.data() : nullptr);
    gpu_ms += gpu.last_pass_ms();
  }
  stats_.gpu_pass_ms = gpu_ms;
  stats_.path = FieldPath::kGpu;
  stats_.deform_ms = ms_since(t0) - handoff_ms;
  const auto u0 = Clock::now();
  if (!deformed_meshes_.empty()) renderer_.update_mesh_vertices(deformed_meshes_);
  stats_.update_ms = handoff_ms + ms_since(u0);
}

void DeformedRenderer::update(const DeformationField& field, const FieldView& v) {
  if (!model_) throw InputError("DeformedRenderer: no model (call set_model first)");
  if (path_ == FieldPath::kGpu || (path_ == FieldPath::kAuto && gpu_path_for(field))) {
    if (!field_gpu_supported(field))
      throw InputError(
          "GPU field: the project has a layer whose 2D warp is not a rig warp, or a turn layer in the VDG "
          "blend mode; use the CPU field");
    update_gpu(field, v);
    return;
  }
  stats_.path = FieldPath::kCpu;
  stats_.gpu_pass_ms = 0;
  stats_.readback_ms = 0;
  const auto t0 = Clock::now();
  const Shared& sm = *model_;
  sm.deformer.update(field, v, geometry_, sm.sh_degree > 0);
  deformed_meshes_.resize(sm.meshes.size());
  MeshApplyOptions mo;
  mo.copy_static = false;  // faces, UVs, texture: copied on the first frame only (the size differs)
  for (size_t i = 0; i < sm.meshes.size(); ++i) deform_mesh(field, v, sm.meshes[i], deformed_meshes_[i], mo);
  stats_.deform_ms = ms_since(t0);
  apply_geometry(geometry_, deformed_meshes_);
}

void DeformedRenderer::update_rest() {
  if (!model_) throw InputError("DeformedRenderer: no model (call set_model first)");
  Shared& sm = *model_;
  if (!sm.rest_ready) {
    sm.deformer.update(DeformationField{}, OrbitView{}, sm.rest, false);  // no layer: the rest geometry
    sm.rest_ready = true;
  }
  stats_.deform_ms = 0;
  stats_.readback_ms = 0;
  apply_geometry(sm.rest, sm.meshes);
}

void DeformedRenderer::draw(const DeformationField& field, const FieldView& v, const Camera& cam,
                            const RenderOptions& options) {
  update(field, v.eye ? v : FieldView(v.view, cam.eye()));  // B_k about each layer's target from cam's eye
  renderer_.draw(cam, options);
}

void DeformedRenderer::draw_rest(const Camera& cam, const RenderOptions& options) {
  update_rest();
  renderer_.draw(cam, options);
}

RenderResult DeformedRenderer::render(const DeformationField& field, const FieldView& v, const Camera& cam,
                                      const RenderOptions& options) {
  draw(field, v, cam, options);
  return renderer_.read_back();
}

RenderResult DeformedRenderer::render_rest(const Camera& cam, const RenderOptions& options) {
  draw_rest(cam, options);
  return renderer_.read_back();
}

}  // namespace anamorph
