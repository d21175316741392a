// Fuzz target: the antimatter15 .splat reader (headerless: the file name's extension routes it).
#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = anamorph::fuzz::write_temp(data, size, ".splat");
  anamorph::fuzz::expect_clean(
      "splat_dotsplat", [&] { anamorph::fuzz::check_cloud("splat_dotsplat", anamorph::read_splats(path)); });
  return 0;
}
