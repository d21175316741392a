// DeformedRenderer's two field paths: the GPU field (GpuField, field.glsl) draws the same images as
// the CPU field (SplatDeformer / deform_mesh) for a project authored through the pipeline; kAuto picks
// the CPU on software GL; the GPU path follows a re-posed rig; a non-rig warp is a clear error.
//
// Image tolerance: both paths draw through the same renderer from geometry equal to float rounding
// (test_gpu_field: |Δμ'| ~1e-7 of the model size, ΔΣ' ≤ 3e-4 relative): at most 2 levels of 255 per
// channel anywhere (a depth-sort tie or an α at the 1/255 cut flipping), mean ≤ 0.02. The GPU path's
// splats stay on the GPU and are drawn with quads, so both paths draw with quads here (quads and tiles
// agree within 8-bit rounding: test_renderer_splats).
#include <gtest/gtest.h>

#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/rig/rig_warp.h"
#include "anamorph/view/deformed_renderer.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

// Two layers on the demo bunny (and the demo mesh beside it), authored on rendered silhouettes.
struct Scene {
  Model model;
  Project project;
  DeformationField field;
  OrbitParams op;
};

Scene make_scene(Renderer& r) {
  Scene s;
  s.model = make_demo_model(true, {.splat_count = 15000});
  TriMesh mesh = make_demo_mesh({.mesh_resolution = 32});
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) mesh.vertices(i, 0) += 0.9f;
  s.model.meshes.push_back(mesh);
  s.op = frame_model(s.model, {.fov_deg = 50.0, .width = 200, .height = 200});
  const MaskRenderer masks = [&r](const Model& m, const Camera& c,
                                  const std::optional<Eigen::Vector2f>& range) {
    RenderOptions o;
    o.depth_range = range;
    return r.render(m, c, o).mask;
  };
  for (double az : {0.0, 40.0}) {
    LayerRequest req;
    req.view = {deg_to_rad(az), deg_to_rad(10.0)};
    req.camera = s.op;
    req.basis.width_azimuth_deg = req.basis.width_polar_deg = 25.0;
    const Camera cam = make_orbit_camera(req.view, s.op);
    HandleScript script;
    script.handles.push_back({.at = cam.project(demo_feature_point("left_ear_tip").position.cast<double>()),
                              .translate = {14, -10}});
    script.handles.push_back({.at = cam.project(demo_feature_point("belly").position.cast<double>())});
    script.handles.push_back({.at = cam.project(demo_feature_point("right_foot").position.cast<double>())});
    s.project.layers.push_back(author_layer(s.project, s.model, req, script, masks));
  }
  s.field = build_field(s.project);
  return s;
}

TEST(FieldPaths, GpuFieldDrawsWhatTheCpuFieldDraws) {
  ANAMORPH_REQUIRE_GL(r);
  Scene s = make_scene(*r);
  // Two renderers on one GL renderer: each upload replaces the other's, so re-upload per draw.
  DeformedRenderer gpu(*r), cpu(*r);
  gpu.set_field_path(FieldPath::kGpu);
  cpu.set_field_path(FieldPath::kCpu);
  RenderOptions quads;
  quads.splat_rasterizer = SplatRasterizer::kQuads;
  for (double az : {0.0, 20.0, 40.0, 180.0}) {
    const OrbitView v{deg_to_rad(az), deg_to_rad(10.0)};
    const Camera cam = make_orbit_camera(v, s.op);
    gpu.set_model(s.model);
    const Image a = gpu.render(s.field, v, cam, quads).rgba;
    EXPECT_EQ(gpu.stats().path, FieldPath::kGpu);
    cpu.set_model(s.model);
    const Image b = cpu.render(s.field, v, cam, quads).rgba;
    EXPECT_EQ(cpu.stats().path, FieldPath::kCpu);
    const test::Diff d = test::image_diff(a, b);
    EXPECT_LE(d.max, 2) << "azimuth " << az;
    EXPECT_LE(d.mean, 0.02) << "azimuth " << az;
    if (az < 50) {
      EXPECT_GT(test::image_diff(a, cpu.render_rest(cam).rgba).max, 40) << "azimuth " << az;
    }
  }
  // A re-posed handle (a new warp object with the same mesh): the GPU path repacks that layer.
  s.project.layers[1].rig.handles[0].translation = {-20, 12};
  FieldLayer l = s.field.layer(1);
  l.warp = std::make_shared<RigWarp>(s.project.layers[1].rig);
  s.field.replace_layer(1, l);
  const OrbitView v{deg_to_rad(40.0), deg_to_rad(10.0)};
  const Camera cam = make_orbit_camera(v, s.op);
  gpu.set_model(s.model);
  const Image a = gpu.render(s.field, v, cam, quads).rgba;
  cpu.set_model(s.model);
  EXPECT_LE(test::image_diff(a, cpu.render(s.field, v, cam, quads).rgba).max, 2);
}

// Panes of the studio: three renderers draw one upload (share_model), each at its own view and on its
// own path; the GPU field's outputs, shared too, are copied per renderer, so a pane deformed on the
// GPU keeps its view when another pane runs the pass. Each image equals the same draw by a renderer
// of its own (same path: identical up to one level).
TEST(FieldPaths, PanesSharingOneUploadDrawTheirOwnViews) {
  ANAMORPH_REQUIRE_GL(r);
  Scene s = make_scene(*r);
  Renderer r2, r3;
  DeformedRenderer a(*r), b(r2), c(r3);
  a.set_model(s.model);
  b.share_model(a);
  c.share_model(b);
  EXPECT_EQ(r2.stats().splat_uploads + r3.stats().splat_uploads, 0u);
  a.set_field_path(FieldPath::kGpu);
  b.set_field_path(FieldPath::kGpu);
  c.set_field_path(FieldPath::kCpu);
  const OrbitView va{deg_to_rad(0.0), deg_to_rad(10.0)}, vb{deg_to_rad(40.0), deg_to_rad(10.0)};
  const Camera ca = make_orbit_camera(va, s.op), cb = make_orbit_camera(vb, s.op);
  a.update(s.field, va);
  b.update(s.field, vb);  // the shared GPU field now holds vb's splats
  c.update(s.field, va);
  r->draw(ca);
  const Image ia = r->read_back().rgba;
  r2.draw(cb);
  const Image ib = r2.read_back().rgba;
  r3.draw(ca);
  const Image ic = r3.read_back().rgba;
  EXPECT_EQ(r2.stats().splat_uploads + r3.stats().splat_uploads, 0u);

  Renderer own_gl;
  DeformedRenderer own(own_gl);
  own.set_model(s.model);
  own.set_field_path(FieldPath::kGpu);
  EXPECT_LE(test::image_diff(ia, own.render(s.field, va, ca).rgba).max, 1) << "pane a kept its view";
  EXPECT_LE(test::image_diff(ib, own.render(s.field, vb, cb).rgba).max, 1);
  own.set_field_path(FieldPath::kCpu);
  EXPECT_LE(test::image_diff(ic, own.render(s.field, va, ca).rgba).max, 1);
  EXPECT_GT(test::image_diff(ia, ib).max, 40) << "the two views differ";
}

TEST(FieldPaths, AutoTakesTheCpuOnSoftwareGlAndNonRigWarpsAreAnError) {
  ANAMORPH_REQUIRE_GL(r);
  DeformedRenderer dr(*r);
  EXPECT_EQ(dr.field_path(), FieldPath::kAuto);
  dr.set_model(make_demo_model(true, {.splat_count = 2000}));
  DeformationField f;
  FieldLayer l;
  l.name = "swirl";
  l.warp = std::make_shared<SwirlWarp>(Eigen::Vector2d(80, 80), 60.0, 0.9);
  OrbitParams op;
  op.width = op.height = 160;
  l.camera = make_orbit_camera(l.view, op);
  f.add_layer(l);
  const Camera cam = make_orbit_camera(OrbitView{}, op);
  dr.render(f, OrbitView{}, cam);
  EXPECT_EQ(dr.stats().path, FieldPath::kCpu);  // a non-rig warp: the CPU, whatever the GL
  EXPECT_FALSE(dr.gpu_path_for(f));
  dr.set_field_path(FieldPath::kGpu);
  EXPECT_THROW(dr.render(f, OrbitView{}, cam), InputError);
  EXPECT_EQ(parse_field_path("gpu"), FieldPath::kGpu);
  EXPECT_THROW(parse_field_path("fast"), InputError);
  if (r->software_gl()) {  // llvmpipe: kAuto never takes the GPU
    DeformedRenderer a(*r);
    Scene s = make_scene(*r);
    a.set_model(s.model);
    a.render(s.field, s.project.layers[0].rig.view, cam);
    EXPECT_EQ(a.stats().path, FieldPath::kCpu);
    EXPECT_FALSE(a.gpu_path_for(s.field));
  }
}

}  // namespace
}  // namespace anamorph
