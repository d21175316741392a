// Per-frame drawing of a deformed model (see anamorph/view/deformed_renderer.h).
#include "anamorph/view/deformed_renderer.h"

#include <chrono>

#include "anamorph/core/error.h"

#include "anamorph/apply/apply_mesh.h"

namespace anamorph {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

}  // namespace

void DeformedRenderer::set_model(const Model& model) {
  deformer_ = std::make_unique<SplatDeformer>(model.splats);
  sh_degree_ = model.splats.sh_degree;
  meshes_ = model.meshes;
  deformed_meshes_.clear();
  rest_ready_ = false;
  renderer_.upload_splats(deformer_->reorder(model.splats));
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

void DeformedRenderer::update(const DeformationField& field, const OrbitView& v) {
  if (!has_model_) throw InputError("DeformedRenderer: no model (call set_model first)");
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

void DeformedRenderer::draw(const DeformationField& field, const OrbitView& v, const Camera& cam,
                            const RenderOptions& options) {
  update(field, v);
  renderer_.draw(cam, options);
}

void DeformedRenderer::draw_rest(const Camera& cam, const RenderOptions& options) {
  update_rest();
  renderer_.draw(cam, options);
}

RenderResult DeformedRenderer::render(const DeformationField& field, const OrbitView& v, const Camera& cam,
                                      const RenderOptions& options) {
  draw(field, v, cam, options);
  return renderer_.read_back();
}

RenderResult DeformedRenderer::render_rest(const Camera& cam, const RenderOptions& options) {
  draw_rest(cam, options);
  return renderer_.read_back();
}

}  // namespace anamorph
