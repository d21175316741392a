// DeformationField::evaluate on a project's field and a point set given from outside, for comparing
// the same call made from another language (bench/python/bench_field_evaluate.py runs this and the
// Python module's field.evaluate on the same project and points, interleaved).
//
//   ANAMORPH_BENCH_PROJECT=P.anamorph.json  the project whose field is evaluated
//   ANAMORPH_BENCH_POINTS=points.f32        N × 3 float32, row-major, raw (N = file size / 12)
//   ANAMORPH_BENCH_VIEW=AZ,POLAR            degrees (default 0,10)
//   ANAMORPH_BENCH_THREADS=N                TBB threads (default: TBB's)
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/project/project.h"

namespace anamorph {
namespace {

struct Setup {
  DeformationField field;
  std::vector<float> points;
  OrbitView view;
};

Setup* g_setup = nullptr;

// Points, then the Jacobians too (Args: 0 positions only, 1 with Jacobians).
void BM_ProjectFieldEvaluate(benchmark::State& st) {
  const Setup& s = *g_setup;
  const size_t n = s.points.size() / 3;
  const bool jac = st.range(0) != 0;
  std::vector<float> out(3 * n), j(jac ? 9 * n : 0);
  for (auto _ : st) {
    s.field.evaluate(s.points.data(), n, s.view, out.data(), jac ? j.data() : nullptr);
    benchmark::DoNotOptimize(out.data());
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations() * n));
}
BENCHMARK(BM_ProjectFieldEvaluate)
    ->ArgNames({"jac"})
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace anamorph

int main(int argc, char** argv) {
  const char* project = std::getenv("ANAMORPH_BENCH_PROJECT");
  const char* points = std::getenv("ANAMORPH_BENCH_POINTS");
  if (!project || !points) {
    std::fprintf(stderr, "bench_project_field: set ANAMORPH_BENCH_PROJECT and ANAMORPH_BENCH_POINTS\n");
    return 2;
  }
  const char* threads = std::getenv("ANAMORPH_BENCH_THREADS");
  std::unique_ptr<tbb::global_control> limit;
  if (threads && std::atoi(threads) > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  std::atoi(threads));
  anamorph::Setup setup;
  try {
    setup.field = anamorph::build_field(anamorph::load_project(project));
    std::ifstream in(points, std::ios::binary | std::ios::ate);
    if (!in) throw anamorph::IoError(std::string("cannot open ") + points);
    const auto bytes = static_cast<size_t>(in.tellg());
    setup.points.resize(bytes / sizeof(float) / 3 * 3);
    in.seekg(0);
    in.read(reinterpret_cast<char*>(setup.points.data()),
            static_cast<std::streamsize>(setup.points.size() * sizeof(float)));
    double az = 0, polar = 10;
    if (const char* v = std::getenv("ANAMORPH_BENCH_VIEW")) std::sscanf(v, "%lf,%lf", &az, &polar);
    setup.view = {anamorph::wrap_angle(anamorph::deg_to_rad(az)), anamorph::deg_to_rad(polar)};
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_project_field: %s\n", e.what());
    return 1;
  }
  anamorph::g_setup = &setup;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
