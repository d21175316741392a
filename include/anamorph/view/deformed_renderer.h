// Drawing a model deformed by a view-dependent field, frame after frame, without re-uploading it:
// the per-frame path of `render -p`, turntables, contact sheets and the studio.
//
// set_model() uploads the model once: its splats in SplatDeformer's (Morton) order, its meshes.
// Each draw then evaluates the field at the view (SplatDeformer: μ', Σ' = JΣJᵀ, the polar rotation of
// J as an SH frame rotation; meshes through deform_mesh) and hands only that to the renderer
// (Renderer::update_splat_geometry, update_mesh_vertices). The image equals drawing
// deform_model(field, v, model) — the splats' SH along Rᵀd are the rotated coefficients' colours —
// within 8-bit rounding (tested), at a fraction of the cost. Needs the renderer's GL context current.
//
// Field paths (set_field_path): kCpu evaluates the field with SplatDeformer / deform_mesh; kGpu with
// GpuField (render/shaders/field.glsl, a transform-feedback pass) whose splats stay on the GPU: the
// renderer culls and depth-sorts them there by their deformed centres (Renderer::
// update_splat_geometry_gpu; set_gpu_readback(true): read back for the CPU sort instead, to compare).
// Mesh vertices are read back (small). kAuto (default) takes the GPU where the GL is a hardware one
// and the field's warps all have a GPU form (Warp2D::affine_triangulation: rig and grid warps), the CPU
// otherwise. The GPU tables are re-packed when a layer's camera, depth or count changes, and only a layer's
// triangle maps when its warp object is replaced by one with the same mesh (a re-posed rig; a warp changed in
// place is not noticed).
//
// Several views of one model (the studio's panes): share_model() makes a DeformedRenderer draw the
// model another one set, without a second upload: the renderers share the GPU attributes
// (Renderer::share_model), the deformer's rest data, the rest geometry and the GPU field (its tables
// and rest splats; each update runs the pass and reads it back before returning, so one pass serves
// the sharers in turn). Each keeps its own deformed geometry, i.e. its own view.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "anamorph/apply/splat_deformer.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/field_gpu_data.h"
#include "anamorph/model/model.h"
#include "anamorph/render/gpu_field.h"
#include "anamorph/render/renderer.h"

namespace anamorph {

enum class FieldPath { kAuto, kCpu, kGpu };
const char* field_path_name(FieldPath path);  // "auto", "cpu", "gpu"
// Parses "auto", "cpu" or "gpu"; throws InputError naming `what` otherwise.
FieldPath parse_field_path(const std::string& text, const std::string& what = "--field");

struct DeformedDrawStats {
  double deform_ms = 0;              // field evaluation: splats (μ', Σ', rotations) and meshes
  double update_ms = 0;              // handing the new geometry to the renderer
  FieldPath path = FieldPath::kCpu;  // the path the last update took (kCpu or kGpu)
  double gpu_pass_ms = 0;            // GPU time of the last field pass (kGpu with set_gpu_timing), else 0
  double readback_ms = 0;            // kGpu with set_gpu_readback: reading μ', Σ', rotations back, else 0
};

class DeformedRenderer {
 public:
  explicit DeformedRenderer(Renderer& renderer);
  ~DeformedRenderer();

  // Default kAuto. kGpu throws InputError at the next update when the field has a warp other than a
  // rig's (or more than kFieldGpuMaxActive layers act), or anamorph::Error when the GL cannot run it.
  void set_field_path(FieldPath path) { path_ = path; }
  FieldPath field_path() const { return path_; }
  // Whether kAuto takes the GPU for this field (hardware GL, rig warps).
  bool gpu_path_for(const DeformationField& field) const;
  // GL timer queries around the GPU field pass (stats().gpu_pass_ms); costs a wait per frame.
  void set_gpu_timing(bool on);
  // kGpu: read the deformed splats back and sort them on the CPU (the earlier path; off by default).
  void set_gpu_readback(bool on) { gpu_readback_ = on; }

  // Uploads the model (replacing what the renderer held). The model is copied where needed; it may
  // go away after the call.
  void set_model(const Model& model);
  // Draws the model that `source` holds (set_model or share_model), sharing its upload: see the top.
  // `source` must draw with the same GL context. Throws InputError when source has no model.
  void share_model(const DeformedRenderer& source);
  bool has_model() const { return model_ != nullptr; }

  // Hands the model as deformed for view v (update) or undeformed (update_rest) to the renderer,
  // without drawing: for callers that draw the same geometry through several cameras.
  void update(const DeformationField& field, const FieldView& v);
  void update_rest();
  // Deforms the model for view v and draws it through cam (no read-back: see Renderer::read_back). The
  // layers' weights follow cam's eye about each layer's target unless v carries an eye of its own.
  void draw(const DeformationField& field, const FieldView& v, const Camera& cam,
            const RenderOptions& options = {});
  // The undeformed model (rest geometry, no SH rotation).
  void draw_rest(const Camera& cam, const RenderOptions& options = {});
  // The same with the image read back.
  RenderResult render(const DeformationField& field, const FieldView& v, const Camera& cam,
                      const RenderOptions& options = {});
  RenderResult render_rest(const Camera& cam, const RenderOptions& options = {});

  const DeformedDrawStats& stats() const { return stats_; }
  Renderer& renderer() { return renderer_; }

 private:
  struct Shared;
  void apply_geometry(const DeformedSplatGeometry& g, const std::vector<TriMesh>& meshes);
  void update_gpu(const DeformationField& field, const FieldView& v);

  Renderer& renderer_;
  std::shared_ptr<Shared> model_;  // the model's rest data and GPU field, shared by share_model
  std::vector<TriMesh> deformed_meshes_;
  DeformedSplatGeometry geometry_;
  DeformedDrawStats stats_;
  FieldPath path_ = FieldPath::kAuto;
  bool gpu_timing_ = false, gpu_readback_ = false;
};

}  // namespace anamorph
