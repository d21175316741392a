// Fuzz target: the PlayCanvas / SuperSplat compressed.ply reader (chunk + packed vertex elements).
#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = anamorph::fuzz::write_temp(data, size, ".compressed.ply");
  anamorph::fuzz::expect_clean(
      "compressed_ply", [&] { anamorph::fuzz::check_cloud("compressed_ply", anamorph::read_splats(path)); });
  return 0;
}
