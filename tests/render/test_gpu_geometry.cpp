// Splat geometry left on the GPU (Renderer::update_splat_geometry_gpu: culling and a bitonic depth
// sort on the GPU) against the same geometry handed over from the CPU (cull_splats + radix sort), and
// Renderer::share_model (one upload drawn by several renderers, each with its own geometry).
#include <epoxy/gl.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/renderer.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

using test::image_diff;

struct Geometry {
  std::vector<float> pos, cov, rot;
};

// The cloud's own centres and covariances, random unit SH rotations.
Geometry geometry_of(const SplatCloud& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  Geometry out;
  for (size_t i = 0; i < s.size(); ++i) {
    for (int c = 0; c < 3; ++c) out.pos.push_back(s.positions(static_cast<Eigen::Index>(i), c));
    const Eigen::Matrix3f S = s.covariance(i);
    for (float v : {S(0, 0), S(0, 1), S(0, 2), S(1, 1), S(1, 2), S(2, 2)}) out.cov.push_back(v);
    Eigen::Vector4f q(g(rng), g(rng), g(rng), g(rng));
    q.normalize();
    for (int c = 0; c < 4; ++c) out.rot.push_back(q[c]);
  }
  return out;
}

// A GL buffer holding v (owned by the test; deleted at the end of the scope).
struct GlBuffer {
  explicit GlBuffer(const std::vector<float>& v) {
    glCreateBuffers(1, &id);
    glNamedBufferData(id, static_cast<GLsizeiptr>(v.size() * sizeof(float)), v.data(), GL_STATIC_DRAW);
  }
  ~GlBuffer() { glDeleteBuffers(1, &id); }
  GlBuffer(const GlBuffer&) = delete;
  GlBuffer& operator=(const GlBuffer&) = delete;
  GLuint id = 0;
};

// Random splats in front of the identity camera (z in [2.4, 3.6]) with what culling and sorting must
// handle: a third at depths rounded to 1/20 (many exact ties, ordered by id), splats behind the camera,
// outside the image, with a NaN centre or a NaN opacity. The identity pose makes every camera depth
// exact on both sides (z = μ_z), so the two orders can be compared exactly.
SplatCloud test_cloud(size_t n, unsigned seed) {
  SplatCloud s = test::random_cloud(n, seed);
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    s.positions(r, 2) += 3.f;
    if (i % 3 == 0) s.positions(r, 2) = std::round(s.positions(r, 2) * 20.f) / 20.f;
    if (i % 97 == 5) s.positions(r, 2) = -1.f;   // behind
    if (i % 101 == 7) s.positions(r, 0) = 40.f;  // far outside the image
    if (i % 211 == 9) s.positions(r, 1) = std::numeric_limits<float>::quiet_NaN();
    if (i % 223 == 11) s.opacity_logits[r] = std::numeric_limits<float>::quiet_NaN();
  }
  return s;
}

struct Drawn {
  std::vector<uint32_t> order;
  Image rgba;
  size_t invalid = 0, drawn = 0;
};

Drawn draw(Renderer& r, const Camera& cam, const RenderOptions& o) {
  r.draw(cam, o);
  Drawn d;
  d.order = r.draw_order();
  d.rgba = r.read_back().rgba;
  d.invalid = r.stats().splats_skipped_invalid;
  d.drawn = r.stats().splats_drawn;
  return d;
}

TEST(GpuGeometry, CullsAndSortsLikeTheCpu) {
  ANAMORPH_REQUIRE_GL(r);
  const Camera cam = test::make_camera(200, 160, 180, 100, 80);
  RenderOptions quads;
  quads.splat_rasterizer = SplatRasterizer::kQuads;  // GPU geometry always draws quads
  RenderOptions cut = quads;
  cut.depth_range = Eigen::Vector2f(2.7f, 3.3f);
  // Sizes below, at and above one sort block (1024) and several stages of global steps.
  for (size_t n : {size_t{1}, size_t{700}, size_t{1024}, size_t{3001}, size_t{40000}}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const SplatCloud cloud = test_cloud(n, static_cast<unsigned>(n));
    const Geometry g = geometry_of(cloud, 5);
    r->upload_splats(cloud);
    for (const RenderOptions& o : {quads, cut}) {
      r->update_splat_geometry(g.pos.data(), g.cov.data(), g.rot.data(), n);
      const Drawn cpu = draw(*r, cam, o);
      const GlBuffer bp(g.pos), bc(g.cov), br(g.rot);
      r->update_splat_geometry_gpu(bp.id, bc.id, br.id, n);
      const Drawn gpu = draw(*r, cam, o);
      EXPECT_EQ(gpu.invalid, cpu.invalid);
      EXPECT_EQ(gpu.drawn, cpu.drawn);
      ASSERT_EQ(gpu.order.size(), cpu.order.size());
      EXPECT_TRUE(gpu.order == cpu.order) << "the GPU sort's order differs from the CPU's";
      const auto d = image_diff(gpu.rgba, cpu.rgba);
      EXPECT_LE(d.max, 1) << "mean " << d.mean;
      // The CPU order is what blending needs: depth descending, exact ties by ascending id.
      size_t ties = 0;
      for (size_t k = 1; k < cpu.order.size(); ++k) {
        const float z0 = cloud.positions(cpu.order[k - 1], 2), z1 = cloud.positions(cpu.order[k], 2);
        ASSERT_GE(z0, z1);
        if (z0 == z1) {
          ++ties;
          ASSERT_LT(cpu.order[k - 1], cpu.order[k]);
        }
      }
      if (n >= 3001) {
        EXPECT_GT(ties, n / 20) << "the test should exercise ties";
      }
      if (n >= 700 && !o.depth_range) {
        EXPECT_GT(cpu.drawn, n / 2);
      }
    }
    // Without SH rotations too, and back to CPU geometry afterwards.
    const GlBuffer bp(g.pos), bc(g.cov);
    r->update_splat_geometry_gpu(bp.id, bc.id, 0, n);
    const Drawn gpu = draw(*r, cam, quads);
    r->update_splat_geometry(g.pos.data(), g.cov.data(), nullptr, n);
    const Drawn cpu = draw(*r, cam, quads);
    EXPECT_TRUE(gpu.order == cpu.order);
    EXPECT_LE(image_diff(gpu.rgba, cpu.rgba).max, 1);
  }
}

TEST(GpuGeometry, RejectsAnotherCount) {
  ANAMORPH_REQUIRE_GL(r);
  const SplatCloud cloud = test_cloud(10, 1);
  r->upload_splats(cloud);
  const Geometry g = geometry_of(cloud, 2);
  const GlBuffer bp(g.pos), bc(g.cov);
  EXPECT_THROW(r->update_splat_geometry_gpu(bp.id, bc.id, 0, 9), InputError);
  EXPECT_THROW(r->update_splat_geometry_gpu(0, 0, 0, 10), InputError);
}

TriMesh coloured_quad(float z) {
  TriMesh m;
  m.name = "quad";
  m.vertices.resize(4, 3);
  m.vertices << -0.5f, -0.4f, z, 0.5f, -0.4f, z, 0.5f, 0.4f, z, -0.5f, 0.4f, z;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  m.colors.resize(4, 4);
  m.colors << 1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 0, 1;
  return m;
}

TEST(ShareModel, DrawsTheSourcesUploadWithItsOwnGeometry) {
  ANAMORPH_REQUIRE_GL(a);
  const Camera cam = test::make_camera(160, 120, 150, 80, 60);
  const SplatCloud cloud = test_cloud(5000, 3);
  a->upload_splats(cloud);
  a->upload_meshes({coloured_quad(4.f)});
  const size_t a_uploads = a->stats().splat_uploads;
  Renderer b;
  b.share_model(*a);
  EXPECT_EQ(b.stats().splat_uploads, 0u);
  EXPECT_EQ(b.stats().mesh_uploads, 0u);
  EXPECT_EQ(b.stats().splats_uploaded, 5000u);
  a->draw(cam);
  const Image a0 = a->read_back().rgba;
  b.draw(cam);
  const Image b0 = b.read_back().rgba;
  EXPECT_EQ(image_diff(a0, b0).max, 0) << "a shared model draws as its source";

  // b's own geometry (splats pushed back, the quad moved): b changes, a does not.
  Geometry g = geometry_of(cloud, 4);
  for (size_t i = 0; i < cloud.size(); ++i) g.pos[3 * i + 2] += 0.5f, g.pos[3 * i] += 0.3f;
  b.update_splat_geometry(g.pos.data(), g.cov.data(), g.rot.data(), cloud.size());
  TriMesh moved = coloured_quad(4.f);
  moved.vertices.col(0).array() += 0.4f;
  b.update_mesh_vertices({moved});
  b.draw(cam);
  const Image b1 = b.read_back().rgba;
  EXPECT_GT(image_diff(b0, b1).mean, 1.0) << "b's geometry update shows in b";
  a->draw(cam);
  EXPECT_EQ(image_diff(a0, a->read_back().rgba).max, 0) << "and not in a";
  EXPECT_EQ(b.stats().splat_uploads, 0u);
  EXPECT_EQ(a->stats().splat_uploads, a_uploads);

  // A new upload on a leaves b drawing the shared buffers it holds.
  a->upload_splats(test_cloud(300, 9));
  a->upload_meshes({});
  b.draw(cam);
  EXPECT_EQ(image_diff(b1, b.read_back().rgba).max, 0);
  // And a third renderer shares b's state, geometry included.
  Renderer c;
  c.share_model(b);
  c.draw(cam);
  EXPECT_EQ(image_diff(b1, c.read_back().rgba).max, 0);
}

}  // namespace
}  // namespace anamorph
