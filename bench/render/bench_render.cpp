// Benchmarks of anamorph::render: the radix depth sort against std::sort, and full splat renders of
// random degree-3 clouds (upload separately from draw + read-back) through a headless context; the
// per-frame geometry update of deformed splats against a full upload.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <random>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/depth_sort.h"
#include "anamorph/render/renderer.h"
#include "anamorph/render/splat_projection.h"
#include "random_splats.h"

namespace anamorph {
namespace {

std::vector<float> random_depths(size_t n) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> d(2.f, 5.f);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

void BM_DepthSortRadix(benchmark::State& state) {
  const auto n = static_cast<size_t>(state.range(0));
  const auto depths = random_depths(n);
  std::vector<uint32_t> ids(n);
  DepthSorter sorter;
  for (auto _ : state) {
    std::iota(ids.begin(), ids.end(), 0u);
    sorter.sort(depths, ids);
    benchmark::DoNotOptimize(ids.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}
BENCHMARK(BM_DepthSortRadix)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DepthSortStd(benchmark::State& state) {
  const auto n = static_cast<size_t>(state.range(0));
  const auto depths = random_depths(n);
  std::vector<std::pair<float, uint32_t>> items(n);
  for (auto _ : state) {
    for (size_t i = 0; i < n; ++i) items[i] = {depths[i], static_cast<uint32_t>(i)};
    std::sort(items.begin(), items.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    benchmark::DoNotOptimize(items.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}
BENCHMARK(BM_DepthSortStd)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

// A random cloud in [-1, 1]³: σ log-uniform in [0.002, 0.02], opacity in [0.1, 0.99], degree-3 SH.
Model random_cloud(size_t n) {
  Model m;
  m.splats = test::random_splats(n, 7,
                                 {.half_extent = 1.f,
                                  .sigma_min = 0.002f,
                                  .sigma_max = 0.02f,
                                  .opacity_min = 0.1f,
                                  .opacity_max = 0.99f,
                                  .sh = 0.3f,
                                  .rest_scale = 0.3f});
  return m;
}

struct Gl {
  std::unique_ptr<HeadlessContext> context;
  std::unique_ptr<Renderer> renderer;
  std::string error;
};
Gl& gl() {
  static Gl g = [] {
    Gl x;
    try {
      x.context = std::make_unique<HeadlessContext>();
      x.renderer = std::make_unique<Renderer>();
    } catch (const Error& e) {
      x.error = e.what();
    }
    return x;
  }();
  return g;
}

// Whether GL is there; if not, the benchmark is skipped with the reason.
bool have_gl(benchmark::State& state) {
  if (gl().renderer) return true;
  state.SkipWithError(gl().error.c_str());
  return false;
}

const Model& cloud(size_t n) {
  static std::vector<std::pair<size_t, std::unique_ptr<Model>>> cache;
  for (auto& [k, m] : cache)
    if (k == n) return *m;
  cache.emplace_back(n, std::make_unique<Model>(random_cloud(n)));
  return *cache.back().second;
}

Camera bench_camera() { return make_orbit_camera({0.5, 0.3}, {.radius = 3.5, .width = 800, .height = 800}); }

// The CPU part of an upload: validity checks and covariances (TBB).
void BM_PrepareSplats(benchmark::State& state) {
  const Model& m = cloud(static_cast<size_t>(state.range(0)));
  for (auto _ : state) {
    SplatUploadData d = prepare_splats(m.splats);
    benchmark::DoNotOptimize(d.cov6.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * state.range(0)));
}
BENCHMARK(BM_PrepareSplats)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

// CPU per-frame work of the tiled rasteriser: culling, depth sort, binning into 8×8 tiles.
void BM_CullSortBin(benchmark::State& state) {
  const Model& m = cloud(static_cast<size_t>(state.range(0)));
  const SplatUploadData d = prepare_splats(m.splats);
  const Camera cam = make_orbit_camera({0.5, 0.3}, {.radius = 3.5, .width = 800, .height = 800});
  SplatCullResult cull;
  DepthSorter sorter;
  TileBins bins;
  for (auto _ : state) {
    cull_splats(m.splats.positions, d, cam, 0.f, 1e30f, cull);
    sorter.sort(cull.depths, cull.ids);
    bin_splats(m.splats.positions, d, cam, cull.ids, 8, bins);
    benchmark::DoNotOptimize(bins.entries.data());
  }
  state.counters["entries"] = static_cast<double>(bins.entries.size());
}
BENCHMARK(BM_CullSortBin)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SplatUpload(benchmark::State& state) {
  if (!have_gl(state)) return;
  const Model& m = cloud(static_cast<size_t>(state.range(0)));
  for (auto _ : state) gl().renderer->upload(m);
  state.counters["upload_ms"] = gl().renderer->stats().upload_ms;
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * state.range(0)));
}
BENCHMARK(BM_SplatUpload)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

// A per-frame deformation of cloud(n) in the renderer's form: moved centres, the uploaded
// covariances scaled by 1.1, random unit SH frame rotations.
struct Geometry {
  RowMatrix3f positions;
  std::vector<float> cov6, quats;
};
const Geometry& geometry(size_t n) {
  static std::vector<std::pair<size_t, std::unique_ptr<Geometry>>> cache;
  for (auto& [k, g] : cache)
    if (k == n) return *g;
  const SplatCloud& s = cloud(n).splats;
  auto g = std::make_unique<Geometry>();
  std::mt19937 rng(3);
  std::normal_distribution<float> nd;
  g->positions = s.positions;
  g->positions.array() += 0.01f;
  g->cov6 = prepare_splats(s).cov6;
  for (float& c : g->cov6) c *= 1.1f;
  g->quats.resize(4 * n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector4f q = Eigen::Vector4f(nd(rng), nd(rng), nd(rng), nd(rng)).normalized();
    std::copy_n(q.data(), 4, &g->quats[4 * i]);
  }
  cache.emplace_back(n, std::move(g));
  return *cache.back().second;
}

// The CPU part of a per-frame geometry update (copy, validity, culling extents, bounds).
void BM_UpdateSplatGeometryData(benchmark::State& state) {
  const auto n = static_cast<size_t>(state.range(0));
  const Geometry& g = geometry(n);
  SplatUploadData d = prepare_splats(cloud(n).splats);
  RowMatrix3f positions(static_cast<Eigen::Index>(n), 3);
  Bounds b;
  for (auto _ : state) {
    update_splat_geometry_data(g.positions.data(), g.cov6.data(), g.quats.data(), n, d, positions, b);
    benchmark::DoNotOptimize(d.extent.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * state.range(0)));
}
BENCHMARK(BM_UpdateSplatGeometryData)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Renderer::update_splat_geometry (CPU pass + buffer transfers, with SH frame rotations): the
// per-frame alternative to BM_SplatUpload of a rewritten cloud.
void BM_SplatGeometryUpdate(benchmark::State& state) {
  if (!have_gl(state)) return;
  const auto n = static_cast<size_t>(state.range(0));
  Renderer& r = *gl().renderer;
  r.upload(cloud(n));
  const Geometry& g = geometry(n);
  for (auto _ : state) {
    r.update_splat_geometry(g.positions.data(), g.cov6.data(), g.quats.data(), n);
  }
  state.counters["update_ms"] = r.stats().geometry_update_ms;
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * state.range(0)));
}
BENCHMARK(BM_SplatGeometryUpdate)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SplatDrawReadback(benchmark::State& state) {
  if (!have_gl(state)) return;
  Renderer& r = *gl().renderer;
  r.upload(cloud(static_cast<size_t>(state.range(0))));
  const Camera cam = bench_camera();
  r.set_profiling(true);
  r.set_default_splat_rasterizer(state.range(1) ? SplatRasterizer::kTiles : SplatRasterizer::kQuads);
  double sort = 0, draw = 0, read = 0, project = 0;
  for (auto _ : state) {
    r.draw(cam);
    RenderResult res = r.read_back();
    benchmark::DoNotOptimize(res.rgba.data.data());
    sort += r.stats().sort_ms;
    draw += r.stats().draw_ms;
    read += r.stats().readback_ms;
    project += r.stats().splat_project_ms;
  }
  const double it = static_cast<double>(state.iterations());
  state.counters["sort_ms"] = sort / it;
  state.counters["draw_ms"] = draw / it;
  state.counters["readback_ms"] = read / it;
  state.counters["project_ms"] = project / it;
  state.counters["drawn"] = static_cast<double>(r.stats().splats_drawn);
  state.counters["tile_entries"] = static_cast<double>(r.stats().tile_entries);
  state.SetLabel(state.range(1) ? "tiles" : "quads");
}
// The projection pass with and without SH frame rotations (after update_splat_geometry), tiles.
void BM_SplatProjectShRotation(benchmark::State& state) {
  if (!have_gl(state)) return;
  const auto n = static_cast<size_t>(state.range(0));
  Renderer& r = *gl().renderer;
  r.upload(cloud(n));
  const Geometry& g = geometry(n);
  r.update_splat_geometry(g.positions.data(), g.cov6.data(), state.range(1) ? g.quats.data() : nullptr, n);
  r.set_profiling(true);
  r.set_default_splat_rasterizer(SplatRasterizer::kTiles);
  const Camera cam = bench_camera();
  double project = 0;
  for (auto _ : state) {
    r.draw(cam);
    project += r.stats().splat_project_ms;
  }
  state.counters["project_ms"] = project / static_cast<double>(state.iterations());
  state.SetLabel(state.range(1) ? "with SH rotation" : "without");
}
BENCHMARK(BM_SplatProjectShRotation)
    ->Args({1000000, 0})
    ->Args({1000000, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Args: splat count, rasteriser (0 quads, 1 tiles).
BENCHMARK(BM_SplatDrawReadback)
    ->Args({100000, 0})
    ->Args({100000, 1})
    ->Args({1000000, 0})
    ->Args({1000000, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace anamorph

BENCHMARK_MAIN();
