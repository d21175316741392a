// Fuzz target: the Inria 3DGS PLY reader (binary little/big endian and ASCII all go through it; the
// seed corpus holds all three). An accepted file must also survive a write and a re-read unchanged
// in size, SH degree and positions (the writer's standard layout).
#include <cstring>

#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const auto path = fuzz::write_temp(data, size, ".ply");
  fuzz::expect_clean("splat_ply", [&] {
    const SplatCloud cloud = read_splats(path);
    fuzz::check_cloud("splat_ply", cloud);
    if (cloud.empty()) return;
    const auto again_path = fuzz::temp_path(".again.ply");
    write_splats_ply(again_path, cloud);
    const SplatCloud again = read_splats(again_path);
    if (again.size() != cloud.size() || again.sh_degree != cloud.sh_degree ||
        std::memcmp(again.positions.data(), cloud.positions.data(), sizeof(float) * 3 * cloud.size()) != 0)
      fuzz::fail("splat_ply", "write + read does not give back the cloud");
  });
  return 0;
}
