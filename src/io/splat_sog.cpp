// PlayCanvas SOG, version 2 ("spatially ordered Gaussians"), read and written as splat-transform
// (@playcanvas/splat-transform) does: meta.json describes lossless WebP images that hold one pixel per
// splat (row-major, the same index in every image):
//   means_l / means_u  low / high byte of a 16-bit value per axis (RGB): sign(x)·ln(|x|+1), mapped
//                      linearly from meta.means.mins..maxs to 0..65535;
//   quats              smallest three of the unit quaternion (w, x, y, z), with the largest component
//                      made positive: the other three in their order, v ↦ (v·√2·½ + ½)·255 in RGB,
//                      and 252 + the largest component's index in alpha;
//   scales             RGB: indices into meta.scales.codebook (256 log scales);
//   sh0                RGB: indices into meta.sh0.codebook (256 DC coefficients); alpha: opacity·255;
//   shN_labels         (SH degree ≥ 1) RG: 16-bit index into the palette shN_centroids, which holds
//                      palette entry i at row i / 64, columns (i mod 64)·c … + c − 1 (c coefficients per
//                      channel), RGB: indices into meta.shN.codebook.
// The values are in the PLY frame: splat-transform reads and writes SOG without any change of axes
// (its Transform.PLY on both sides), so a cloud goes in and out in our PLY convention unchanged. The
// bundled form (.sog) is a zip of the same files, meta.json at its root.
//
// Where we differ from splat-transform's writer (its reader decodes both alike): values are rounded to
// the nearest code rather than truncated; the 1-D codebooks are k-means (Lloyd on the sorted values)
// rather than its histogram dynamic programme; the SH palette is a k-means tree (see sh_palette) rather
// than one flat k-means; the WebP images keep the RGB under a zero alpha (libwebp's `exact`).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <unistd.h>
#include <webp/decode.h>
#include <webp/encode.h>
#include <zip.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "../core/huge_pages.h"
#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "splat_internal.h"
#include "splat_sog_internal.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

using sog_detail::kCodebookSize;
using sog_detail::kMaxSide;
using sog_detail::kMeta;
using sog_detail::kPaletteRow;
using sog_detail::kSqrt2;
using sog_detail::sh_coeffs;
constexpr uint64_t kMaxEntryBytes = uint64_t{1} << 30;  // per file read from a folder or a zip

// ---------------------------------------------------------------------------------------------------
// Reading

struct Image {
  int width = 0, height = 0;
  detail::ByteBuffer rgba;  // not zero-filled: pages the decoder never reaches cost nothing
  size_t pixels() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
};

// What the reader needs of the files: meta.json's bytes and a loader of the other files by name.
using Loader = std::function<detail::ByteBuffer(const std::string& name)>;

class SogReader {
 public:
  SogReader(std::string where, Loader load) : where_(std::move(where)), load_(std::move(load)) {}

  [[noreturn]] void fail(const std::string& item, const std::string& what) const {
    throw FormatError(where_ + ": " + item + ": " + what);
  }

  SplatCloud read() {
    const detail::ByteBuffer meta_bytes = load_(kMeta);
    const nlohmann::json meta = nlohmann::json::parse(
        meta_bytes.data(), meta_bytes.data() + meta_bytes.size(), nullptr, /*allow_exceptions=*/false);
    if (meta.is_discarded()) fail(kMeta, "not valid JSON");
    if (!meta.is_object()) fail(kMeta, "not a JSON object");
    if (!meta.contains("version"))
      fail(kMeta, "no 'version' (SOG version 1, which is not supported; version 2 is)");
    const auto& version = meta["version"];
    if (!version.is_number_integer() || version.get<int64_t>() != 2)
      fail(kMeta, "SOG version " + version.dump() + " is not supported (version 2 is)");
    const uint64_t count = get_uint(meta, "count", kMeta, uint64_t{kMaxSide} * kMaxSide);

    const auto& means = member(meta, "means", kMeta);
    const std::array<double, 3> mins = get_vec3(means, "mins"), maxs = get_vec3(means, "maxs");
    const std::vector<std::string> mean_files = get_files(means, "means", 2);
    const auto& scales = member(meta, "scales", kMeta);
    const std::vector<float> scale_book = get_codebook(scales, "scales");
    const std::vector<std::string> scale_files = get_files(scales, "scales", 1);
    const std::vector<std::string> quat_files = get_files(member(meta, "quats", kMeta), "quats", 1);
    const auto& sh0 = member(meta, "sh0", kMeta);
    const std::vector<float> color_book = get_codebook(sh0, "sh0");
    const std::vector<std::string> sh0_files = get_files(sh0, "sh0", 1);
    int bands = 0;
    uint64_t palette = 0;
    std::vector<float> sh_book;
    std::vector<std::string> sh_files;
    if (meta.contains("shN")) {
      const auto& shn = member(meta, "shN", kMeta);
      bands = static_cast<int>(get_uint(shn, "bands", "meta.json shN", 3));
      if (bands > 0) {
        palette = get_uint(shn, "count", "meta.json shN", 65536);
        sh_book = get_codebook(shn, "shN");
        sh_files = get_files(shn, "shN", 2);
      }
    }

    // The images: per splat (means ×2, quats, scales, sh0 [, shN_labels]) and the palette.
    std::vector<std::string> names = {mean_files[0], mean_files[1], quat_files[0], scale_files[0],
                                      sh0_files[0]};
    if (bands > 0) names.insert(names.end(), {sh_files[1], sh_files[0]});
    const size_t per_splat = bands > 0 ? 6 : 5;
    const int coeffs = sh_coeffs(bands);
    // One task per image: read it (one at a time: loaders are not thread-safe), check its size, and
    // decode it, so that one image is read while others decode. libwebp decodes an image on one
    // thread. The first image in order that fails gives the error, whichever task finished first.
    std::vector<Image> images(names.size());
    std::vector<std::exception_ptr> errors(names.size());
    std::mutex loading;
    tbb::parallel_for(size_t{0}, names.size(), [&](size_t i) {
      try {
        detail::ByteBuffer bytes;
        {
          const std::lock_guard<std::mutex> lock(loading);
          bytes = load_(names[i]);
        }
        images[i] = webp_size(names[i], bytes);
        if (i < per_splat)
          check_splat_image(names[i], images[i], count);
        else
          check_palette_image(names[i], images[i], coeffs, palette);
        decode_webp(names[i], bytes, images[i]);  // into a buffer of the size the header gave
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);

    SplatCloud cloud;
    cloud.resize(count, bands);
    const auto n = static_cast<size_t>(count);
    const uint8_t* lo = images[0].rgba.data();
    const uint8_t* hi = images[1].rgba.data();
    const uint8_t* q = images[2].rgba.data();
    const uint8_t* s = images[3].rgba.data();
    const uint8_t* c0 = images[4].rgba.data();
    const uint8_t* lab = bands > 0 ? images[5].rgba.data() : nullptr;
    const uint8_t* cen = bands > 0 ? images[6].rgba.data() : nullptr;
    const int cen_width = bands > 0 ? images[6].width : 0;
    std::atomic<size_t> bad_quat{n}, bad_scale{n}, bad_color{n}, bad_label{n}, bad_sh{n};
    auto note = [](std::atomic<size_t>& first, size_t i) {
      size_t cur = first.load();
      while (i < cur && !first.compare_exchange_weak(cur, i)) {
      }
    };
    // A coordinate depends on its 16-bit code only: for large clouds, tables of all 65536 per axis
    // (the same function, so the same floats) save an exp() per value; opacity likewise per byte.
    auto coordinate = [&](int a, int v) {
      const double l = mins[static_cast<size_t>(a)] +
                       (maxs[static_cast<size_t>(a)] - mins[static_cast<size_t>(a)]) * (v / 65535.0);
      const double m = std::exp(std::abs(l)) - 1.0;
      return static_cast<float>(l < 0 ? -m : m);
    };
    const bool tables = n >= 65536;
    std::vector<float> coord_table(tables ? 3 * 65536 : 0);
    if (tables)
      tbb::parallel_for(0, 3 * 65536, [&](int k) {
        coord_table[static_cast<size_t>(k)] = coordinate(k >> 16, k & 0xffff);
      });
    // The palette decoded once (entries × 3·coeffs floats, in sh_rest's coefficient-major order), so
    // that each splat's SH is one copy; an entry that indexes past the codebook is marked, and fails
    // only where a splat uses it.
    const size_t dims = 3 * static_cast<size_t>(coeffs);
    detail::ByteBuffer palette_bytes(bands > 0 ? static_cast<size_t>(palette) * dims * sizeof(float) : 0);
    auto* palette_values = reinterpret_cast<float*>(palette_bytes.data());
    std::vector<uint8_t> palette_bad(bands > 0 ? static_cast<size_t>(palette) : 0, 0);
    if (bands > 0)
      tbb::parallel_for(tbb::blocked_range<size_t>(0, static_cast<size_t>(palette), 1024),
                        [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t entry = r.begin(); entry != r.end(); ++entry) {
                            const size_t row = entry / kPaletteRow;
                            const size_t col = (entry % kPaletteRow) * static_cast<size_t>(coeffs);
                            float* out = palette_values + entry * dims;
                            for (int j = 0; j < coeffs; ++j) {
                              const uint8_t* p = cen + 4 * (row * static_cast<size_t>(cen_width) + col +
                                                            static_cast<size_t>(j));
                              for (int ch = 0; ch < 3; ++ch) {
                                const bool bad = p[ch] >= sh_book.size();
                                palette_bad[entry] |= static_cast<uint8_t>(bad);
                                out[3 * j + ch] = bad ? 0.f : sh_book[p[ch]];
                              }
                            }
                          }
                        });
    std::array<float, 256> logits{};
    for (int k = 0; k < 256; ++k)
      logits[static_cast<size_t>(k)] = splat_detail::clamped_logit(static_cast<float>(k) / 255.f);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) {
        const size_t o = 4 * i;
        const auto e = static_cast<Eigen::Index>(i);
        for (int a = 0; a < 3; ++a) {
          const int v = lo[o + a] | hi[o + a] << 8;
          cloud.positions(e, a) = tables ? coord_table[static_cast<size_t>(a << 16 | v)] : coordinate(a, v);
        }
        const int tag = q[o + 3];
        if (tag < 252) {
          note(bad_quat, i);
          continue;
        }
        const int largest = tag - 252;
        float quat[4];
        float sum = 0.f;
        for (int k = 0, j = 0; k < 4; ++k) {
          if (k == largest) continue;
          quat[k] = (static_cast<float>(q[o + j]) / 255.f * 2.f - 1.f) / kSqrt2;
          sum += quat[k] * quat[k];
          ++j;
        }
        quat[largest] = std::sqrt(std::max(0.f, 1.f - sum));
        for (int k = 0; k < 4; ++k) cloud.rotations(e, k) = quat[k];
        for (int a = 0; a < 3; ++a) {
          if (s[o + a] >= scale_book.size() || c0[o + a] >= color_book.size()) {
            note(s[o + a] >= scale_book.size() ? bad_scale : bad_color, i);
            continue;
          }
          cloud.log_scales(e, a) = scale_book[s[o + a]];
          cloud.sh_dc(e, a) = color_book[c0[o + a]];
        }
        cloud.opacity_logits(e) = logits[c0[o + 3]];
        if (bands == 0) continue;
        const size_t label = lab[o] | static_cast<size_t>(lab[o + 1]) << 8;
        if (label >= palette) {
          note(bad_label, i);
          continue;
        }
        if (palette_bad[label] != 0) {
          note(bad_sh, i);
          continue;
        }
        std::memcpy(cloud.sh_rest.data() + i * dims, palette_values + label * dims, dims * sizeof(float));
      }
    });
    if (bad_quat < n)
      fail(names[2], "splat " + std::to_string(bad_quat.load()) + " has alpha " +
                         std::to_string(q[4 * bad_quat + 3]) +
                         ", not 252..255 (the largest component's index)");
    if (bad_scale < n)
      fail(names[3], "splat " + std::to_string(bad_scale.load()) + " indexes past the " +
                         std::to_string(scale_book.size()) + "-entry scales codebook");
    if (bad_color < n)
      fail(names[4], "splat " + std::to_string(bad_color.load()) + " indexes past the " +
                         std::to_string(color_book.size()) + "-entry sh0 codebook");
    if (bad_label < n)
      fail(names[5], "splat " + std::to_string(bad_label.load()) + " indexes past the " +
                         std::to_string(palette) + "-entry SH palette");
    if (bad_sh < n)
      fail(names[6], "the palette entry of splat " + std::to_string(bad_sh.load()) + " indexes past the " +
                         std::to_string(sh_book.size()) + "-entry shN codebook");
    return cloud;
  }

 private:
  // splat-transform's layout: width = ⌈√n / 4⌉·4, height = ⌈n / width / 4⌉·4; other layouts are
  // accepted, but an image must hold every splat and not be absurdly larger (a hostile file would
  // make the reader allocate for it).
  void check_splat_image(const std::string& name, const Image& im, uint64_t count) const {
    const uint64_t most = 2 * count + 65536;
    if (im.pixels() < count)
      fail(name, "image " + size_text(im) + " holds " + std::to_string(im.pixels()) +
                     " pixels, fewer than the " + std::to_string(count) + " splats of meta.json's count");
    if (im.pixels() > most)
      fail(name, "image " + size_text(im) + " is far larger than meta.json's count " + std::to_string(count) +
                     " needs");
  }

  void check_palette_image(const std::string& name, const Image& im, int coeffs, uint64_t palette) const {
    if (im.width != kPaletteRow * coeffs)
      fail(name, "image width " + std::to_string(im.width) + " is not " +
                     std::to_string(kPaletteRow * coeffs) + " (64 palette entries of " +
                     std::to_string(coeffs) + " coefficients per row)");
    if (static_cast<uint64_t>(im.height) * kPaletteRow < palette)
      fail(name, "image " + size_text(im) + " holds fewer than meta.json's " + std::to_string(palette) +
                     " palette entries");
  }

  static std::string size_text(const Image& im) {
    return std::to_string(im.width) + "x" + std::to_string(im.height);
  }

  const nlohmann::json& member(const nlohmann::json& obj, const char* key, const std::string& item) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail(item, std::string("no '") + key + "'");
    if (!it->is_object()) fail(item, std::string("'") + key + "' is not an object");
    return *it;
  }

  uint64_t get_uint(const nlohmann::json& obj, const char* key, const std::string& item,
                    uint64_t most) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail(item, std::string("no '") + key + "'");
    if (!it->is_number_integer() ||
        (it->is_number_integer() && !it->is_number_unsigned() && it->get<int64_t>() < 0))
      fail(item, std::string("'") + key + "' is not a non-negative integer");
    const auto v = it->get<uint64_t>();
    if (v > most)
      fail(item, std::string("'") + key + "' " + std::to_string(v) + " is more than " + std::to_string(most));
    return v;
  }

  std::array<double, 3> get_vec3(const nlohmann::json& means, const char* key) const {
    const std::string item = std::string("meta.json means.") + key;
    const auto it = means.find(key);
    if (it == means.end() || !it->is_array() || it->size() != 3) fail(item, "not an array of 3 numbers");
    std::array<double, 3> v{};
    for (size_t a = 0; a < 3; ++a) {
      if (!(*it)[a].is_number()) fail(item, "not an array of 3 numbers");
      v[a] = (*it)[a].get<double>();
      // ln(|x| + 1) of any float is below 89; beyond that exp() overflows.
      if (!std::isfinite(v[a]) || std::abs(v[a]) > 89.0)
        fail(item, "value " + (*it)[a].dump() + " is out of range");
    }
    return v;
  }

  std::vector<float> get_codebook(const nlohmann::json& obj, const std::string& what) const {
    const std::string item = "meta.json " + what + ".codebook";
    const auto it = obj.find("codebook");
    if (it == obj.end() || !it->is_array() || it->empty() || it->size() > kCodebookSize)
      fail(item, "not an array of 1 to 256 numbers");
    std::vector<float> book;
    for (const auto& v : *it) {
      if (!v.is_number()) fail(item, "holds " + v.dump() + ", not a number");
      const auto f = static_cast<float>(v.get<double>());
      if (!std::isfinite(f)) fail(item, "holds " + v.dump() + ", not a finite float");
      book.push_back(f);
    }
    return book;
  }

  std::vector<std::string> get_files(const nlohmann::json& obj, const std::string& what, size_t count) const {
    const std::string item = "meta.json " + what + ".files";
    const auto it = obj.find("files");
    if (it == obj.end() || !it->is_array() || it->size() < count)
      fail(item, "not an array of " + std::to_string(count) + " file names");
    std::vector<std::string> files;
    for (size_t i = 0; i < count; ++i) {
      if (!(*it)[i].is_string()) fail(item, "not an array of " + std::to_string(count) + " file names");
      const auto name = (*it)[i].get<std::string>();
      // Names beside meta.json only: no folders, so a file cannot point outside its own.
      if (name.empty() || name.size() > 255 || name == "." || name == ".." ||
          name.find_first_of(std::string("/\\\0", 3)) != std::string::npos)
        fail(item, "'" + name + "' is not a plain file name");
      files.push_back(name);
    }
    return files;
  }

  // The size a WebP header gives (no pixels yet).
  Image webp_size(const std::string& name, const detail::ByteBuffer& bytes) const {
    Image im;
    if (!WebPGetInfo(bytes.data(), bytes.size(), &im.width, &im.height)) fail(name, "not a WebP image");
    if (im.width <= 0 || im.height <= 0 || im.width > kMaxSide || im.height > kMaxSide)
      fail(name, "WebP image " + size_text(im) + " has a bad size");
    return im;
  }

  void decode_webp(const std::string& name, const detail::ByteBuffer& bytes, Image& im) const {
    const size_t size = im.pixels() * 4;
    im.rgba = detail::ByteBuffer(size);
    if (!WebPDecodeRGBAInto(bytes.data(), bytes.size(), im.rgba.data(), size, im.width * 4))
      fail(name, "malformed WebP image (decoding failed)");
  }

  std::string where_;
  Loader load_;
};

detail::ByteBuffer read_small_file(const fs::path& p, const std::string& where, const std::string& name) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    throw FormatError(where + ": " + name + ": missing (no such file beside meta.json)");
  const auto size = fs::file_size(p, ec);
  if (ec) throw IoError(where + ": " + name + ": cannot read (" + ec.message() + ")");
  if (size > kMaxEntryBytes) throw FormatError(where + ": " + name + ": larger than 1 GiB");
  std::ifstream in(p, std::ios::binary);
  detail::ByteBuffer s(static_cast<size_t>(size));
  if (!in || !in.read(reinterpret_cast<char*>(s.data()), static_cast<std::streamsize>(size)))
    throw IoError(where + ": " + name + ": cannot read");
  return s;
}

// A zip in memory, read through libzip.
class ZipArchive {
 public:
  ZipArchive(const std::string& where, const uint8_t* data, size_t size) : where_(where) {
    zip_error_t err;
    zip_error_init(&err);
    zip_source_t* src = zip_source_buffer_create(data, size, 0, &err);
    if (src) za_ = zip_open_from_source(src, ZIP_RDONLY, &err);
    if (!za_) {
      if (src) zip_source_free(src);
      const std::string why = zip_error_strerror(&err);
      zip_error_fini(&err);
      throw FormatError(where_ + ": not a readable zip archive (" + why + ")");
    }
    zip_error_fini(&err);
  }
  ~ZipArchive() {
    if (za_) zip_discard(za_);
  }
  ZipArchive(const ZipArchive&) = delete;
  ZipArchive& operator=(const ZipArchive&) = delete;

  detail::ByteBuffer load(const std::string& name) const {
    const zip_int64_t idx = zip_name_locate(za_, name.c_str(), 0);
    if (idx < 0) throw FormatError(where_ + ": " + name + ": missing from the archive");
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(za_, static_cast<zip_uint64_t>(idx), 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE))
      throw FormatError(where_ + ": " + name + ": unreadable archive entry");
    if (st.size > kMaxEntryBytes) throw FormatError(where_ + ": " + name + ": larger than 1 GiB");
    zip_file_t* f = zip_fopen_index(za_, static_cast<zip_uint64_t>(idx), 0);
    if (!f)
      throw FormatError(where_ + ": " + name + ": cannot open the archive entry (" + zip_strerror(za_) + ")");
    detail::ByteBuffer s(static_cast<size_t>(st.size));
    zip_uint64_t got = 0;
    while (got < st.size) {
      const zip_int64_t r = zip_fread(f, s.data() + got, st.size - got);
      if (r <= 0) break;
      got += static_cast<zip_uint64_t>(r);
    }
    char extra = 0;
    const bool over = got == st.size && zip_fread(f, &extra, 1) > 0;
    const std::string why = zip_file_strerror(f);
    const int closed = zip_fclose(f);
    if (got != st.size || over || closed != 0)
      throw FormatError(where_ + ": " + name + ": damaged archive entry (" + why + ")");
    return s;
  }

 private:
  std::string where_;
  zip_t* za_ = nullptr;
};

}  // namespace

bool is_sog_folder_path(const fs::path& path) {
  std::error_code ec;
  if (path.filename() == kMeta) return true;
  return fs::is_directory(path, ec) && fs::is_regular_file(path / kMeta, ec);
}

namespace splat_detail {

SplatCloud read_sog_bundle(const fs::path& path, const FileBytes& bytes, SplatReadInfo* /*info*/) {
  const std::string where = "SOG file '" + path.string() + "'";
  const ZipArchive zip(where, bytes.data.data(), bytes.size);
  SogReader reader(where, [&](const std::string& name) { return zip.load(name); });
  return reader.read();
}

SplatCloud read_sog_folder(const fs::path& path, SplatReadInfo* /*info*/) {
  const fs::path meta = path.filename() == kMeta ? path : path / kMeta;
  const fs::path dir = meta.parent_path();
  const std::string where = "SOG folder '" + (dir.empty() ? fs::path(".") : dir).string() + "'";
  std::error_code ec;
  if (!fs::is_regular_file(meta, ec)) throw IoError("cannot load '" + meta.string() + "': no such file");
  SogReader reader(where, [&](const std::string& name) { return read_small_file(dir / name, where, name); });
  return reader.read();
}

}  // namespace splat_detail

}  // namespace anamorph
