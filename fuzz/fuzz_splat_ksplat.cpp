// Fuzz target: the GaussianSplats3D .ksplat reader (no magic: the file name's extension routes it).
#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = anamorph::fuzz::write_temp(data, size, ".ksplat");
  anamorph::fuzz::expect_clean(
      "splat_ksplat", [&] { anamorph::fuzz::check_cloud("splat_ksplat", anamorph::read_splats(path)); });
  return 0;
}
