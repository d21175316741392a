// Splat I/O speed: a 1M-splat, SH degree 3 standard PLY (~248 MB) generated once in a temp folder.
//   BM_ReadBytes  std::ifstream read of the whole file into a reused buffer (the floor)
//   BM_ReadBytesFreshBuffer  the same into a newly allocated buffer each time
//   BM_ReadPly    read_splats (target: within 3× of BM_ReadBytes)
//   BM_WritePly   write_splats_ply (atomic)
//   BM_ReadSog    read_splats of a SOG bundle of the same cloud (target: no slower than BM_ReadPly)
//   BM_ReadPlyDc / BM_ReadSogDc  the same two of its SH degree 0 part (positions, scales, rotations,
//                 opacity, DC colour: the smallest PLY beside the same SOG images less the SH)
//   BM_WriteSog   write_splats_sog of the degree-0 cloud (bundle)
// The SOG and PLY reads also report the process's CPU time (all threads).
// Run with e.g. --benchmark_min_time=1 (Google Benchmark ≥ 1.8 also takes "1s").
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <vector>

#include "anamorph/io/splat_io.h"

namespace {

constexpr size_t kSplats = 1'000'000;

struct Fixture {
  std::filesystem::path dir;
  std::filesystem::path file;
  anamorph::SplatCloud cloud;

  Fixture() {
    dir = std::filesystem::temp_directory_path() /
          ("anamorph_bench_splat_io_" + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(dir);
    file = dir / "bench.ply";
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    cloud.resize(kSplats, 3, true);
    for (float* m :
         {cloud.positions.data(), cloud.log_scales.data(), cloud.sh_dc.data(), cloud.normals.data()})
      for (size_t i = 0; i < 3 * kSplats; ++i) m[i] = u(rng);
    for (Eigen::Index i = 0; i < cloud.rotations.size(); ++i) cloud.rotations.data()[i] = u(rng);
    for (Eigen::Index i = 0; i < cloud.sh_rest.size(); ++i) cloud.sh_rest.data()[i] = u(rng);
    for (Eigen::Index i = 0; i < cloud.opacity_logits.size(); ++i) cloud.opacity_logits[i] = u(rng);
    anamorph::write_splats_ply(file, cloud);
    anamorph::SogWriteOptions fast;
    fast.sh_iterations = 1;  // the palette's quality does not change the reading time
    anamorph::write_splats_sog(dir / "bench.sog", cloud, fast);
    dc = cloud;
    dc.resize(kSplats, 0, false);
    dc.positions = cloud.positions;
    dc.log_scales = cloud.log_scales;
    dc.rotations = cloud.rotations;
    dc.opacity_logits = cloud.opacity_logits;
    dc.sh_dc = cloud.sh_dc;
    dc.extras.clear();
    anamorph::write_splats_ply(dir / "bench_dc.ply", dc);
    anamorph::write_splats_sog(dir / "bench_dc.sog", dc);
  }
  anamorph::SplatCloud dc;
  ~Fixture() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_ReadBytes(benchmark::State& state) {
  const auto& f = fixture();
  const auto size = std::filesystem::file_size(f.file);
  std::vector<char> buf(size);
  for (auto _ : state) {
    std::ifstream in(f.file, std::ios::binary);
    in.read(buf.data(), static_cast<std::streamsize>(size));
    benchmark::DoNotOptimize(buf.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * size));
}

// The same with a fresh (uninitialised) buffer each time, as any reader that returns data must pay
// for the page faults of new memory.
void BM_ReadBytesFreshBuffer(benchmark::State& state) {
  const auto& f = fixture();
  const auto size = std::filesystem::file_size(f.file);
  for (auto _ : state) {
    std::unique_ptr<char[]> buf(new char[size]);
    std::ifstream in(f.file, std::ios::binary);
    in.read(buf.get(), static_cast<std::streamsize>(size));
    benchmark::DoNotOptimize(buf.get());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * size));
}

void BM_WritePly(benchmark::State& state) {
  auto& f = fixture();
  const auto out = f.dir / "written.ply";
  for (auto _ : state) anamorph::write_splats_ply(out, f.cloud);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * std::filesystem::file_size(out)));
}

void read_file(benchmark::State& state, const std::filesystem::path& p) {
  for (auto _ : state) {
    anamorph::SplatCloud c = anamorph::read_splats(p);
    benchmark::DoNotOptimize(c.positions.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * std::filesystem::file_size(p)));
}
void BM_ReadPly(benchmark::State& state) { read_file(state, fixture().file); }
void BM_ReadSog(benchmark::State& state) { read_file(state, fixture().dir / "bench.sog"); }
void BM_ReadPlyDc(benchmark::State& state) { read_file(state, fixture().dir / "bench_dc.ply"); }
void BM_ReadSogDc(benchmark::State& state) { read_file(state, fixture().dir / "bench_dc.sog"); }
void BM_WriteSog(benchmark::State& state) {
  auto& f = fixture();
  const auto out = f.dir / "written.sog";
  for (auto _ : state) anamorph::write_splats_sog(out, f.dc);
}

BENCHMARK(BM_ReadBytes)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadBytesFreshBuffer)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadPly)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_WritePly)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadSog)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_ReadPlyDc)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_ReadSogDc)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_WriteSog)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
