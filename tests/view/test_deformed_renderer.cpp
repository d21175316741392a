// DeformedRenderer draws what deform_splats/deform_mesh + a fresh upload draw (SH along Rᵀd vs rotated
// coefficients, Σ' directly vs scales + rotation), over many frames from one upload.
#include <gtest/gtest.h>

#include <memory>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/view/deformed_renderer.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

FieldLayer layer(std::shared_ptr<const Warp2D> w, double az_deg, const OrbitParams& op, double width = 25) {
  FieldLayer l;
  l.name = "test";
  l.warp = std::move(w);
  l.view = {deg_to_rad(az_deg), 0.0};
  l.camera = make_orbit_camera(l.view, op);
  l.basis.width_azimuth_deg = width;
  l.basis.width_polar_deg = width;
  return l;
}

Model reference_deformed(const DeformationField& f, const OrbitView& v, const Model& m) {
  Model out;
  out.splats = deform_splats(f, v, m.splats);
  for (const TriMesh& t : m.meshes) out.meshes.push_back(deform_mesh(f, v, t));
  return out;
}

TEST(DeformedRenderer, MatchesDrawingTheDeformedModel) {
  ANAMORPH_REQUIRE_GL(r);
  DemoOptions demo;
  demo.splat_count = 20000;
  demo.mesh_resolution = 24;
  Model model = make_demo_model(true, demo);
  // Both kinds at once: the demo mesh, shifted aside, with the splats.
  TriMesh mesh = make_demo_mesh(demo);
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) mesh.vertices(i, 0) += 0.9f;
  model.meshes.push_back(mesh);
  OrbitParams op;
  op.radius = 4.0;
  op.width = op.height = 160;
  DeformationField field;
  field.add_layer(layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(80, 80), 60.0, 0.9), 0, op));
  field.add_layer(
      layer(std::make_shared<BumpWarp>(Eigen::Vector2d(70, 60), 30.0, Eigen::Vector2d(12, -8)), 15, op));

  DeformedRenderer dr(*r);
  dr.set_model(model);
  for (double az : {4.0, 12.0, 30.0, 180.0}) {  // several frames from one upload, the last undeformed
    const OrbitView v{deg_to_rad(az), deg_to_rad(5.0)};
    const Camera cam = make_orbit_camera(v, op);
    const Image fast = dr.render(field, v, cam).rgba;
    const Image ref = r->render(reference_deformed(field, v, model), cam).rgba;
    const test::Diff d = test::image_diff(fast, ref);
    EXPECT_LE(d.max, 3) << "azimuth " << az;
    EXPECT_LT(d.mean, 0.05) << "azimuth " << az;
    if (az < 20) {  // and the deformation shows (the test is not vacuous)
      const Image rest = r->render(model, cam).rgba;
      EXPECT_GT(test::image_diff(ref, rest).max, 60) << "azimuth " << az;
    }
    dr.set_model(model);  // r->render replaced the upload
  }
  // The rest drawing equals the model drawn directly.
  const Camera cam = make_orbit_camera({deg_to_rad(4.0), 0.0}, op);
  const Image rest_fast = dr.render_rest(cam).rgba;
  const Image rest_ref = r->render(model, cam).rgba;
  EXPECT_LE(test::image_diff(rest_fast, rest_ref).max, 1);
}

TEST(DeformedRenderer, DrawWithoutModelIsAClearError) {
  ANAMORPH_REQUIRE_GL(r);
  DeformedRenderer dr(*r);
  EXPECT_THROW(dr.draw(DeformationField{}, OrbitView{}, make_orbit_camera(OrbitView{}, OrbitParams{})),
               InputError);
}

}  // namespace
}  // namespace anamorph
