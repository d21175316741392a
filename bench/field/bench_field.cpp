// Field evaluation and splat update for a large model: 750K Gaussians, 5 active layers, an analytic
// warp (BumpWarp, one exp per point) and a grid piecewise-affine warp (GridAffineWarp, the memory
// pattern of a rig's φ). Also 50 layers of which 5 act, and a memory table vs VDG's model copies.
// Run: bench_field [--benchmark_filter=...]; threads: TBB's default (all cores), or
// ANAMORPH_BENCH_THREADS=2 to limit them (the 2-core target).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

#include "anamorph/apply/apply_splats.h"
#include "anamorph/apply/splat_deformer.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/grid_affine_warp.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

namespace anamorph {
namespace {

constexpr size_t kSplats = 750'000;

SplatCloud make_cloud(size_t n, int degree) {
  SplatCloud c;
  c.resize(n, degree, false);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::normal_distribution<float> g;
  for (size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    Eigen::Vector3f p;
    do p = Eigen::Vector3f(u(rng), u(rng), u(rng));
    while (p.squaredNorm() > 1.f);
    c.positions.row(r) = p.transpose();
    c.log_scales.row(r) << std::log(0.01f), std::log(0.004f), std::log(0.002f);
    c.rotations.row(r) << g(rng), g(rng), g(rng), g(rng);
    c.opacity_logits[r] = 0.f;
    c.sh_dc.row(r).setZero();
    for (Eigen::Index k = 0; k < c.sh_rest.cols(); ++k) c.sh_rest(r, k) = 0.1f * g(rng);
  }
  return c;
}

const SplatCloud& cloud(int degree) {
  static const SplatCloud c0 = make_cloud(kSplats, 0);
  static const SplatCloud c3 = make_cloud(kSplats, 3);
  return degree == 0 ? c0 : c3;
}

std::shared_ptr<const GridAffineWarp> grid_warp() {
  static const auto w = [] {
    const SwirlWarp s({200, 200}, 120.0, 0.5);
    return std::make_shared<GridAffineWarp>(GridAffineWarp::from_function(
        0, 0, 2.0, 200, 200, [&](const Eigen::Vector2d& q) { return s.map(q, nullptr); }));
  }();
  return w;
}

// A real rig's φ: the 400×400 bear silhouette of the rig tests (≈3,000 vertices, 10 handles), posed.
const Rig& posed_bear_rig() {
  static const Rig r = [] {
    const std::vector<Eigen::Vector2d> handles = {{200, 110}, {150, 62},  {250, 62},  {200, 200}, {200, 280},
                                                  {80, 240},  {320, 240}, {160, 360}, {240, 360}, {200, 160}};
    Rig rig = build_rig(test::bear_mask(), {}, OrbitParams{}, handles);
    for (size_t j = 0; j < rig.handles.size(); ++j) {
      rig.handles[j].translation = {6.0 * static_cast<double>(j % 3) - 6.0,
                                    -4.0 * static_cast<double>(j % 2)};
      rig.handles[j].rotation = 0.05 * static_cast<double>(j);
    }
    return rig;
  }();
  return r;
}

std::shared_ptr<const RigWarp> rig_warp() {
  static const auto w = std::make_shared<RigWarp>(posed_bear_rig());
  return w;
}

// Layer k's own warp: the bear rig with its handles moved by a k-dependent amount. Every layer has its
// own tables (as real layers do: five rigs do not share caches the way one shared warp would).
std::shared_ptr<const RigWarp> layer_rig_warp(int k) {
  static std::vector<std::shared_ptr<const RigWarp>> warps;
  while (static_cast<int>(warps.size()) <= k) {
    Rig rig = posed_bear_rig();
    const double s = 1.0 + 0.1 * static_cast<double>(warps.size());
    for (RigHandle& h : rig.handles) h.translation *= s;
    warps.push_back(std::make_shared<RigWarp>(rig));
  }
  return warps[static_cast<size_t>(k)];
}

// Which 2D map drives the layers: 0 an analytic bump (one exp per point), 1 a grid piecewise-affine
// warp (400×400 px, 2 px cells; one shared by all layers), 2 a real rig (a RigWarp of the bear per layer).
std::shared_ptr<const Warp2D> layer_warp(int kind, int k) {
  if (kind == 1) return grid_warp();
  if (kind == 2) return layer_rig_warp(k);
  return std::make_shared<BumpWarp>(Eigen::Vector2d(200 + 3 * k, 200), 120.0, Eigen::Vector2d(20, -10));
}

// n layers spread over 360° of azimuth, or 5 layers 4° apart around azimuth 8° (n = 5).
DeformationField make_field(int n, int warp_kind) {
  DeformationField f;
  OrbitParams op;
  op.radius = 3.0;
  for (int k = 0; k < n; ++k) {
    FieldLayer l;
    l.name = "layer " + std::to_string(k);
    l.warp = layer_warp(warp_kind, k);
    // 5 layers at 0..16° (all active at 8°); the others at 70°..290° with 5° widths (B < 1e-30 at 8°).
    const double az = k < 5 ? 4.0 * k : 70.0 + 220.0 * (k - 5) / std::max(1, n - 6);
    l.view = {deg_to_rad(az), 0.0};
    l.camera = make_orbit_camera(l.view, op);
    l.basis.width_azimuth_deg = k < 5 ? 30.0 : 5.0;
    l.basis.width_polar_deg = 30.0;
    f.add_layer(l);
  }
  return f;
}

const OrbitView kView{deg_to_rad(8.0), 0.0};

// φ alone through the field's float path: 1M points uniform in the 400×400 image (random order, or
// sorted into 1-px scanlines as a coherent order), one thread.
void BM_RigDisplacement(benchmark::State& st) {
  const auto w = rig_warp();
  const size_t n = 1 << 20;
  std::vector<float> qx(n), qy(n), dx(n), dy(n), j(4 * n);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.f, 400.f);
  for (size_t i = 0; i < n; ++i) {
    do qx[i] = u(rng), qy[i] = u(rng);  // range 2: a disk of radius 150 px (mostly inside the bear)
    while (st.range(1) != 0 && std::hypot(qx[i] - 200.f, qy[i] - 200.f) > 150.f);
  }
  if (st.range(0) != 0) {
    std::vector<std::pair<float, float>> p(n);
    for (size_t i = 0; i < n; ++i) p[i] = {std::floor(qy[i]) + qx[i] / 400.f, qy[i]};
    std::sort(p.begin(), p.end());
    for (size_t i = 0; i < n; ++i) qx[i] = (p[i].first - std::floor(p[i].first)) * 400.f, qy[i] = p[i].second;
  }
  for (auto _ : st) {
    w->displacement_batch(qx.data(), qy.data(), n, dx.data(), dy.data(), j.data(), n);
    benchmark::DoNotOptimize(dx.data());
  }
  st.counters["ns_per_point"] = benchmark::Counter(static_cast<double>(st.iterations() * n),
                                                   benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RigDisplacement)
    ->ArgNames({"sorted", "disk"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

// φ alone on the queries the field makes: the bench cloud in the SplatDeformer's (Morton) order, projected
// by the first layer's camera, in the field's blocks of 512 (one thread). Arg: grid cells per pixel
// (1 is RigWarp's default; 2 trades memory for time: docs/performance.md).
void BM_RigDisplacementField(benchmark::State& st) {
  RigWarpOptions o;
  o.cell_px = 1.0 / static_cast<double>(st.range(0));
  const auto w = std::make_shared<RigWarp>(posed_bear_rig(), o);
  const SplatCloud sorted = SplatDeformer(cloud(0)).reorder(cloud(0));
  OrbitParams op;
  op.radius = 3.0;
  const Camera cam = make_orbit_camera({0.0, 0.0}, op);
  const size_t n = kSplats, b = 512;
  std::vector<float> qx(n), qy(n), dx(b), dy(b), j(4 * b);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d q =
        cam.project(sorted.positions.row(static_cast<Eigen::Index>(i)).cast<double>().transpose());
    qx[i] = static_cast<float>(q.x());
    qy[i] = static_cast<float>(q.y());
  }
  for (auto _ : st) {
    for (size_t i = 0; i < n; i += b) {
      w->displacement_batch(qx.data() + i, qy.data() + i, std::min(b, n - i), dx.data(), dy.data(), j.data(),
                            b);
      benchmark::DoNotOptimize(dx.data());
    }
  }
  st.counters["warp_MB"] = static_cast<double>(w->memory_bytes()) / 1e6;
  st.counters["ns_per_point"] = benchmark::Counter(static_cast<double>(st.iterations() * n),
                                                   benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_RigDisplacementField)->ArgName("cells_per_px")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// Building the bear rig's warp (location grid, compact tables with sub-cells, float records): what a
// new or re-meshed layer costs before its first frame (re-posing a warp is set_pose, much cheaper).
void BM_RigWarpBuild(benchmark::State& st) {
  const Rig& rig = posed_bear_rig();
  for (auto _ : st) {
    RigWarp w(rig);
    benchmark::DoNotOptimize(&w);
  }
}
BENCHMARK(BM_RigWarpBuild)->Unit(benchmark::kMillisecond);

void BM_FieldEvaluate(benchmark::State& st) {
  const DeformationField f = make_field(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  const bool jac = st.range(2) != 0;
  const SplatCloud& c = cloud(0);
  std::vector<float> out(3 * kSplats), j(jac ? 9 * kSplats : 0);
  st.counters["active_layers"] = static_cast<double>(f.active_layers(kView).size());
  for (auto _ : st) {
    f.evaluate(c.positions.data(), kSplats, kView, out.data(), jac ? j.data() : nullptr);
    benchmark::DoNotOptimize(out.data());
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations() * kSplats));
}

// The per-frame path: a SplatDeformer prepared once, then μ', Σ' and (optionally) the SH frame rotation.
void BM_SplatDeformer(benchmark::State& st) {
  const DeformationField f = make_field(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  const bool rot = st.range(2) != 0;
  const SplatDeformer d(cloud(0));
  DeformedSplatGeometry g;
  d.update(f, kView, g, rot);  // first frame allocates
  for (auto _ : st) {
    d.update(f, kView, g, rot);
    benchmark::DoNotOptimize(g.cov6.data());
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations() * kSplats));
}

void BM_SplatsFull(benchmark::State& st) {
  const DeformationField f = make_field(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)));
  const int degree = static_cast<int>(st.range(2));
  const SplatCloud& c = cloud(degree);
  SplatCloud out;
  SplatApplyOptions o;
  deform_splats(f, kView, c, out, o);  // first frame allocates
  o.copy_static = false;
  for (auto _ : st) {
    deform_splats(f, kView, c, out, o);
    benchmark::DoNotOptimize(out.positions.data());
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations() * kSplats));
}

// Args: layers, warp kind (0 bump, 1 grid, 2 rig), Jacobians?
BENCHMARK(BM_FieldEvaluate)
    ->ArgNames({"layers", "warp", "jac"})
    ->Args({5, 0, 1})
    ->Args({5, 1, 1})
    ->Args({5, 2, 1})
    ->Args({5, 2, 0})
    ->Args({50, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// Per frame: μ, Σ' and the SH frame rotation (quaternion of the polar rotation of J) for a renderer
// that evaluates the original SH along Rᵀd (the same colours as rotated coefficients).
BENCHMARK(BM_SplatDeformer)
    ->ArgNames({"layers", "warp", "shrot"})
    ->Args({5, 2, 0})
    ->Args({5, 2, 1})
    ->Args({50, 2, 1})
    ->Args({5, 1, 0})
    ->Args({5, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// Full SplatCloud update: μ, log scales + quaternion from Σ' (eigen), SH degree 0 or 3 rotated.
BENCHMARK(BM_SplatsFull)
    ->ArgNames({"layers", "warp", "sh"})
    ->Args({5, 2, 0})
    ->Args({5, 2, 3})
    ->Args({50, 2, 3})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void print_memory_table() {
  const size_t layer_bytes = DeformationField::bytes_per_layer_record();
  const size_t grid_bytes = grid_warp()->memory_bytes();
  const size_t rig_bytes = rig_warp()->memory_bytes();
  const size_t splats = 250'000;
  const size_t vdg_deg0 = splats * (12 + 12 + 16);           // per key view: μ, log scale, quaternion
  const size_t vdg_deg3 = splats * (12 + 12 + 16 + 45 * 4);  // + rotated SH degree 3
  std::printf(
      "Memory per layer (independent of the model): layer record %zu B + its warp "
      "(the bear rig's RigWarp, 400x400 px: %zu B; GridAffineWarp 400x400 px, 2 px cells: %zu B)\n",
      layer_bytes, rig_bytes, grid_bytes);
  std::printf(
      "the bear rig's warp: %zu grid cells (1 px), %ld triangles (rig and skirt), %.2f candidates per cell\n",
      rig_warp()->grid_cells(), static_cast<long>(rig_warp()->all_triangles().rows()),
      rig_warp()->mean_candidates());
  std::printf("%8s %22s %24s %24s\n", "layers", "ours (record+rig) MB", "VDG copies deg0 (250K) MB",
              "VDG copies deg3 (250K) MB");
  for (int n : {1, 5, 10, 20, 50})
    std::printf("%8d %22.2f %24.1f %24.1f\n", n, n * (layer_bytes + rig_bytes) / 1e6, n * vdg_deg0 / 1e6,
                n * vdg_deg3 / 1e6);
}

}  // namespace
}  // namespace anamorph

int main(int argc, char** argv) {
  const char* threads = std::getenv("ANAMORPH_BENCH_THREADS");
  const int nthreads = threads ? std::atoi(threads) : 0;
  std::unique_ptr<tbb::global_control> limit;
  if (nthreads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, nthreads);
  std::printf("threads: %s\n", nthreads > 0 ? threads : "TBB default");
  anamorph::print_memory_table();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
