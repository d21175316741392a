// pick_surface: the depth of what a pixel shows (the median depth of its splats, meshes in front), the
// background, and agreement with the reference rasteriser's coverage.
#include <gtest/gtest.h>

#include <cmath>

#include "anamorph/core/error.h"
#include "anamorph/render/splat_reference.h"
#include "anamorph/render/surface_pick.h"

namespace anamorph {
namespace {

// A square wall of opaque splats on z = 0 ([-1, 1]², σ = 0.05, opacity 0.9) and, in front of it at
// z = 0.8, a sparse sheet of faint floaters (opacity 0.1) over the same square.
Model wall_with_floaters() {
  Model m;
  SplatCloud& s = m.splats;
  const int n = 41, nf = 11;
  s.resize(n * n + nf * nf, 0);
  Eigen::Index k = 0;
  auto add = [&](float x, float y, float z, float sigma, float opacity) {
    s.positions.row(k) << x, y, z;
    s.log_scales.row(k).setConstant(std::log(sigma));
    s.rotations.row(k) << 1, 0, 0, 0;
    s.opacity_logits[k] = std::log(opacity / (1 - opacity));
    s.sh_dc.row(k) << 0.3f, -0.2f, 0.1f;
    ++k;
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) add(-1.f + 2.f * i / (n - 1), -1.f + 2.f * j / (n - 1), 0.f, 0.05f, 0.9f);
  for (int i = 0; i < nf; ++i)
    for (int j = 0; j < nf; ++j) add(-1.f + 2.f * i / (nf - 1), -1.f + 2.f * j / (nf - 1), 0.8f, 0.08f, 0.1f);
  return m;
}

// A quad at z = `z` covering [-0.5, 0.5]², as two triangles.
TriMesh quad(float z) {
  TriMesh q;
  q.vertices.resize(4, 3);
  q.vertices << -0.5f, -0.5f, z, 0.5f, -0.5f, z, 0.5f, 0.5f, z, -0.5f, 0.5f, z;
  q.faces.resize(2, 3);
  q.faces << 0, 1, 2, 0, 2, 3;
  return q;
}

const Camera kFront = make_orbit_camera({0.0, 0.0}, {.radius = 3.0, .width = 200, .height = 200});

TEST(SurfacePick, TheWallBehindTheFloaters) {
  const Model m = wall_with_floaters();
  // Through a floater's centre (x = y = 0) and between floaters: the wall either way, not the floater.
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(100, 100), Eigen::Vector2d(113.3, 87.1)}) {
    const auto p = pick_surface(m, kFront, px);
    ASSERT_TRUE(p) << px.transpose();
    EXPECT_FALSE(p->on_mesh);
    EXPECT_NEAR(p->point.z(), 0.0, 0.15) << px.transpose();
    EXPECT_NEAR(p->depth, 3.0, 0.15);
    EXPECT_LT((kFront.project(p->point) - px).norm(), 1e-6);  // on the pixel's ray
  }
  // With a threshold under the floaters' opacity, the floater in front is what counts.
  const auto faint = pick_surface(m, kFront, {100, 100}, 0.05);
  ASSERT_TRUE(faint);
  EXPECT_NEAR(faint->point.z(), 0.8, 1e-3);
}

TEST(SurfacePick, BackgroundAndOutsideGiveNothing) {
  const Model m = wall_with_floaters();
  EXPECT_FALSE(pick_surface(m, kFront, {3, 3}));     // beside the wall (it spans about ±57 px)
  EXPECT_FALSE(pick_surface(m, kFront, {-5, 100}));  // outside the image
  EXPECT_FALSE(pick_surface(m, kFront, {100, 250}));
  const Camera back = make_orbit_camera({M_PI / 2, 0.0}, {.radius = 3.0, .width = 200, .height = 200});
  const auto side = pick_surface(m, back, {100, 100});  // the wall seen edge-on from +X still covers
  EXPECT_TRUE(side);
}

TEST(SurfacePick, MeshInFrontOccludesAndMeshBehindIsHidden) {
  Model m = wall_with_floaters();
  m.meshes.push_back(quad(0.5f));
  const auto front = pick_surface(m, kFront, {100, 100});
  ASSERT_TRUE(front);
  EXPECT_TRUE(front->on_mesh);
  EXPECT_NEAR(front->point.z(), 0.5, 1e-6);
  m.meshes[0] = quad(-0.5f);
  const auto behind = pick_surface(m, kFront, {100, 100});
  ASSERT_TRUE(behind);
  EXPECT_FALSE(behind->on_mesh);
  EXPECT_NEAR(behind->point.z(), 0.0, 0.15);
  // A mesh alone: the triangle's point, from either side (both windings are drawn).
  Model only;
  only.meshes.push_back(quad(0.2f));
  const Camera rear = make_orbit_camera({M_PI, 0.0}, {.radius = 3.0, .width = 200, .height = 200});
  const auto r = pick_surface(only, rear, {100, 100});
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->point.z(), 0.2, 1e-6);  // float vertices
  EXPECT_FALSE(pick_surface(only, rear, {5, 5}));
}

// Wherever the reference rasteriser's coverage is clearly over ½ a point is picked, wherever it is
// clearly under nothing is (the same footprints and compositing).
TEST(SurfacePick, AgreesWithTheRenderedCoverage) {
  const Model m = wall_with_floaters();
  const Camera cam = make_orbit_camera({0.5, 0.3}, {.radius = 3.0, .width = 120, .height = 120});
  const RenderResult r = render_splats_reference(m.splats, cam);
  int over = 0, under = 0;
  for (int y = 0; y < cam.height; y += 3)
    for (int x = 0; x < cam.width; x += 3) {
      const int cov = r.mask.pixel(x, y)[0];
      const auto p = pick_surface(m, cam, {x + 0.5, y + 0.5});
      if (cov > 140) {
        EXPECT_TRUE(p) << x << "," << y << " coverage " << cov;
        ++over;
      }
      if (cov < 115) {
        EXPECT_FALSE(p) << x << "," << y << " coverage " << cov;
        ++under;
      }
    }
  EXPECT_GT(over, 100);
  EXPECT_GT(under, 100);
}

// The depth image is pick_surface's depth at every pixel centre (splats behind faint floaters, a tilted
// quad in front of part of them), NaN exactly where pick_surface finds nothing (but for triangle edges).
TEST(SurfacePick, DepthImageIsThePickAtEveryPixel) {
  Model m = wall_with_floaters();
  TriMesh q = quad(0.3f);
  for (Eigen::Index v = 0; v < q.vertices.rows(); ++v) q.vertices(v, 2) += 0.3f * q.vertices(v, 0);
  m.meshes.push_back(q);
  const Camera cam = make_orbit_camera({0.4, 0.2}, {.radius = 3.0, .width = 64, .height = 56});
  const std::vector<float> img = surface_depth_image(m, cam);
  ASSERT_EQ(img.size(), 64u * 56u);
  int found = 0, mismatched = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const auto p = pick_surface(m, cam, {x + 0.5, y + 0.5});
      const float z = img[static_cast<size_t>(y) * cam.width + x];
      if (p.has_value() != std::isfinite(z)) {
        ++mismatched;
        continue;
      }
      if (!p) continue;
      ++found;
      EXPECT_NEAR(z, p->depth, 1e-4 * p->depth) << x << "," << y;
    }
  EXPECT_GT(found, 1000);
  EXPECT_LE(mismatched, 4);
  EXPECT_THROW(surface_depth_image(m, cam, 1.0), InputError);
}

TEST(SurfacePick, BadInput) {
  const Model m = wall_with_floaters();
  Camera none = kFront;
  none.width = 0;
  EXPECT_THROW(pick_surface(m, none, {0, 0}), InputError);
  EXPECT_THROW(pick_surface(m, kFront, {100, 100}, 1.0), InputError);
  EXPECT_THROW(pick_surface(m, kFront, {100, 100}, 0.0), InputError);
}

}  // namespace
}  // namespace anamorph
