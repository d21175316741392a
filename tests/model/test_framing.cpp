// The framing rule (anamorph/model/framing.h) on real captures from ../shared/data/splats and on scenes
// composed from them: a clean capture is framed as by its bounding box, floaters added far from it
// barely move the framing (while they would blow up a bounding-box framing), meshes count whole, an
// explicit target and radius are taken as given (inside the model too), bad options are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/framing.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

const fs::path kSplats = fs::path(ANAMORPH_SHARED_DATA) / "splats";
const char* const kCaptures[] = {"donut_fused.ply", "guitar.compressed.ply", "biker.spz"};

Model capture(const char* name) {
  Model m;
  m.splats = read_splats(kSplats / name);
  return m;
}

float logit(float o) { return std::log(o / (1.f - o)); }

// Appends `count` splats copied from existing ones (so every array is filled alike), moved to `where`.
void append_splats(SplatCloud& s, size_t count, const std::function<Eigen::Vector3f(size_t)>& where,
                   float opacity) {
  const size_t n = s.size();
  SplatCloud out;
  out.resize(n + count, s.sh_degree, s.normals.rows() > 0);
  out.extras.clear();
  for (size_t i = 0; i < n + count; ++i) {
    const auto src = static_cast<Eigen::Index>(i < n ? i : i % n), dst = static_cast<Eigen::Index>(i);
    out.positions.row(dst) = s.positions.row(src);
    out.log_scales.row(dst) = s.log_scales.row(src);
    out.rotations.row(dst) = s.rotations.row(src);
    out.opacity_logits[dst] = s.opacity_logits[src];
    out.sh_dc.row(dst) = s.sh_dc.row(src);
    if (out.sh_rest.cols() > 0) out.sh_rest.row(dst) = s.sh_rest.row(src);
    if (out.normals.rows() > 0) out.normals.row(dst) = s.normals.row(src);
    if (i >= n) {
      out.positions.row(dst) = where(i - n).transpose();
      out.opacity_logits[dst] = logit(opacity);
    }
  }
  s = std::move(out);
}

// A scene as users' captures are: the capture standing on a ground disc of splats (2.5× its size) and
// `floaters` splats scattered 4 to 10 bounding radii of the capture above and around it (beyond the
// ground's edge, as the floaters of a trained scene lie outside the subject and the ground under it).
Model scene_of(Model m, size_t floaters, float floater_opacity, unsigned seed) {
  const Bounds b = m.bounds();
  const Eigen::Vector3f c = b.center();
  const float r = b.radius();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const float two_pi = 6.2831853f;
  append_splats(
      m.splats, m.splats.size() / 5,
      [&](size_t) {
        const float a = two_pi * u(rng), d = 2.5f * r * std::sqrt(u(rng));
        return Eigen::Vector3f(c.x() + d * std::cos(a), b.max.y(), c.z() + d * std::sin(a));
      },
      0.9f);
  append_splats(
      m.splats, floaters,
      [&](size_t) {
        const float a = two_pi * u(rng), el = 1.2f * u(rng), d = r * (4.f + 6.f * u(rng));
        return Eigen::Vector3f(
            c.x() + d * std::cos(el) * std::cos(a), c.y() - d * std::sin(el),
            c.z() + d * std::cos(el) * std::sin(a));  // y down: "above" is −y in these files
      },
      floater_opacity);
  return m;
}

#define SKIP_WITHOUT_SPLATS() \
  if (!fs::is_directory(kSplats)) GTEST_SKIP() << "shared test data absent: " << kSplats

}  // namespace

// A clean capture: the bulk rule frames it as its bounding box does (its extremities lie near its bulk).
TEST(Framing, CleanCapturesFramedAsByTheirBoundingBox) {
  SKIP_WITHOUT_SPLATS();
  for (const char* name : kCaptures) {
    const Model m = capture(name);
    const OrbitParams bulk = frame_model(m, {.width = 400, .height = 400});
    const OrbitParams box = frame_bounds(m.bounds(), {.width = 400, .height = 400});
    const double r = m.bounds().radius();
    std::printf("%s: %zu splats, bbox radius %.4f; bulk framing radius %.4f vs box %.4f, target moved %.4f\n",
                name, m.splats.size(), r, bulk.radius, box.radius, (bulk.target - box.target).norm());
    EXPECT_NEAR(bulk.radius / box.radius, 1.0, 0.05) << name;
    EXPECT_LT((bulk.target - box.target).norm(), 0.05 * r) << name;
  }
}

// The same captures as scenes with ground and floaters: the floaters barely change the framing, while
// the bounding box of the scene is several times larger (so the test would fail on a box framing).
TEST(Framing, FloatersDoNotChangeTheFraming) {
  SKIP_WITHOUT_SPLATS();
  for (const char* name : kCaptures) {
    const Model clean = scene_of(capture(name), 0, 0.f, 1);
    for (const float opacity : {0.05f, 0.3f, 0.9f}) {
      const Model noisy = scene_of(capture(name), clean.splats.size() / 200, opacity, 1);  // 0.5 % floaters
      const OrbitParams a = frame_model(clean, {.width = 400, .height = 300});
      const OrbitParams b = frame_model(noisy, {.width = 400, .height = 300});
      const OrbitParams box = frame_bounds(noisy.bounds(), {.width = 400, .height = 300});
      std::printf(
          "%s + floaters (opacity %.2f): radius %.4f (clean scene %.4f, bounding box %.4f), target moved "
          "%.4f\n",
          name, opacity, b.radius, a.radius, box.radius, (b.target - a.target).norm());
      EXPECT_NEAR(b.radius / a.radius, 1.0, 0.05) << name << " opacity " << opacity;
      EXPECT_LT((b.target - a.target).norm(), 0.05 * a.radius) << name << " opacity " << opacity;
      EXPECT_GT(box.radius, 2.0 * b.radius)
          << name << ": the floaters do not lie far out (the test proves nothing)";
    }
  }
}

// The estimate on a strided sample agrees with the full one.
TEST(Framing, SampledQuantilesAgree) {
  SKIP_WITHOUT_SPLATS();
  const Model noisy = scene_of(capture("biker.spz"), 800, 0.3f, 2);
  const OrbitParams full = frame_model(noisy, {.width = 400, .height = 400});
  const OrbitParams sampled =
      frame_model(noisy, {.width = 400, .height = 400, .bulk = {.max_samples = 5000}});
  EXPECT_NEAR(sampled.radius / full.radius, 1.0, 0.02);
  EXPECT_LT((sampled.target - full.target).norm(), 0.02 * full.radius);
}

// Meshes count whole: a mesh is framed exactly as by its bounding box, far vertices included.
TEST(Framing, MeshesCountWhole) {
  Model m = make_demo_model(false);
  TriMesh far = m.meshes[0];
  far.vertices.rowwise() += Eigen::RowVector3f(0.f, 30.f, 0.f);
  m.meshes.push_back(far);
  const OrbitParams p = frame_model(m, {.width = 200, .height = 200});
  const OrbitParams q = frame_bounds(m.bounds(), {.width = 200, .height = 200});
  EXPECT_EQ(p.radius, q.radius);
  EXPECT_EQ(p.target, q.target);
}

// The demo splats are a clean object: framed bit-identically to their bounding box (the old rule), so
// renders and golden numbers made with the old framing stay as they were.
TEST(Framing, DemoSplatsFramedBitIdenticallyToTheirBox) {
  const Model m = make_demo_model(true, {.splat_count = 20000});
  const OrbitParams p = frame_model(m, {.width = 400, .height = 400});
  const OrbitParams q = frame_bounds(m.bounds(), {.width = 400, .height = 400});
  EXPECT_EQ(p.radius, q.radius);
  EXPECT_EQ(p.target, q.target);
}

// An explicit target is the orbit target; the default radius then fits the box about that target
// (every corner of the box inside the image).
TEST(Framing, TargetAndRadiusAreTaken) {
  const Model m = make_demo_model(true, {.splat_count = 5000});
  const Bounds b = model_bulk_bounds(m);
  const Eigen::Vector3d t = b.max.cast<double>();
  const OrbitParams p = frame_model(m, {.width = 320, .height = 240, .target = t});
  EXPECT_EQ(p.target, t);
  for (const OrbitView v : {OrbitView{0.0, 0.0}, OrbitView{1.0, 0.4}, OrbitView{-2.5, -0.7}}) {
    const Camera cam = make_orbit_camera(v, p);
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? b.max.x() : b.min.x(), (c & 2) ? b.max.y() : b.min.y(),
                                   (c & 4) ? b.max.z() : b.min.z());
      const Eigen::Vector2d px = cam.project(corner);
      EXPECT_GT(cam.to_camera(corner).z(), 0.0);
      EXPECT_TRUE(px.x() >= 0 && px.x() <= 320 && px.y() >= 0 && px.y() <= 240) << px.transpose();
    }
  }
  // A radius inside the model is allowed (the camera stands in the scene; the near plane clips).
  const OrbitParams inside = frame_model(m, {.radius = 0.1 * b.radius(), .width = 64, .height = 64});
  EXPECT_DOUBLE_EQ(inside.radius, 0.1 * b.radius());
}

TEST(Framing, BadOptionsAreRefused) {
  const Model m = make_demo_model(true, {.splat_count = 1000});
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (const double r : {0.0, -1.0, nan, inf}) EXPECT_THROW(frame_model(m, {.radius = r}), InputError) << r;
  EXPECT_THROW(frame_model(m, {.target = Eigen::Vector3d(0, nan, 0)}), InputError);
  EXPECT_THROW(frame_model(m, {.fov_deg = 0}), InputError);
  EXPECT_THROW(frame_model(m, {.width = 0}), InputError);
  EXPECT_THROW(frame_model(m, {.bulk = {.quantile = 0.5}}), InputError);
  EXPECT_THROW(frame_model(m, {.bulk = {.margin = -1}}), InputError);
  EXPECT_THROW(frame_model(Model{}), InputError);
  EXPECT_THROW(frame_bounds(Bounds{}), InputError);
}
