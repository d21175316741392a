// Drawing a model deformed by a view-dependent field, frame after frame, without re-uploading it:
// the per-frame path of `render -p`, turntables, contact sheets and the studio.
//
// set_model() uploads the model once: its splats in SplatDeformer's (Morton) order, its meshes.
// Each draw then evaluates the field at the view (SplatDeformer: μ', Σ' = JΣJᵀ, the polar rotation of
// J as an SH frame rotation; meshes through deform_mesh) and hands only that to the renderer
// (Renderer::update_splat_geometry, update_mesh_vertices). The image equals drawing
// deform_model(field, v, model) — the splats' SH along Rᵀd are the rotated coefficients' colours —
// within 8-bit rounding (tested), at a fraction of the cost. Needs the renderer's GL context current.
#pragma once

#include <vector>

#include "anamorph/apply/splat_deformer.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/model.h"
#include "anamorph/render/renderer.h"

namespace anamorph {

struct DeformedDrawStats {
  double deform_ms = 0;  // field evaluation: splats (μ', Σ', rotations) and meshes
  double update_ms = 0;  // handing the new geometry to the renderer
};

class DeformedRenderer {
 public:
  explicit DeformedRenderer(Renderer& renderer) : renderer_(renderer) {}

  // Uploads the model (replacing what the renderer held). The model is copied where needed; it may
  // go away after the call.
  void set_model(const Model& model);
  bool has_model() const { return has_model_; }

  // Hands the model as deformed for view v (update) or undeformed (update_rest) to the renderer,
  // without drawing: for callers that draw the same geometry through several cameras.
  void update(const DeformationField& field, const OrbitView& v);
  void update_rest();
  // Deforms the model for view v and draws it through cam (no read-back: see Renderer::read_back).
  void draw(const DeformationField& field, const OrbitView& v, const Camera& cam, const RenderOptions& options = {});
  // The undeformed model (rest geometry, no SH rotation).
  void draw_rest(const Camera& cam, const RenderOptions& options = {});
  // The same with the image read back.
  RenderResult render(const DeformationField& field, const OrbitView& v, const Camera& cam,
                      const RenderOptions& options = {});
  RenderResult render_rest(const Camera& cam, const RenderOptions& options = {});

  const DeformedDrawStats& stats() const { return stats_; }
  Renderer& renderer() { return renderer_; }

 private:
  void apply_geometry(const DeformedSplatGeometry& g, const std::vector<TriMesh>& meshes);

  Renderer& renderer_;
  bool has_model_ = false;
  std::unique_ptr<SplatDeformer> deformer_;
  int sh_degree_ = 0;
  std::vector<TriMesh> meshes_;         // rest meshes
  std::vector<TriMesh> deformed_meshes_;
  DeformedSplatGeometry geometry_;
  DeformedSplatGeometry rest_;          // rest geometry (identity rotations), built on first use
  bool rest_ready_ = false;
  DeformedDrawStats stats_;
};

}  // namespace anamorph
