// The GL splat path against the CPU reference rasteriser: random clouds with degree-3 SH, a real
// trained file (shared data) and the demo model (meshes and splats in one frame).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"
#include "anamorph/render/splat_reference.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

class RendererReference : public test::RasterizerTest {};

using test::Diff;
using test::image_diff;

TEST_P(RendererReference, RandomDegree3CloudMatchesCpuReference) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = test::random_cloud(400, 11);
  for (double az : {0.3, 2.5}) {
    const Camera cam = make_orbit_camera({az, 0.2}, {.radius = 2.6, .width = 120, .height = 96});
    const RenderResult gpu = r->render(m, cam, {.background = Eigen::Vector3f(0.2f, 0.3f, 0.4f)});
    const RenderResult cpu = render_splats_reference(m.splats, cam, Eigen::Vector3f(0.2f, 0.3f, 0.4f));
    const Diff d = image_diff(gpu.rgba, cpu.rgba);
    EXPECT_LE(d.max, 3) << "azimuth " << az;
    EXPECT_LT(d.mean, 0.3) << "azimuth " << az;
    EXPECT_LE(image_diff(gpu.mask, cpu.mask).max, 2);
  }
  // With a depth range too.
  const Camera cam = make_orbit_camera({1.0, -0.3}, {.radius = 2.6, .width = 80, .height = 80});
  const Eigen::Vector2f range(2.4f, 2.8f);
  const RenderResult gpu = r->render(m, cam, {.depth_range = range});
  const RenderResult cpu = render_splats_reference(m.splats, cam, Eigen::Vector3f::Ones(), range);
  EXPECT_LE(image_diff(gpu.rgba, cpu.rgba).max, 3);
  EXPECT_LT(r->stats().splats_drawn, m.splats.size());
}

TEST_P(RendererReference, RealTrainedSplatsMatchCpuReference) {
  const std::filesystem::path file = std::filesystem::path(ANAMORPH_SHARED_DATA) / "splats" / "pc_short.ply";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "shared data not found: " << file;
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = read_splats(file);
  ASSERT_EQ(m.splats.size(), 100u);
  const OrbitParams p = frame_model(m, {.width = 128, .height = 128});
  const Camera cam = make_orbit_camera({0.4, 0.2}, p);
  const RenderResult gpu = r->render(m, cam);
  const RenderResult cpu = render_splats_reference(m.splats, cam);
  const Diff d = image_diff(gpu.rgba, cpu.rgba);
  EXPECT_LE(d.max, 3);
  EXPECT_LT(d.mean, 0.3);
  int covered = 0;
  for (uint8_t v : gpu.mask.data) covered += v > 0;
  EXPECT_GT(covered, 100);  // something real was drawn
}

TEST_P(RendererReference, DemoModelWithMeshesAndSplats) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.splats = make_demo_splats({.mesh_resolution = 24, .splat_count = 20000});
  m.meshes = make_demo_parts({.mesh_resolution = 24});
  const OrbitParams p = frame_model(m, {.width = 96, .height = 96});
  const OrbitView v{0.5, 0.3};
  const RenderResult both = r->render(m, v, p);
  EXPECT_EQ(r->stats().splats_uploaded, 20000u);
  EXPECT_GT(r->stats().mesh_triangles, 100u);
  const RenderResult meshes_only = r->render(m, v, p, {.draw_splats = false});
  const RenderResult splats_only = r->render(m, v, p, {.draw_meshes = false});
  int mesh_px = 0, both_px = 0;
  for (size_t i = 0; i < both.mask.data.size(); ++i) {
    mesh_px += meshes_only.mask.data[i] == 255;
    both_px += both.mask.data[i] > 0;
    if (meshes_only.mask.data[i] == 255) {
      EXPECT_EQ(both.mask.data[i], 255);  // opaque mesh stays opaque
    }
  }
  EXPECT_GT(mesh_px, 96 * 96 / 20);
  EXPECT_GE(both_px, mesh_px);
  EXPECT_GT(image_diff(both.rgba, meshes_only.rgba).mean, 0.5);  // the splats show on top of the mesh
  // Splats alone equal the CPU reference.
  const Camera cam = make_orbit_camera(v, p);
  const Diff d = image_diff(splats_only.rgba, render_splats_reference(m.splats, cam).rgba);
  EXPECT_LE(d.max, 4);
  EXPECT_LT(d.mean, 0.3);
}

INSTANTIATE_TEST_SUITE_P(Rasterizers, RendererReference,
                         ::testing::Values(SplatRasterizer::kQuads, SplatRasterizer::kTiles),
                         test::rasterizer_name);

}  // namespace
}  // namespace anamorph
