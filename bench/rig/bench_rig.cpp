// Rig speed on 400×400 silhouettes: the bear of the tests, and the demo bunny seen from the front
// (its mesh projected and filled without GL, framed as the demo frames it): triangulation, weights for
// 10 handles (and bones and a cage beside point handles), evaluating φ. Mesh sizes are reported as counters
// (vertices, triangles).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "anamorph/core/camera.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/rig/bbw.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

const std::vector<Eigen::Vector2d> kHandles = {{200, 110}, {150, 62},  {250, 62},  {200, 200}, {200, 280},
                                               {80, 240},  {320, 240}, {160, 360}, {240, 360}, {200, 160}};

const Image& bear() {
  static const Image m = test::bear_mask();
  return m;
}

// The demo bunny's coverage from the front view (azimuth 0, elevation 0), 400×400, vertical field of
// view 50°, the orbit radius chosen as frame_model does (the bounding sphere fits with 5 % margin):
// every triangle of the demo mesh projected and filled.
struct BunnyView {
  Image mask;
  std::vector<Eigen::Vector2d> handles;  // 10 demo feature points, projected
};

const BunnyView& bunny() {
  static const BunnyView b = [] {
    const TriMesh mesh = make_demo_mesh();
    const Eigen::Vector3f lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
    OrbitParams p;
    p.target = (0.5f * (lo + hi)).cast<double>();
    p.fov_y = deg_to_rad(50.0);
    p.width = p.height = 400;
    p.radius = 1.05 * (0.5 * (hi - lo).cast<double>().norm()) / std::sin(0.5 * p.fov_y);
    const Camera cam = make_orbit_camera(OrbitView{}, p);
    cv::Mat m(p.height, p.width, CV_8U, cv::Scalar(0));
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      cv::Point pts[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d uv =
            cam.project(mesh.vertices.row(mesh.faces(f, k)).transpose().cast<double>());
        pts[k] =
            cv::Point(static_cast<int>(std::lround(uv.x() * 16)), static_cast<int>(std::lround(uv.y() * 16)));
      }
      cv::fillConvexPoly(m, pts, 3, cv::Scalar(255), cv::LINE_8, 4);  // 4 fractional bits
    }
    BunnyView out;
    out.mask = test::to_image(m);
    for (const char* name : {"head_top", "left_ear_tip", "right_ear_tip", "nose_tip", "chin", "belly",
                             "left_hand", "right_hand", "left_foot", "right_foot"})
      out.handles.push_back(cam.project(demo_feature_point(name).position.cast<double>()));
    return out;
  }();
  return b;
}

void BM_Silhouette(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(extract_silhouette(bear()));
}
BENCHMARK(BM_Silhouette)->Unit(benchmark::kMillisecond);

void BM_Triangulate(benchmark::State& state) {
  const Silhouette s = extract_silhouette(bear());
  Triangulation t;
  for (auto _ : state) t = triangulate_silhouette(s, kHandles);
  state.counters["vertices"] = static_cast<double>(t.mesh.vertices.rows());
  state.counters["triangles"] = static_cast<double>(t.mesh.triangles.rows());
}
BENCHMARK(BM_Triangulate)->Unit(benchmark::kMillisecond);

void BM_Bbw10(benchmark::State& state) {
  const Triangulation t = triangulate_silhouette(extract_silhouette(bear()), kHandles);
  BbwOptions o;
  o.parallel = state.range(0) != 0;
  double assembly = 0, analyze = 0, solve = 0, iters = 0;
  for (auto _ : state) {
    BbwSolver solver(t.mesh.vertices, t.mesh.triangles, t.handle_vertices, o);
    benchmark::DoNotOptimize(solver.solve());
    assembly += solver.stats().assembly_ms;
    analyze += solver.stats().analyze_ms;
    solve += solver.stats().solve_ms;
    for (int i : solver.stats().iterations) iters += i;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["assembly_ms"] = assembly / n;
  state.counters["analyze_ms"] = analyze / n;
  state.counters["solve_ms"] = solve / n;
  state.counters["factorizations"] = 1 + iters / n;
  state.counters["vertices"] = static_cast<double>(t.mesh.vertices.rows());
}
BENCHMARK(BM_Bbw10)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// What build_rig does: the same weights, the active sets seeded from a 16× coarser mesh.
void BM_Bbw10CoarseToFine(benchmark::State& state) {
  Rig rig = build_rig(bear(), {}, OrbitParams{}, kHandles);
  for (auto _ : state) {
    solve_weights(rig);
    benchmark::DoNotOptimize(rig.weights.data());
  }
  state.counters["vertices"] = static_cast<double>(rig.mesh.vertices.rows());
}
BENCHMARK(BM_Bbw10CoarseToFine)->Unit(benchmark::kMillisecond);

// Bones and a cage beside point handles on the bear: 6 points (ears, arms, feet), 2 bones (down the
// upper body, up the head) and a 4-corner cage on the belly, 12 weight columns; the same solve as
// BM_Bbw10 (its boundary conditions from rig_bbw_constraints), then what build_rig does (seeded).
Rig mixed_bear_rig() {
  RigShapes shapes;
  RigBone body, head;
  body.from = {200, 150};
  body.to = {200, 225};
  head.from = {200, 85};
  head.to = {200, 130};
  shapes.bones = {body, head};
  RigCage cage;
  cage.corners = {{150, 250}, {250, 250}, {250, 300}, {150, 300}};
  shapes.cages.push_back(cage);
  return build_rig(bear(), {}, OrbitParams{},
                   {{150, 62}, {250, 62}, {80, 240}, {320, 240}, {160, 360}, {240, 360}}, {}, shapes);
}

void BM_BbwBonesCage(benchmark::State& state) {
  const Rig rig = mixed_bear_rig();
  const BbwConstraints c = rig_bbw_constraints(rig);
  BbwOptions o;
  o.parallel = state.range(0) != 0;
  double solve = 0, iters = 0;
  for (auto _ : state) {
    BbwSolver solver(rig.mesh.vertices, rig.mesh.triangles, c, o);
    benchmark::DoNotOptimize(solver.solve());
    solve += solver.stats().solve_ms;
    for (int i : solver.stats().iterations) iters += i;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["solve_ms"] = solve / n;
  state.counters["factorizations"] = 1 + iters / n;
  state.counters["vertices"] = static_cast<double>(rig.mesh.vertices.rows());
  state.counters["fixed_vertices"] = static_cast<double>(c.vertices.size());
  state.counters["handles"] = static_cast<double>(rig.handles.size());
}
BENCHMARK(BM_BbwBonesCage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_BbwBonesCageCoarseToFine(benchmark::State& state) {
  Rig rig = mixed_bear_rig();
  for (auto _ : state) {
    solve_weights(rig);
    benchmark::DoNotOptimize(rig.weights.data());
  }
  state.counters["vertices"] = static_cast<double>(rig.mesh.vertices.rows());
}
BENCHMARK(BM_BbwBonesCageCoarseToFine)->Unit(benchmark::kMillisecond);

void BM_BunnyTriangulate(benchmark::State& state) {
  const Silhouette s = extract_silhouette(bunny().mask);
  Triangulation t;
  for (auto _ : state) t = triangulate_silhouette(s, bunny().handles);
  state.counters["vertices"] = static_cast<double>(t.mesh.vertices.rows());
  state.counters["triangles"] = static_cast<double>(t.mesh.triangles.rows());
}
BENCHMARK(BM_BunnyTriangulate)->Unit(benchmark::kMillisecond);

void BM_BunnyBbw10CoarseToFine(benchmark::State& state) {
  Rig rig = build_rig(bunny().mask, {}, OrbitParams{}, bunny().handles);
  for (auto _ : state) {
    solve_weights(rig);
    benchmark::DoNotOptimize(rig.weights.data());
  }
  state.counters["vertices"] = static_cast<double>(rig.mesh.vertices.rows());
}
BENCHMARK(BM_BunnyBbw10CoarseToFine)->Unit(benchmark::kMillisecond);

void BM_WarpEval(benchmark::State& state) {
  Rig rig = build_rig(bear(), {}, OrbitParams{}, kHandles);
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    rig.handles[j].translation = {5.0 * static_cast<double>(j % 3), -3.0 * static_cast<double>(j % 2)};
    rig.handles[j].rotation = 0.05 * static_cast<double>(j);
  }
  RigWarpOptions wo;
  wo.parallel_batch = state.range(1) != 0;
  const RigWarp warp(rig, wo);
  const size_t n = 1 << 20;
  std::vector<double> q(2 * n), out(2 * n), jac(4 * n);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 400.0);
  for (double& v : q) v = u(rng);
  if (state.range(2) != 0) {  // coherent order (scanlines of 1 px), as from a rasteriser
    std::vector<std::pair<double, double>> pts(n);
    for (size_t i = 0; i < n; ++i) pts[i] = {q[2 * i + 1], q[2 * i]};
    std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) {
      return std::floor(a.first) != std::floor(b.first) ? a.first < b.first : a.second < b.second;
    });
    for (size_t i = 0; i < n; ++i) q[2 * i] = pts[i].second, q[2 * i + 1] = pts[i].first;
  }
  const bool with_jac = state.range(0) != 0;
  for (auto _ : state) {
    warp.map_batch(q.data(), n, out.data(), with_jac ? jac.data() : nullptr);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
  state.counters["ns_per_point"] = benchmark::Counter(
      static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["candidates_per_cell"] = warp.mean_candidates();
}
// Args: with Jacobian, parallel batch, coherent (sorted) points.
BENCHMARK(BM_WarpEval)
    ->Args({0, 0, 0})
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({1, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
