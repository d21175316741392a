// Mesh rendering: exact projection from K, textures, vertex colours, shading, occlusion with
// splats, depth range, masks, bad input.
#include <gtest/gtest.h>

#include <cmath>

#include "anamorph/core/error.h"
#include "anamorph/model/framing.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

class RendererMeshes : public test::RasterizerTest {};

// A quad with corners a, b, c, d (counter-clockwise), uv (0,0) (1,0) (1,1) (0,1).
TriMesh quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
             const Eigen::Vector3f& d) {
  TriMesh m;
  m.name = "quad";
  m.vertices.resize(4, 3);
  m.vertices << a.transpose(), b.transpose(), c.transpose(), d.transpose();
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  m.uvs.resize(4, 2);
  m.uvs << 0, 0, 1, 0, 1, 1, 0, 1;
  return m;
}

// Signed area test: is point p strictly inside the convex polygon (any orientation) by margin px?
double inside_margin(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  double area = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const auto& a = poly[i];
    const auto& b = poly[(i + 1) % poly.size()];
    area += a.x() * b.y() - a.y() * b.x();
  }
  const double sign = area > 0 ? 1 : -1;
  double m = 1e30;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], e = poly[(i + 1) % poly.size()] - a;
    const double cross = e.x() * (p - a).y() - e.y() * (p - a).x();
    m = std::min(m, sign * cross / e.norm());
  }
  return m;  // distance to the nearest edge, positive inside
}

TEST_P(RendererMeshes, CoverageMatchesCameraProjection) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = make_orbit_camera(
      {0.4, 0.25}, {.target = {0.02, -0.01, 0.0}, .radius = 2.2, .fov_y = 0.9, .width = 97, .height = 83});
  // A small tilted quad around a known point, and its projected corners.
  const Eigen::Vector3f p(0.13f, 0.07f, -0.05f);
  const Eigen::Vector3f e1(0.15f, 0.025f, 0.05f), e2(-0.025f, 0.12f, 0.075f);
  Model m;
  m.meshes.push_back(quad(p - e1 - e2, p + e1 - e2, p + e1 + e2, p - e1 + e2));
  const RenderResult res = r->render(m, cam, {.mesh_shading = false});
  std::vector<Eigen::Vector2d> poly;
  for (int i = 0; i < 4; ++i)
    poly.push_back(cam.project(m.meshes[0].vertices.row(i).transpose().cast<double>()));
  int checked = 0;
  double sx = 0, sy = 0, sw = 0;
  for (int y = 0; y < res.mask.height; ++y)
    for (int x = 0; x < res.mask.width; ++x) {
      const double margin = inside_margin(poly, {x + 0.5, y + 0.5});
      const int v = res.mask.pixel(x, y)[0];
      if (margin > 0.02) {
        EXPECT_EQ(v, 255) << x << "," << y;
        ++checked;
      } else if (margin < -0.02) {
        EXPECT_EQ(v, 0) << x << "," << y;
      }
      sx += v * (x + 0.5);
      sy += v * (y + 0.5);
      sw += v;
    }
  EXPECT_GT(checked, 30);
  // The coverage centroid sits at the projection of the quad's centre (a parallelogram: the projected
  // centre is close to the centroid; perspective shifts it by far less than 0.5 px at this size).
  EXPECT_LT((Eigen::Vector2d(sx / sw, sy / sw) - cam.project(p.cast<double>())).norm(), 0.5);
}

TEST_P(RendererMeshes, TextureAndVertexColoursAndFactor) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = test::make_camera(100, 100, 100, 50, 50);
  // A 4×4 texture of 2×2 blocks: top half red, green; bottom half blue, white (blocks make the
  // quadrant centres exact under bilinear filtering).
  Model m;
  TriMesh q = quad({-1, 1, 2}, {1, 1, 2}, {1, -1, 2}, {-1, -1, 2});  // camera y is down: y = 1 is the bottom
  // OBJ v is up: the top of the image (y = −1 in camera space) must get v = 1.
  q.uvs << 0, 0, 1, 0, 1, 1, 0, 1;
  q.base_color_texture = Image(4, 4, 4, 255);
  const uint8_t texels[4][4] = {{255, 0, 0, 255}, {0, 255, 0, 255}, {0, 0, 255, 255}, {255, 255, 255, 255}};
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) {
      const int block = (y / 2) * 2 + x / 2;
      std::copy(texels[block], texels[block] + 4, q.base_color_texture.pixel(x, y));
    }
  m.meshes.push_back(q);
  RenderResult res = r->render(m, cam, {.mesh_shading = false});
  // Quadrant centres are texel centres: exact colours. Top-left of the image = texel (0, 0).
  auto expect_px = [&](const RenderResult& rr, int x, int y, int rr_, int gg, int bb, int tol = 2) {
    const uint8_t* px = rr.rgba.pixel(x, y);
    EXPECT_NEAR(px[0], rr_, tol) << x << "," << y;
    EXPECT_NEAR(px[1], gg, tol) << x << "," << y;
    EXPECT_NEAR(px[2], bb, tol) << x << "," << y;
    EXPECT_EQ(px[3], 255);
  };
  expect_px(res, 25, 25, 255, 0, 0);
  expect_px(res, 74, 25, 0, 255, 0);
  expect_px(res, 25, 74, 0, 0, 255);
  expect_px(res, 74, 74, 255, 255, 255);
  EXPECT_EQ(res.mask.pixel(50, 50)[0], 255);

  // Factor × vertex colours (texture dropped): a colour gradient along the quad.
  m.meshes[0].base_color_texture = Image();
  m.meshes[0].colors.resize(4, 4);
  m.meshes[0].colors << 1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 1, 1;
  m.meshes[0].base_color_factor = Eigen::Vector4f(0.5f, 1.f, 1.f, 1.f);
  res = r->render(m, cam, {.mesh_shading = false});
  // Near corner 0 (image top-left... camera (−1, 1) is bottom-left): colour ≈ factor × red.
  // (Corner pixels' centres lie 0.5 px inside: interpolation weights ≈ 0.99.)
  expect_px(res, 0, 99, 127, 0, 0, 4);
  expect_px(res, 99, 99, 0, 255, 0, 4);
  expect_px(res, 99, 0, 0, 0, 255, 4);
  expect_px(res, 0, 0, 127, 255, 255, 4);
  // Centre of the shared diagonal: the mean of corners 0 and 2 (pixel centre 0.5 px off it).
  expect_px(res, 50, 50, 64, 0, 128, 4);
}

TEST_P(RendererMeshes, LambertHeadlight) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = test::make_camera(81, 81, 400, 40.5, 40.5);
  Model m;
  // A quad tilted by 60° about the y axis, centred on the optical axis at z = 3.
  const float c = 0.5f, s = 0.8660254f;
  m.meshes.push_back(quad({-0.2f * c, -0.2f, 3 + 0.2f * s}, {0.2f * c, -0.2f, 3 - 0.2f * s},
                          {0.2f * c, 0.2f, 3 - 0.2f * s}, {-0.2f * c, 0.2f, 3 + 0.2f * s}));
  const RenderResult res = r->render(m, cam, {.mesh_shading = true, .ambient = 0.2f});
  // At the centre the view ray is the optical axis: shade = 0.2 + 0.8·cos 60°.
  EXPECT_NEAR(res.rgba.pixel(40, 40)[0], 255.0 * (0.2 + 0.8 * 0.5), 2.0);
}

TEST_P(RendererMeshes, OcclusionWithSplatsAndMask) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = test::make_camera(81, 81, 80, 40.5, 40.5);
  Model m;
  TriMesh q = quad({-0.5f, -0.5f, 3}, {0.5f, -0.5f, 3}, {0.5f, 0.5f, 3}, {-0.5f, 0.5f, 3});
  q.colors.resize(4, 4);
  q.colors.setConstant(1.f);
  q.colors.col(1).setZero();
  q.colors.col(2).setZero();  // red
  m.meshes.push_back(q);
  m.splats = test::one_splat({0.f, 0.f, 4.f}, {0.1f, 0.1f, 0.1f}, {1, 0, 0, 0}, 0.95f, {0, 1, 0});  // behind
  RenderResult res = r->render(m, cam, {.background = Eigen::Vector3f::Zero(), .mesh_shading = false});
  EXPECT_EQ(res.rgba.pixel(40, 40)[1], 0);  // green splat hidden
  EXPECT_EQ(res.rgba.pixel(40, 40)[0], 255);
  EXPECT_EQ(res.mask.pixel(40, 40)[0], 255);
  EXPECT_EQ(res.mask.pixel(2, 2)[0], 0);
  EXPECT_EQ(res.rgba.pixel(2, 2)[0], 0);
  // The same splat in front of the quad shows, composited over the mesh.
  m.splats.positions(0, 2) = 2.f;
  res = r->render(m, cam, {.background = Eigen::Vector3f::Zero(), .mesh_shading = false});
  EXPECT_NEAR(res.rgba.pixel(40, 40)[1], 255 * 0.95, 2);
  EXPECT_NEAR(res.rgba.pixel(40, 40)[0], 255 * 0.05, 2);
  EXPECT_EQ(res.mask.pixel(40, 40)[0], 255);
  // A splat outside the mesh's silhouette partially covers: mask strictly between 0 and 255.
  m.splats.positions.row(0) << 1.2f, 0.f, 4.f;
  res = r->render(m, cam, {.background = Eigen::Vector3f::Zero(), .mesh_shading = false});
  const int u = static_cast<int>(cam.project({1.2, 0, 4}).x());
  EXPECT_GT(res.mask.pixel(u, 40)[0], 150);
  EXPECT_LT(res.mask.pixel(u, 40)[0], 255);
}

TEST_P(RendererMeshes, DepthRangeCutsPerFragment) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = test::make_camera(100, 100, 100, 50, 50);
  Model m;
  // A floor-like quad receding from z = 2 (bottom rows) to z = 6: plane y = 1.
  m.meshes.push_back(quad({-3, 1, 2}, {3, 1, 2}, {3, 1, 6}, {-3, 1, 6}));
  const RenderResult full = r->render(m, cam, {.mesh_shading = false});
  const RenderResult cut =
      r->render(m, cam, {.depth_range = Eigen::Vector2f(3.f, 4.f), .mesh_shading = false});
  // On the plane y = 1, pixel row v sees depth z = f/(v − cy).
  int kept = 0;
  for (int v = 0; v < 100; ++v) {
    const double vc = v + 0.5 - 50.0;
    const bool on_plane = full.mask.pixel(50, v)[0] == 255;
    if (vc <= 0) {
      EXPECT_FALSE(on_plane);
      continue;
    }
    const double z = 100.0 / vc;
    const bool inside = z > 3.0 && z < 4.0;
    if (std::abs(z - 3.0) < 0.05 || std::abs(z - 4.0) < 0.05 || !on_plane) continue;  // boundary rows
    EXPECT_EQ(cut.mask.pixel(50, v)[0], inside ? 255 : 0) << "row " << v << " z " << z;
    kept += inside;
  }
  EXPECT_GT(kept, 5);
}

TEST_P(RendererMeshes, BadMeshesThrowAndNanFacesAreSkipped) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = test::make_camera(64, 64, 60, 32, 32);
  Model m;
  m.meshes.push_back(quad({-1, -1, 3}, {1, -1, 3}, {1, 1, 3}, {-1, 1, 3}));
  m.meshes[0].faces(1, 2) = 7;
  EXPECT_THROW(r->render(m, cam), InputError);
  m.meshes[0].faces(1, 2) = 3;
  m.meshes[0].vertices(3, 0) = std::nanf("");  // kills face 1 (0, 2, 3)
  const RenderResult res = r->render(m, cam);
  EXPECT_EQ(r->stats().mesh_faces_skipped, 1u);
  EXPECT_EQ(r->stats().mesh_triangles, 1u);
  EXPECT_EQ(res.mask.pixel(50, 20)[0], 255);  // face 0 (0, 1, 2) covers the upper right
  EXPECT_EQ(res.mask.pixel(12, 50)[0], 0);    // face 1 is gone
}

TEST_P(RendererMeshes, FrameModelAndOneCallRender) {
  ANAMORPH_REQUIRE_GL_P(r);
  Model m;
  m.meshes.push_back(quad({-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}));
  const OrbitParams p = frame_model(m, {.width = 64, .height = 48});
  const RenderResult res = r->render(m, OrbitView{0.0, 0.0}, p);
  EXPECT_EQ(res.rgba.width, 64);
  EXPECT_EQ(res.rgba.height, 48);
  EXPECT_EQ(res.mask.pixel(32, 24)[0], 255);
  // The quad is framed: nothing touches the border.
  for (int x = 0; x < 64; ++x) EXPECT_EQ(res.mask.pixel(x, 0)[0], 0);
  EXPECT_THROW(frame_model(Model{}, {.width = 64, .height = 48}), InputError);
}

TEST_P(RendererMeshes, UpdateMeshVerticesMovesTheMesh) {
  ANAMORPH_REQUIRE_GL_P(r);
  const Camera cam = test::make_camera(64, 64, 60, 32, 32);
  std::vector<TriMesh> meshes{quad({-0.5f, -0.5f, 3}, {0.5f, -0.5f, 3}, {0.5f, 0.5f, 3}, {-0.5f, 0.5f, 3})};
  meshes[0].base_color_texture = Image(2, 2, 4, 200);
  r->upload_meshes(meshes);
  r->upload_splats(SplatCloud{});
  r->draw(cam, {.mesh_shading = false});
  EXPECT_EQ(r->read_back().mask.pixel(32, 32)[0], 255);
  meshes[0].vertices.col(0).array() += 1.5f;  // move right by 1.5 units: 30 px
  r->update_mesh_vertices(meshes);
  r->draw(cam, {.mesh_shading = false});
  RenderResult res = r->read_back();
  EXPECT_EQ(res.mask.pixel(32, 32)[0], 0);
  EXPECT_EQ(res.mask.pixel(62, 32)[0], 255);
  EXPECT_NEAR(res.rgba.pixel(62, 32)[0], 200, 1);  // the texture was kept
  // A non-finite vertex falls back to a full upload, which skips the faces it touches.
  meshes[0].vertices(2, 0) = std::nanf("");
  r->update_mesh_vertices(meshes);
  EXPECT_EQ(r->stats().mesh_faces_skipped, 2u);
}

// A second context (render_headless) inside the process: it renders, and afterwards the shared
// renderer's context is current again.
TEST(HeadlessContext, OneCallRenderRestoresTheCallersContext) {
  Renderer* shared = test::shared_renderer();
  if (!shared) GTEST_SKIP() << test::gl_unavailable_reason();
  Model m;
  m.meshes.push_back(quad({-1, -1, 3}, {1, -1, 3}, {1, 1, 3}, {-1, 1, 3}));
  const Camera cam = test::make_camera(32, 32, 30, 16, 16);
  const RenderResult one = render_headless(m, cam);
  EXPECT_EQ(one.mask.pixel(16, 16)[0], 255);
  EXPECT_EQ(one.mask.pixel(1, 1)[0], 0);
  const RenderResult again = shared->render(m, cam);
  EXPECT_EQ(again.rgba.data, one.rgba.data);
  {
    HeadlessContext extra;
    EXPECT_NE(extra.description().find("OpenGL"), std::string::npos) << extra.description();
  }
  EXPECT_EQ(shared->render(m, cam).rgba.data, one.rgba.data);
}

INSTANTIATE_TEST_SUITE_P(Rasterizers, RendererMeshes,
                         ::testing::Values(SplatRasterizer::kQuads, SplatRasterizer::kTiles),
                         test::rasterizer_name);

}  // namespace
}  // namespace anamorph
