// Per-frame drawing of a deformed model (see anamorph/view/deformed_renderer.h).
#include "anamorph/view/deformed_renderer.h"

#include <chrono>

#include "anamorph/core/error.h"

#include "anamorph/apply/apply_mesh.h"

namespace anamorph {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

bool same_camera(const Camera& a, const Camera& b) {
  return a.R == b.R && a.t == b.t && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy;
}
bool same_depth(const LayerDepth& a, const LayerDepth& b) {
  return a.min_depth == b.min_depth && a.min_depth_falloff == b.min_depth_falloff && a.use_range == b.use_range &&
         a.near == b.near && a.far == b.far && a.falloff == b.falloff;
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

DeformedRenderer::DeformedRenderer(Renderer& renderer) : renderer_(renderer) {}
DeformedRenderer::~DeformedRenderer() = default;

bool DeformedRenderer::gpu_path_for(const DeformationField& field) const {
  return !renderer_.software_gl() && field_gpu_supported(field);
}

void DeformedRenderer::set_gpu_timing(bool on) {
  gpu_timing_ = on;
  if (gpu_) gpu_->set_timing(on);
}

void DeformedRenderer::set_model(const Model& model) {
  deformer_ = std::make_unique<SplatDeformer>(model.splats);
  sh_degree_ = model.splats.sh_degree;
  meshes_ = model.meshes;
  deformed_meshes_.clear();
  rest_ready_ = false;
  gpu_splats_ = false;
  const SplatCloud ordered = deformer_->reorder(model.splats);
  rest_positions_ = ordered.positions;
  renderer_.upload_splats(ordered);
  renderer_.upload_meshes(meshes_);
  has_model_ = true;
}

void DeformedRenderer::apply_geometry(const DeformedSplatGeometry& g, const std::vector<TriMesh>& meshes) {
  const auto t0 = Clock::now();
  const size_t n = deformer_->size();
  if (n > 0)
    renderer_.update_splat_geometry(g.positions.data(), g.cov6.data(),
                                    g.sh_rotation.empty() ? nullptr : g.sh_rotation.data(), n);
  if (!meshes.empty()) renderer_.update_mesh_vertices(meshes);
  stats_.update_ms = ms_since(t0);
}

// The packed tables follow the field: a full re-pack when the layers' count, cameras or depths
// changed, else the triangle maps of the layers whose warp object was replaced.
void DeformedRenderer::sync_gpu_field(const DeformationField& field) {
  const std::vector<FieldLayer>& L = field.layers();
  bool full = !gpu_packed_ || L.size() != packed_.size();
  for (size_t k = 0; k < L.size() && !full; ++k)
    full = !same_camera(L[k].camera, packed_[k].camera) || !same_depth(L[k].depth, packed_[k].depth);
  if (!full) {
    for (size_t k = 0; k < L.size() && !full; ++k) {
      if (L[k].warp.get() == packed_[k].warp) continue;
      AffineTriangulation t;
      if (!affine_triangulation(*L[k].warp, &t) || static_cast<size_t>(t.triangles.rows()) != gpu_data_.info[k].tri_count) {
        full = true;  // a new rig mesh: new tables
        break;
      }
      gpu_->update_layer_maps(gpu_data_, repack_layer_maps(gpu_data_, k, *L[k].warp));
      packed_[k].warp = L[k].warp.get();
    }
  }
  if (!full) return;
  gpu_data_ = pack_field_gpu(field);
  gpu_->set_field(gpu_data_);
  packed_.clear();
  for (const FieldLayer& l : L) packed_.push_back({l.warp.get(), l.camera, l.depth});
  gpu_packed_ = true;
}

void DeformedRenderer::update_gpu(const DeformationField& field, const FieldView& v) {
  const auto t0 = Clock::now();
  if (!gpu_) {
    gpu_ = std::make_unique<GpuField>();
    gpu_->set_timing(gpu_timing_);
  }
  sync_gpu_field(field);
  gpu_->set_view(field_gpu_view(field, v));
  const size_t n = deformer_->size();
  if (!gpu_splats_) {
    std::vector<float> cov(6 * n);
    for (size_t k = 0; k < n; ++k) deformer_->rest_covariance(k, cov.data() + 6 * k);
    gpu_->set_splats(rest_positions_.data(), cov.data(), n);
    gpu_splats_ = true;
  }
  const auto rows = static_cast<Eigen::Index>(n);
  if (geometry_.positions.rows() != rows) geometry_.positions.resize(rows, 3);
  geometry_.cov6.resize(6 * n);
  geometry_.sh_rotation.resize(sh_degree_ > 0 ? 4 * n : 0);
  geometry_.identity = field.is_identity(v);
  double gpu_ms = 0;
  if (n > 0) {
    gpu_->deform_splats();
    gpu_ms += gpu_->last_pass_ms();
    gpu_->read_splats(geometry_.positions.data(), geometry_.cov6.data(),
                      sh_degree_ > 0 ? geometry_.sh_rotation.data() : nullptr);
  }
  deformed_meshes_.resize(meshes_.size());
  for (size_t i = 0; i < meshes_.size(); ++i) {
    const TriMesh& m = meshes_[i];
    TriMesh& d = deformed_meshes_[i];
    if (d.vertices.rows() != m.vertices.rows() || d.faces.rows() != m.faces.rows()) d = m;  // static parts once
    const bool normals = m.normals.rows() == m.vertices.rows() && m.normals.rows() > 0;
    gpu_->deform_points(m.vertices.data(), normals ? m.normals.data() : nullptr, static_cast<size_t>(m.vertices.rows()),
                        d.vertices.data(), normals ? d.normals.data() : nullptr);
    gpu_ms += gpu_->last_pass_ms();
  }
  stats_.gpu_pass_ms = gpu_ms;
  stats_.path = FieldPath::kGpu;
  stats_.deform_ms = ms_since(t0);
  apply_geometry(geometry_, deformed_meshes_);
}

void DeformedRenderer::update(const DeformationField& field, const FieldView& v) {
  if (!has_model_) throw InputError("DeformedRenderer: no model (call set_model first)");
  if (path_ == FieldPath::kGpu || (path_ == FieldPath::kAuto && gpu_path_for(field))) {
    if (!field_gpu_supported(field))
      throw InputError("GPU field: the project has a layer whose 2D warp is not a rig warp; use the CPU field");
    update_gpu(field, v);
    return;
  }
  stats_.path = FieldPath::kCpu;
  stats_.gpu_pass_ms = 0;
  const auto t0 = Clock::now();
  deformer_->update(field, v, geometry_, sh_degree_ > 0);
  deformed_meshes_.resize(meshes_.size());
  MeshApplyOptions mo;
  mo.copy_static = false;  // faces, UVs, texture: copied on the first frame only (the size differs)
  for (size_t i = 0; i < meshes_.size(); ++i) deform_mesh(field, v, meshes_[i], deformed_meshes_[i], mo);
  stats_.deform_ms = ms_since(t0);
  apply_geometry(geometry_, deformed_meshes_);
}

void DeformedRenderer::update_rest() {
  if (!has_model_) throw InputError("DeformedRenderer: no model (call set_model first)");
  if (!rest_ready_) {
    deformer_->update(DeformationField{}, OrbitView{}, rest_, false);  // no layer: the rest geometry
    rest_ready_ = true;
  }
  stats_.deform_ms = 0;
  apply_geometry(rest_, meshes_);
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
