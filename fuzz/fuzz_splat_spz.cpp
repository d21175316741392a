// Fuzz target: the Niantic .spz reader (gzip for versions ≤ 3, NGSP + ZSTD streams for version 4).
#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = anamorph::fuzz::write_temp(data, size, ".spz");
  anamorph::fuzz::expect_clean(
      "splat_spz", [&] { anamorph::fuzz::check_cloud("splat_spz", anamorph::read_splats(path)); });
  return 0;
}
