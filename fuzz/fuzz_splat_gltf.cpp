// Fuzz target: the glTF splat reader (KHR_gaussian_splatting in a .glb: the GLB container, the JSON,
// accessors, buffer views). An accepted file must also survive write_splats_gltf: reading what we wrote
// gives the same cloud bit for bit, and writing that again gives the same bytes.
#include <cstring>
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

template <typename M>
bool same_bits(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 ||
          std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<size_t>(a.size())) == 0);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const auto path = fuzz::write_temp(data, size, ".glb");
  fuzz::expect_clean("splat_gltf", [&] {
    const SplatCloud cloud = read_splats(path);
    fuzz::check_cloud("splat_gltf", cloud);
    const auto once = fuzz::temp_path(".once.glb"), twice = fuzz::temp_path(".twice.glb");
    write_splats_gltf(once, cloud);
    const SplatCloud again = read_splats(once, nullptr, {.keep_invalid = true});
    if (again.size() != cloud.size() || again.sh_degree != cloud.sh_degree)
      fuzz::fail("splat_gltf", "write + read changes the size or the SH degree");
    if (!same_bits(again.positions, cloud.positions) || !same_bits(again.rotations, cloud.rotations) ||
        !same_bits(again.log_scales, cloud.log_scales) ||
        !same_bits(again.opacity_logits, cloud.opacity_logits) || !same_bits(again.sh_dc, cloud.sh_dc) ||
        !same_bits(again.sh_rest, cloud.sh_rest) || !same_bits(again.normals, cloud.normals))
      fuzz::fail("splat_gltf", "write + read changes a value");
    write_splats_gltf(twice, again);
    if (read_all(once) != read_all(twice))
      fuzz::fail("splat_gltf", "writing what was read does not give the same bytes");
  });
  return 0;
}
