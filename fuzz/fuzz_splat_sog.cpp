// Fuzz target: the PlayCanvas SOG reader, both forms. The first byte picks the form: even, the rest is
// a bundled .sog (a zip); odd, the rest is the files of a SOG folder, each as a 4-byte little-endian
// length and its bytes, in the order of kNames (so that mutations reach meta.json and the WebP
// decoding past the zip's checksums). An accepted cloud must also survive write_splats_sog: the
// re-read cloud has the same size and SH degree, and writing it again gives the same bytes.
#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

#include "anamorph/io/splat_io.h"
#include "fuzz_util.h"

namespace {

constexpr const char* kNames[] = {"meta.json",   "means_l.webp", "means_u.webp",       "quats.webp",
                                  "scales.webp", "sh0.webp",     "shN_centroids.webp", "shN_labels.webp"};

std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  if (size < 1) return 0;
  namespace fs = std::filesystem;
  fs::path input;
  if (data[0] % 2 == 0) {
    input = fuzz::write_temp(data + 1, size - 1, ".sog");
  } else {
    input = fuzz::temp_path(".sogdir");
    std::error_code ec;
    fs::remove_all(input, ec);
    fs::create_directories(input);
    size_t at = 1;
    for (const char* name : kNames) {
      if (at + 4 > size) break;
      uint32_t len = 0;
      std::memcpy(&len, data + at, 4);
      at += 4;
      const size_t take = std::min<size_t>(len, size - at);
      std::ofstream(input / name, std::ios::binary)
          .write(reinterpret_cast<const char*>(data + at), static_cast<std::streamsize>(take));
      at += take;
    }
  }
  fuzz::expect_clean("splat_sog", [&] {
    const SplatCloud cloud = read_splats(input);
    fuzz::check_cloud("splat_sog", cloud);
    const auto once = fuzz::temp_path(".once.sog"), twice = fuzz::temp_path(".twice.sog");
    write_splats_sog(once, cloud);
    const SplatCloud again = read_splats(once);
    if (again.size() != cloud.size() || again.sh_degree != cloud.sh_degree)
      fuzz::fail("splat_sog", "write + read changes the size or the SH degree");
    write_splats_sog(twice, cloud);
    if (read_all(once) != read_all(twice)) fuzz::fail("splat_sog", "two writes of one cloud differ");
  });
  return 0;
}
