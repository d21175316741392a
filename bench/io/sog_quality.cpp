// Render quality of SOG round trips: PSNR of renders of a capture after a round trip through our SOG
// writer, through splat-transform's own SOG of the same file, and through our SPZ, each against the
// render of the full-precision capture (CPU reference rasteriser, 8 orbit views at 400×400). Both SOG
// files are decoded by our reader (the tests check that it decodes exactly what splat-transform does).
//   sog_quality CAPTURE.ply [SPLAT_TRANSFORM_CLI.mjs]
// Without the second argument (or without node), only our own round trips are measured.
// splat-transform is given the capture as we read it, written as a standard PLY.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/model/model.h"
#include "anamorph/render/splat_reference.h"

namespace {

using namespace anamorph;
namespace fs = std::filesystem;

double psnr(const Image& a, const Image& b) {
  double se = 0.0;
  size_t count = 0;
  for (size_t p = 0; p < a.data.size(); p += 4)
    for (size_t c = 0; c < 3; ++c) {
      const double d = static_cast<double>(a.data[p + c]) - static_cast<double>(b.data[p + c]);
      se += d * d;
      ++count;
    }
  const double mse = se / static_cast<double>(count);
  return mse == 0.0 ? INFINITY : 10.0 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: sog_quality CAPTURE [SPLAT_TRANSFORM_CLI.mjs]\n");
    return 2;
  }
  try {
    const fs::path in = argv[1];
    const fs::path dir =
        fs::temp_directory_path() / ("anamorph_sog_quality_" + std::to_string(std::random_device{}()));
    fs::create_directories(dir);
    Model model;
    model.splats = read_splats(in);
    FramingOptions framing;
    framing.width = framing.height = 400;
    const OrbitParams orbit = frame_model(model, framing);
    std::vector<Camera> cams;
    for (int v = 0; v < 8; ++v)
      cams.push_back(make_orbit_camera({deg_to_rad(45.0 * v), deg_to_rad(v % 2 ? 30.0 : -10.0)}, orbit));
    std::vector<Image> reference;
    for (const Camera& c : cams) reference.push_back(render_splats_reference(model.splats, c).rgba);

    std::vector<std::pair<std::string, fs::path>> trips;
    write_splats_sog(dir / "ours.sog", model.splats);
    trips.emplace_back("anamorph SOG", dir / "ours.sog");
    if (argc >= 3) {
      // splat-transform gets the cloud as we read it, as a standard PLY: the same splats for both
      // writers (it refuses PLYs with trailing bytes, and reads .spz with y and z flipped against
      // the format's documented axes, which we follow).
      write_splats_ply(dir / "in.ply", model.splats);
      const std::string cmd = std::string("node '") + argv[2] + "' -q -w -g cpu '" +
                              (dir / "in.ply").string() + "' '" + (dir / "theirs.sog").string() + "'";
      if (std::system(cmd.c_str()) == 0)
        trips.emplace_back("splat-transform SOG", dir / "theirs.sog");
      else
        std::fprintf(stderr, "sog_quality: splat-transform failed: %s\n", cmd.c_str());
    }
    write_splats_spz(dir / "ours.spz", model.splats);
    trips.emplace_back("anamorph SPZ v3", dir / "ours.spz");

    std::printf(
        "%s: %zu splats, SH degree %d; PSNR (dB) of 8 views at 400x400 vs the full-precision render\n",
        in.filename().string().c_str(), model.splats.size(), model.splats.sh_degree);
    std::printf("| round trip | mean | min | file bytes |\n|---|---|---|---|\n");
    for (const auto& [name, path] : trips) {
      const SplatCloud c = read_splats(path);
      double sum = 0.0, lo = INFINITY;
      for (size_t v = 0; v < cams.size(); ++v) {
        const double p = psnr(reference[v], render_splats_reference(c, cams[v]).rgba);
        sum += p;
        lo = std::min(lo, p);
      }
      std::printf("| %s | %.2f | %.2f | %ju |\n", name.c_str(), sum / static_cast<double>(cams.size()), lo,
                  static_cast<uintmax_t>(fs::file_size(path)));
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
  } catch (const Error& e) {
    std::fprintf(stderr, "sog_quality: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
