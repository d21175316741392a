// The GPU packing of a field (field_gpu_data.h), checked without GL: a float mirror of field.glsl's
// point location and φ lookup, read only from the packed tables, must give the rig's φ and Dφ
// (RigWarp, double) inside the rig, in the skirt and beyond the box; re-posing repacks one layer only.
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/field_gpu_data.h"
#include "anamorph/field/grid_affine_warp.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "test_helpers.h"

namespace anamorph {
namespace {

// A filled ellipse with a notch (a non-convex silhouette), w × h.
Image blob_mask(int w, int h) {
  Image m(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double u = (x + 0.5 - 0.5 * w) / (0.32 * w), v = (y + 0.5 - 0.5 * h) / (0.22 * h);
      const bool notch = x > 0.5 * w && std::abs(y + 0.5 - 0.5 * h) < 0.04 * h;
      *m.pixel(x, y) = (u * u + v * v <= 1.0 && !notch) ? 255 : 0;
    }
  return m;
}

Rig test_rig(int size, double dx, double rot) {
  OrbitParams op = test::test_orbit();
  op.width = op.height = size;
  const double s = size / 200.0;
  Rig rig = build_rig(blob_mask(size, size), {0.0, 0.0}, op,
                      {{60 * s, 100 * s}, {140 * s, 90 * s}, {100 * s, 112 * s}});
  rig.handles[0].translation = {dx, -0.5 * dx};
  rig.handles[1].rotation = rot;
  rig.handles[1].translation = {-0.3 * dx, 0.2 * dx};
  return rig;
}

// The shader's lookup (render/shaders/field.glsl, field_warp) on the packed tables, in float.
struct PackedWarp {
  const FieldGpuData& d;
  int layer;
  const float* texel(const std::vector<float>& t, size_t i) const { return t.data() + 4 * i; }
  void displacement(float qx, float qy, float du[2], float jac[4]) const {
    const float* box = texel(d.layers, 8 * layer + 4);
    const float inv_cell = texel(d.layers, 8 * layer + 5)[0];
    const uint32_t* h = d.uints.data() + 8 * layer;
    const float cx = std::clamp(qx, box[0], box[2]), cy = std::clamp(qy, box[1], box[3]);
    const int nx = static_cast<int>(h[3]), ny = static_cast<int>(h[4]);
    const int i = std::clamp(static_cast<int>((cx - box[0]) * inv_cell), 0, nx - 1);
    const int j = std::clamp(static_cast<int>((cy - box[1]) * inv_cell), 0, ny - 1);
    const uint32_t c = h[0] + static_cast<uint32_t>(j * nx + i);
    int best = -1;
    float best_min = -1e30f;
    for (uint32_t e = d.uints[c]; e < d.uints[c + 1]; ++e) {
      const uint32_t t = h[2] + d.uints[h[1] + e];
      const float* a = texel(d.tri_rest, 2 * t);
      const float* b = texel(d.tri_rest, 2 * t + 1);
      const float px = cx - a[0], py = cy - a[1];
      const float l1 = a[2] * px + a[3] * py, l2 = b[0] * px + b[1] * py;
      const float mn = std::min(std::min(l1, l2), 1.f - l1 - l2);
      if (mn > best_min) best_min = mn, best = static_cast<int>(t);
      if (mn >= 0.f) break;
    }
    ASSERT_GE(best, 0) << "no candidate at " << qx << ", " << qy;
    const float* a = texel(d.tri_rest, 2 * static_cast<size_t>(best));
    const float* m = texel(d.tri_map, 2 * static_cast<size_t>(best));
    const float* o = texel(d.tri_map, 2 * static_cast<size_t>(best) + 1);
    const float px = cx - a[0], py = cy - a[1];
    du[0] = m[0] * px + m[1] * py + o[0];
    du[1] = m[2] * px + m[3] * py + o[1];
    const float inx = (qx >= box[0] && qx <= box[2]) ? 1.f : 0.f,
                iny = (qy >= box[1] && qy <= box[3]) ? 1.f : 0.f;
    jac[0] = (m[0] + 1.f) * inx + (1.f - inx);
    jac[1] = m[1] * iny;
    jac[2] = m[2] * inx;
    jac[3] = (m[3] + 1.f) * iny + (1.f - iny);
  }
};

DeformationField rig_field(const std::vector<std::shared_ptr<const Warp2D>>& warps) {
  DeformationField f;
  for (size_t k = 0; k < warps.size(); ++k)
    f.add_layer(test::orbit_layer(warps[k], 30.0 * k, 0.0, 20.0, "rig"));
  return f;
}

// φ from the packed tables equals RigWarp's φ at random points over and around the box.
void expect_matches(const FieldGpuData& d, int layer, const RigWarp& w, const Rig& rig, unsigned seed) {
  const PackedWarp pw{d, layer};
  const Eigen::Vector4d box = rig.mesh.skirt_box;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(box[0] - 80, box[2] + 80), uy(box[1] - 80, box[3] + 80);
  double worst = 0;
  int beyond = 0, jac_off = 0;
  for (int s = 0; s < 20000; ++s) {
    Eigen::Vector2d q(ux(rng), uy(rng));
    if (s < 2000) q = rig.mesh.vertices.row(s % rig.mesh.vertices.rows()).transpose();  // on vertices
    beyond += (q.x() < box[0] || q.x() > box[2] || q.y() < box[1] || q.y() > box[3]) ? 1 : 0;
    Eigen::Matrix2d J;
    const Eigen::Vector2d u = w.map(q, &J);
    float du[2] = {0, 0}, jf[4] = {0, 0, 0, 0};
    pw.displacement(static_cast<float>(q.x()), static_cast<float>(q.y()), du, jf);
    worst = std::max(worst, (Eigen::Vector2d(du[0], du[1]) - (u - q)).norm());
    // At a vertex or an edge two triangles are equally right; compare Dφ only strictly inside.
    if (s >= 2000) {
      Eigen::Matrix2d Jf;
      Jf << jf[0], jf[1], jf[2], jf[3];
      jac_off += (Jf - J).norm() > 1e-4 ? 1 : 0;
    }
  }
  EXPECT_GT(beyond, 1000);  // the test covers beyond the box
  EXPECT_LT(worst, 2e-3) << "px";
  // Dφ may differ only where a float point lands in the neighbouring triangle (within ~1e-5 px of an
  // edge): practically never for random points.
  EXPECT_LE(jac_off, 2);
}

TEST(FieldGpuData, PackedTablesReproduceTheRigWarp) {
  const Rig r0 = test_rig(200, 18.0, 0.4), r1 = test_rig(160, -12.0, -0.3);
  auto w0 = std::make_shared<RigWarp>(r0), w1 = std::make_shared<RigWarp>(r1);
  const DeformationField f = rig_field({w0, w1});
  ASSERT_TRUE(field_gpu_supported(f));
  for (double cell : {1.0, 2.0, 5.0}) {
    const FieldGpuData d = pack_field_gpu(f, {.width = 1024, .cell_px = cell});
    ASSERT_EQ(d.layer_count(), 2u);
    EXPECT_EQ(d.layers.size() % (4 * 1024), 0u);
    EXPECT_EQ(d.uints.size() % 1024, 0u);
    EXPECT_EQ(d.tri_rest.size(), d.tri_map.size());
    EXPECT_EQ(d.info[0].tri_count, static_cast<size_t>(w0->all_triangles().rows()));
    EXPECT_EQ(d.info[1].tri_begin, d.info[0].tri_count);
    // The box is the rig's skirt box.
    for (int i = 0; i < 4; ++i)
      EXPECT_FLOAT_EQ(d.layers[4 * 4 + i], static_cast<float>(r0.mesh.skirt_box[i]));
    expect_matches(d, 0, *w0, r0, 1);
    expect_matches(d, 1, *w1, r1, 2);
  }
}

TEST(FieldGpuData, LayerRecordHoldsCameraAndDepth) {
  const Rig r0 = test_rig(200, 10.0, 0.0);
  DeformationField f;
  FieldLayer l = test::orbit_layer(std::make_shared<RigWarp>(r0), 40.0, 10.0);
  l.depth.use_range = true;
  l.depth.near = 2.5;
  l.depth.far = 3.25;
  l.depth.falloff = 0.25;
  f.add_layer(l);
  const FieldGpuData d = pack_field_gpu(f, {.width = 64});
  EXPECT_EQ(d.width_log2, 6);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_FLOAT_EQ(d.layers[4 * i + j], static_cast<float>(l.camera.R(i, j)));
  EXPECT_FLOAT_EQ(d.layers[3], static_cast<float>(l.camera.fx));
  EXPECT_FLOAT_EQ(d.layers[15], static_cast<float>(l.camera.cy));
  EXPECT_FLOAT_EQ(d.layers[23], 2.f);  // smooth range
  EXPECT_FLOAT_EQ(d.layers[26], 2.25f);
  EXPECT_FLOAT_EQ(d.layers[27], 3.5f);
  EXPECT_FLOAT_EQ(d.layers[28], 4.f);
}

TEST(FieldGpuData, ReposingRepacksOnlyThatLayersMaps) {
  Rig r0 = test_rig(200, 18.0, 0.4), r1 = test_rig(160, -12.0, -0.3);
  auto w0 = std::make_shared<RigWarp>(r0), w1 = std::make_shared<RigWarp>(r1);
  const DeformationField f = rig_field({w0, w1});
  FieldGpuData d = pack_field_gpu(f, {.width = 256});
  const FieldGpuData before = d;
  r1.handles[0].translation = {25.0, 30.0};
  auto w1b = std::make_shared<RigWarp>(r1);
  const auto [first, last] = repack_layer_maps(d, 1, *w1b);
  EXPECT_EQ(d.uints, before.uints);
  EXPECT_EQ(d.tri_rest, before.tri_rest);
  EXPECT_EQ(d.layers, before.layers);
  const size_t row = 4 * 256;
  size_t changed_lo = d.tri_map.size(), changed_hi = 0;
  for (size_t i = 0; i < d.tri_map.size(); ++i)
    if (d.tri_map[i] != before.tri_map[i]) changed_lo = std::min(changed_lo, i), changed_hi = i;
  ASSERT_LE(changed_lo, changed_hi) << "the new pose changed nothing";
  EXPECT_GE(static_cast<int>(changed_lo / row), first);
  EXPECT_LE(static_cast<int>(changed_hi / row), last);
  EXPECT_GE(changed_lo, 8 * d.info[1].tri_begin);  // layer 0 untouched
  expect_matches(d, 1, *w1b, r1, 3);
  // A different rest mesh is refused.
  EXPECT_THROW(repack_layer_maps(d, 0, *w1b), InputError);
  EXPECT_THROW(repack_layer_maps(d, 5, *w1b), InputError);
}

// Any warp with an affine triangulation runs on the GPU, not only a rig's: a GridAffineWarp's φ from
// the packed tables equals its own at random points over and around its domain.
TEST(FieldGpuData, GridAffineWarpRunsOnTheGpu) {
  const auto w = std::make_shared<GridAffineWarp>(
      GridAffineWarp::from_function(40.0, 30.0, 6.0, 20, 16, [](const Eigen::Vector2d& q) {
        return SwirlWarp(Eigen::Vector2d(100, 80), 40.0, 0.6).map(q, nullptr);
      }));
  const DeformationField f = rig_field({w});
  ASSERT_TRUE(field_gpu_supported(f));
  const FieldGpuData d = pack_field_gpu(f, {.width = 256, .cell_px = 2.0});
  EXPECT_EQ(d.info[0].tri_count, static_cast<size_t>(2 * 20 * 16));
  const PackedWarp pw{d, 0};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0.0, 200.0), uy(0.0, 160.0);  // domain [40, 160] x [30, 126]
  double worst = 0;
  int beyond = 0, jac_off = 0;
  for (int s = 0; s < 20000; ++s) {
    const Eigen::Vector2d q(ux(rng), uy(rng));
    beyond += (q.x() < 40 || q.x() > 160 || q.y() < 30 || q.y() > 126) ? 1 : 0;
    Eigen::Matrix2d J;
    const Eigen::Vector2d u = w->map(q, &J);
    float du[2] = {0, 0}, jf[4] = {0, 0, 0, 0};
    pw.displacement(static_cast<float>(q.x()), static_cast<float>(q.y()), du, jf);
    worst = std::max(worst, (Eigen::Vector2d(du[0], du[1]) - (u - q)).norm());
    Eigen::Matrix2d Jf;
    Jf << jf[0], jf[1], jf[2], jf[3];
    jac_off += (Jf - J).norm() > 1e-4 ? 1 : 0;
  }
  EXPECT_GT(beyond, 5000);
  EXPECT_LT(worst, 2e-3) << "px";
  EXPECT_LE(jac_off, 2);
}

TEST(FieldGpuData, NonAffineWarpsAndBadOptionsAreClearErrors) {
  DeformationField f;
  f.add_layer(test::orbit_layer(std::make_shared<SwirlWarp>(Eigen::Vector2d(200, 200), 80.0, 0.5), 0, 0, 15,
                                "swirl"));
  EXPECT_FALSE(field_gpu_supported(f));
  try {
    pack_field_gpu(f);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'swirl'"), std::string::npos) << e.what();
  }
  const DeformationField g = rig_field({std::make_shared<RigWarp>(test_rig(200, 5, 0))});
  EXPECT_THROW(pack_field_gpu(g, {.width = 100}), InputError);
  EXPECT_THROW(pack_field_gpu(g, {.width = 8192}), InputError);
  EXPECT_THROW(pack_field_gpu(g, {.cell_px = 0.0}), InputError);
}

TEST(FieldGpuData, ViewListsActingLayersWithWeights) {
  const auto w = std::make_shared<RigWarp>(test_rig(200, 5, 0));
  DeformationField f = rig_field({w, w, w});
  f.set_layer_enabled(1, false);
  const OrbitView v{deg_to_rad(10.0), 0.0};
  const FieldGpuView gv = field_gpu_view(f, v);
  const std::vector<size_t> act = f.active_layers(v);
  ASSERT_EQ(gv.layers.size(), act.size());
  for (size_t i = 0; i < act.size(); ++i) {
    EXPECT_EQ(gv.layers[i], static_cast<int>(act[i]));
    EXPECT_FLOAT_EQ(gv.weights[i], static_cast<float>(f.weights(v)[act[i]]));
  }
  EXPECT_EQ(std::count(gv.layers.begin(), gv.layers.end(), 1), 0);
  EXPECT_FALSE(gv.vdg);
}

}  // namespace
}  // namespace anamorph
