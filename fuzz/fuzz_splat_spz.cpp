// Fuzz target: the Niantic .spz reader (gzip for versions ≤ 3, NGSP + ZSTD streams for version 4).
// An accepted file must also survive write_splats_spz in versions 3 and 4: the re-read cloud has the
// same size and SH degree and its positions within the writer's fixed-point step, and writing it
// again gives the same bytes.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

namespace {
std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const auto path = fuzz::write_temp(data, size, ".spz");
  fuzz::expect_clean("splat_spz", [&] {
    const SplatCloud cloud = read_splats(path);
    fuzz::check_cloud("splat_spz", cloud);
    // 12 fractional bits, fewer where a coordinate reaches ±2048: half a step of either.
    const float max_abs = cloud.empty() ? 0.f : cloud.positions.cwiseAbs().maxCoeff();
    const float step = std::max(1.f / 4096.f, max_abs / 4194304.f);
    for (int version : {3, 4}) {
      const auto once = fuzz::temp_path(".once.spz"), twice = fuzz::temp_path(".twice.spz");
      write_splats_spz(once, cloud, {.version = version});
      const SplatCloud again = read_splats(once);
      if (again.size() != cloud.size() || again.sh_degree != cloud.sh_degree)
        fuzz::fail("splat_spz", "write + read changes the size or the SH degree");
      if (!cloud.empty() && (again.positions - cloud.positions).cwiseAbs().maxCoeff() > 0.5f * step * 1.001f)
        fuzz::fail("splat_spz", "write + read moves a position by more than half a step");
      write_splats_spz(twice, again, {.version = version});
      if (read_all(once) != read_all(twice))
        fuzz::fail("splat_spz", "writing what was read does not give the same bytes");
    }
  });
  return 0;
}
