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
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/model/splat_validity.h"
#include "splat_internal.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxSide = 16383;                         // WebP's limit on either side
constexpr uint64_t kMaxEntryBytes = uint64_t{1} << 30;  // per file read from a folder or a zip
constexpr int kCodebookSize = 256;
constexpr int kPaletteRow = 64;  // palette entries per row of shN_centroids
constexpr float kSqrt2 = 1.41421356237309504880f;
constexpr const char* kMeta = "meta.json";

// SH coefficients per channel beyond DC for a band count (0..3).
constexpr int sh_coeffs(int bands) { return (bands + 1) * (bands + 1) - 1; }

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// ---------------------------------------------------------------------------------------------------
// Reading

struct Image {
  int width = 0, height = 0;
  std::unique_ptr<uint8_t[]> rgba;  // not zero-filled: pages the decoder never reaches cost nothing
  size_t pixels() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
};

// What the reader needs of the files: meta.json's bytes and a loader of the other files by name.
using Loader = std::function<std::string(const std::string& name)>;

class SogReader {
 public:
  SogReader(std::string where, Loader load) : where_(std::move(where)), load_(std::move(load)) {}

  [[noreturn]] void fail(const std::string& item, const std::string& what) const {
    throw FormatError(where_ + ": " + item + ": " + what);
  }

  SplatCloud read() {
    const std::string meta_bytes = load_(kMeta);
    const nlohmann::json meta = nlohmann::json::parse(meta_bytes, nullptr, /*allow_exceptions=*/false);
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
    std::vector<std::string> bytes(names.size());
    for (size_t i = 0; i < names.size(); ++i) bytes[i] = load_(names[i]);  // loaders are not thread-safe
    std::vector<Image> images(names.size());
    for (size_t i = 0; i < names.size(); ++i) images[i] = webp_size(names[i], bytes[i]);
    const size_t per_splat = bands > 0 ? 6 : 5;
    // splat-transform's layout: width = ⌈√n / 4⌉·4, height = ⌈n / width / 4⌉·4; other layouts are
    // accepted, but an image must hold every splat and not be absurdly larger (a hostile file would
    // make the reader allocate for it).
    const uint64_t most = 2 * count + 65536;
    for (size_t i = 0; i < per_splat; ++i) {
      if (images[i].pixels() < count)
        fail(names[i], "image " + size_text(images[i]) + " holds " + std::to_string(images[i].pixels()) +
                           " pixels, fewer than the " + std::to_string(count) +
                           " splats of meta.json's count");
      if (images[i].pixels() > most)
        fail(names[i], "image " + size_text(images[i]) + " is far larger than meta.json's count " +
                           std::to_string(count) + " needs");
    }
    const int coeffs = sh_coeffs(bands);
    if (bands > 0) {
      const Image& c = images[6];
      if (c.width != kPaletteRow * coeffs)
        fail(names[6], "image width " + std::to_string(c.width) + " is not " +
                           std::to_string(kPaletteRow * coeffs) + " (64 palette entries of " +
                           std::to_string(coeffs) + " coefficients per row)");
      if (static_cast<uint64_t>(c.height) * kPaletteRow < palette)
        fail(names[6], "image " + size_text(c) + " holds fewer than meta.json's " + std::to_string(palette) +
                           " palette entries");
    }
    // Sizes checked: decode (into buffers of the sizes the headers gave).
    tbb::parallel_for(size_t{0}, names.size(), [&](size_t i) { decode_webp(names[i], bytes[i], images[i]); });
    bytes.clear();

    SplatCloud cloud;
    cloud.resize(count, bands);
    const auto n = static_cast<size_t>(count);
    const uint8_t* lo = images[0].rgba.get();
    const uint8_t* hi = images[1].rgba.get();
    const uint8_t* q = images[2].rgba.get();
    const uint8_t* s = images[3].rgba.get();
    const uint8_t* c0 = images[4].rgba.get();
    const uint8_t* lab = bands > 0 ? images[5].rgba.get() : nullptr;
    const uint8_t* cen = bands > 0 ? images[6].rgba.get() : nullptr;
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
        const size_t row = label / kPaletteRow, col = (label % kPaletteRow) * static_cast<size_t>(coeffs);
        for (int j = 0; j < coeffs; ++j) {
          const uint8_t* p = cen + 4 * (row * static_cast<size_t>(cen_width) + col + static_cast<size_t>(j));
          for (int ch = 0; ch < 3; ++ch) {
            if (p[ch] >= sh_book.size()) {
              note(bad_sh, i);
              continue;
            }
            cloud.sh_rest(e, 3 * j + ch) = sh_book[p[ch]];
          }
        }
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
  Image webp_size(const std::string& name, const std::string& bytes) const {
    Image im;
    if (!WebPGetInfo(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), &im.width, &im.height))
      fail(name, "not a WebP image");
    if (im.width <= 0 || im.height <= 0 || im.width > kMaxSide || im.height > kMaxSide)
      fail(name, "WebP image " + size_text(im) + " has a bad size");
    return im;
  }

  void decode_webp(const std::string& name, const std::string& bytes, Image& im) const {
    const size_t size = im.pixels() * 4;
    im.rgba.reset(new uint8_t[size]);
    if (!WebPDecodeRGBAInto(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), im.rgba.get(), size,
                            im.width * 4))
      fail(name, "malformed WebP image (decoding failed)");
  }

  std::string where_;
  Loader load_;
};

std::string read_small_file(const fs::path& p, const std::string& where, const std::string& name) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    throw FormatError(where + ": " + name + ": missing (no such file beside meta.json)");
  const auto size = fs::file_size(p, ec);
  if (ec) throw IoError(where + ": " + name + ": cannot read (" + ec.message() + ")");
  if (size > kMaxEntryBytes) throw FormatError(where + ": " + name + ": larger than 1 GiB");
  std::ifstream in(p, std::ios::binary);
  std::string s(static_cast<size_t>(size), '\0');
  if (!in || !in.read(s.data(), static_cast<std::streamsize>(size)))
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

  std::string load(const std::string& name) const {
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
    std::string s(static_cast<size_t>(st.size), '\0');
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

// ---------------------------------------------------------------------------------------------------
// Writing

// A 1-D codebook of up to 256 entries: weighted Lloyd's k-means on the sorted values (each iteration
// is a binary search per boundary and a mean from prefix sums, so exact and cheap), from quantile seeds.
// Fewer distinct values than entries are kept exactly. Padded to 256 with the last entry.
struct Codebook {
  std::vector<float> entries;  // ascending, kCodebookSize
  std::vector<float> mids;     // kCodebookSize − 1 midpoints, for the nearest-entry search
  uint8_t label(float v) const {
    return static_cast<uint8_t>(std::upper_bound(mids.begin(), mids.end(), v) - mids.begin());
  }
};

Codebook make_codebook(std::vector<float> v) {
  Codebook cb;
  if (v.empty()) v.push_back(0.f);
  tbb::parallel_sort(v.begin(), v.end());
  std::vector<float> c;
  std::vector<float> distinct;
  for (size_t i = 0; i < v.size() && distinct.size() <= kCodebookSize; ++i)
    if (i == 0 || v[i] != v[i - 1]) distinct.push_back(v[i]);
  if (distinct.size() <= kCodebookSize) {
    c = distinct;
  } else {
    // Weighted by density^(−½): a value's weight is the square root of the local spacing of the
    // sorted values (over ±m ranks), so that a dense region gets entries by the square root of its
    // count rather than by its count, and sparse tails (the largest splats, the brightest colours,
    // whose errors show most in a render) keep entries of their own.
    const size_t n = v.size();
    const size_t m = std::max<size_t>(1, n / 2048);
    const double floor = std::max(1e-12, 1e-7 * static_cast<double>(v.back() - v.front()));
    std::vector<double> wsum(n + 1, 0.0), wvsum(n + 1, 0.0);
    for (size_t i = 0; i < n; ++i) {
      const size_t a = i >= m ? i - m : 0, b = std::min(n - 1, i + m);
      const double spacing = std::max(floor, static_cast<double>(v[b] - v[a]) / static_cast<double>(b - a));
      const double w = std::sqrt(spacing);
      wsum[i + 1] = wsum[i] + w;
      wvsum[i + 1] = wvsum[i] + w * v[i];
    }
    for (int i = 0; i < kCodebookSize; ++i) {  // seeds at the weighted quantiles
      const double target = (2.0 * i + 1.0) / (2.0 * kCodebookSize) * wsum[n];
      const auto at = std::min(
          n - 1,
          static_cast<size_t>(std::lower_bound(wsum.begin() + 1, wsum.end(), target) - (wsum.begin() + 1)));
      if (c.empty() || v[at] != c.back()) c.push_back(v[at]);
    }
    std::vector<size_t> bounds(c.size() + 1);
    for (int iter = 0; iter < 300; ++iter) {
      bounds[0] = 0;
      bounds[c.size()] = n;
      for (size_t k = 1; k < c.size(); ++k) {
        const float mid = 0.5f * (c[k - 1] + c[k]);
        bounds[k] = static_cast<size_t>(std::upper_bound(v.begin(), v.end(), mid) - v.begin());
      }
      bool changed = false;
      for (size_t k = 0; k < c.size(); ++k) {
        const size_t a = bounds[k], b = bounds[k + 1];
        if (b <= a) continue;  // empty: keep the entry
        const auto mean = static_cast<float>((wvsum[b] - wvsum[a]) / (wsum[b] - wsum[a]));
        if (mean != c[k]) changed = true;
        c[k] = mean;
      }
      std::sort(c.begin(), c.end());
      if (!changed) break;
    }
  }
  cb.entries = c;
  cb.entries.resize(kCodebookSize, c.back());
  for (int k = 0; k + 1 < kCodebookSize; ++k) cb.mids.push_back(0.5f * (cb.entries[k] + cb.entries[k + 1]));
  return cb;
}

using MatrixXfR = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Nearest of the rows of `centroids` for each of the rows `rows` of `points` (squared distance,
// ties to the lower index), through one matrix product per block.
void assign_nearest(const MatrixXfR& points, const std::vector<uint32_t>& rows, const MatrixXfR& centroids,
                    std::vector<uint32_t>& labels) {
  const auto k = centroids.rows(), d = centroids.cols();
  const Eigen::VectorXf cn = centroids.rowwise().squaredNorm();
  constexpr size_t kBlock = 1024;
  MatrixXfR block, dots;
  for (size_t start = 0; start < rows.size(); start += kBlock) {
    const size_t len = std::min(kBlock, rows.size() - start);
    block.resize(static_cast<Eigen::Index>(len), d);
    for (size_t i = 0; i < len; ++i) block.row(static_cast<Eigen::Index>(i)) = points.row(rows[start + i]);
    dots.noalias() = block * centroids.transpose();
    for (size_t i = 0; i < len; ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      Eigen::Index best = 0;
      float best_d = cn(0) - 2.f * dots(r, 0);
      for (Eigen::Index j = 1; j < k; ++j) {
        const float dd = cn(j) - 2.f * dots(r, j);
        if (dd < best_d) {
          best_d = dd;
          best = j;
        }
      }
      labels[start + i] = static_cast<uint32_t>(best);
    }
  }
}

// Flat k-means of the points `rows` into k centroids: seeds spread over the rows (they come in
// Morton order, so spread in space too), then Lloyd iterations. Deterministic.
MatrixXfR kmeans(const MatrixXfR& points, const std::vector<uint32_t>& rows, int k, int iterations,
                 std::vector<uint32_t>& labels) {
  const auto d = points.cols();
  MatrixXfR c(k, d);
  for (int j = 0; j < k; ++j) {
    const auto at = static_cast<size_t>((j + 0.5) * static_cast<double>(rows.size()) / k);
    c.row(j) = points.row(rows[std::min(at, rows.size() - 1)]);
  }
  labels.assign(rows.size(), 0);
  Eigen::MatrixXd sums(k, d);
  std::vector<size_t> counts(static_cast<size_t>(k));
  for (int it = 0; it < iterations; ++it) {
    assign_nearest(points, rows, c, labels);
    sums.setZero();
    std::fill(counts.begin(), counts.end(), 0);
    for (size_t i = 0; i < rows.size(); ++i) {
      sums.row(labels[i]) += points.row(rows[i]).cast<double>();
      ++counts[labels[i]];
    }
    for (int j = 0; j < k; ++j)
      if (counts[static_cast<size_t>(j)] > 0)
        c.row(j) = (sums.row(j) / static_cast<double>(counts[static_cast<size_t>(j)])).cast<float>();
  }
  assign_nearest(points, rows, c, labels);
  return c;
}

// The SH palette: a k-means tree. A set of points with a budget of k entries is split into up to
// kFanout clusters by k-means, the budget shared among them by their sizes, and each part split again,
// until a budget is small enough for one flat k-means (kLeaf). Its cost grows with n·(kFanout·depth +
// kLeaf) instead of the n·k of one flat k-means over 65536 entries, which is out of reach on a CPU.
constexpr int kFanout = 16;
constexpr int kLeaf = 64;

void sh_palette_node(const MatrixXfR& points, std::vector<uint32_t> rows, int k, int iterations,
                     std::vector<std::vector<float>>& leaves,
                     std::vector<std::pair<uint32_t, uint32_t>>& out) {
  // out: (row, index within this node's own entries); leaves: this node's entries, in order.
  const auto d = points.cols();
  if (static_cast<size_t>(k) >= rows.size()) {  // every point its own entry
    for (size_t i = 0; i < rows.size(); ++i) {
      leaves.emplace_back(points.row(rows[i]).data(), points.row(rows[i]).data() + d);
      out.emplace_back(rows[i], static_cast<uint32_t>(i));
    }
    return;
  }
  std::vector<uint32_t> labels;
  if (k <= kLeaf) {
    const MatrixXfR c = kmeans(points, rows, k, iterations, labels);
    for (int j = 0; j < k; ++j) leaves.emplace_back(c.row(j).data(), c.row(j).data() + d);
    for (size_t i = 0; i < rows.size(); ++i) out.emplace_back(rows[i], labels[i]);
    return;
  }
  const int parts = std::min(kFanout, k);
  kmeans(points, rows, parts, iterations, labels);
  std::vector<std::vector<uint32_t>> members(static_cast<size_t>(parts));
  for (size_t i = 0; i < rows.size(); ++i) members[labels[i]].push_back(rows[i]);
  rows.clear();
  rows.shrink_to_fit();
  // Budgets by size (largest remainders), at least 1 for a non-empty part, 1 for a part of identical
  // points, never more than the part's size.
  std::vector<int> budget(static_cast<size_t>(parts), 0);
  size_t total = 0;
  for (const auto& m : members) total += m.size();
  auto identical = [&](const std::vector<uint32_t>& m) {
    for (size_t i = 1; i < m.size(); ++i)
      if (points.row(m[i]) != points.row(m[0])) return false;
    return true;
  };
  int given = 0;
  std::vector<std::pair<double, int>> remainders;
  for (int j = 0; j < parts; ++j) {
    const auto& m = members[static_cast<size_t>(j)];
    if (m.empty()) continue;
    if (identical(m)) {
      budget[static_cast<size_t>(j)] = 1;
    } else {
      const double share =
          static_cast<double>(k) * static_cast<double>(m.size()) / static_cast<double>(total);
      budget[static_cast<size_t>(j)] = std::clamp(static_cast<int>(share), 1, static_cast<int>(m.size()));
      remainders.emplace_back(share - std::floor(share), j);
    }
    given += budget[static_cast<size_t>(j)];
  }
  std::stable_sort(remainders.begin(), remainders.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (bool progress = true; given < k && progress;) {
    progress = false;
    for (const auto& r : remainders) {
      auto& b = budget[static_cast<size_t>(r.second)];
      if (given < k && b < static_cast<int>(members[static_cast<size_t>(r.second)].size())) {
        ++b;
        ++given;
        progress = true;
      }
    }
  }
  while (given > k) {  // only when more parts than budget: take back from the largest
    auto it = std::max_element(budget.begin(), budget.end());
    --*it;
    --given;
  }
  // Children in parallel; each is deterministic, and their results are joined in order.
  std::vector<std::vector<std::vector<float>>> child_leaves(static_cast<size_t>(parts));
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> child_out(static_cast<size_t>(parts));
  tbb::parallel_for(0, parts, [&](int j) {
    const auto u = static_cast<size_t>(j);
    if (members[u].empty() || budget[u] == 0) return;
    sh_palette_node(points, std::move(members[u]), budget[u], iterations, child_leaves[u], child_out[u]);
  });
  for (int j = 0; j < parts; ++j) {
    const auto u = static_cast<size_t>(j);
    const auto base = static_cast<uint32_t>(leaves.size());
    for (auto& l : child_leaves[u]) leaves.push_back(std::move(l));
    for (const auto& [row, idx] : child_out[u]) out.emplace_back(row, base + idx);
  }
}

struct Encoded {
  std::vector<std::pair<std::string, std::string>> files;  // images, then meta.json
};

std::string encode_webp(const std::vector<uint8_t>& rgba, int width, int height, const std::string& where,
                        const std::string& name) {
  WebPConfig config;
  WebPPicture pic;
  if (!WebPConfigInit(&config) || !WebPPictureInit(&pic))
    throw Error(where + ": " + name + ": libwebp version mismatch");
  config.lossless = 1;
  config.exact = 1;  // keep RGB where alpha is 0 (sh0's RGB under a zero opacity)
  config.method = 1;
  config.quality = 50;
  pic.use_argb = 1;
  pic.width = width;
  pic.height = height;
  WebPMemoryWriter writer;
  WebPMemoryWriterInit(&writer);
  pic.writer = WebPMemoryWrite;
  pic.custom_ptr = &writer;
  const bool ok = WebPPictureImportRGBA(&pic, rgba.data(), width * 4) && WebPEncode(&config, &pic);
  const int code = pic.error_code;
  WebPPictureFree(&pic);
  std::string out(reinterpret_cast<const char*>(writer.mem), writer.size);
  WebPMemoryWriterClear(&writer);
  if (!ok || out.empty())
    throw Error(where + ": " + name + ": WebP encoding failed (libwebp error " + std::to_string(code) + ")");
  return out;
}

float log_transform(float x) { return std::copysign(std::log(std::abs(x) + 1.f), x); }

std::vector<uint32_t> morton_order(const SplatCloud& c) {
  const size_t n = c.size();
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  if (n < 2) return order;
  const Eigen::Vector3f lo = c.positions.colwise().minCoeff(), hi = c.positions.colwise().maxCoeff();
  const Eigen::Vector3f ext = (hi - lo).cwiseMax(1e-30f);
  auto spread = [](uint64_t v) {  // 21 bits → every third of 63
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
  };
  std::vector<std::pair<uint64_t, uint32_t>> keys(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      uint64_t code = 0;
      for (int a = 0; a < 3; ++a) {
        const float t = (c.positions(static_cast<Eigen::Index>(i), a) - lo[a]) / ext[a];
        const auto q = static_cast<uint64_t>(std::clamp(t, 0.f, 1.f) * 2097151.f);
        code |= spread(q) << (2 - a);
      }
      keys[i] = {code, static_cast<uint32_t>(i)};
    }
  });
  tbb::parallel_sort(keys.begin(), keys.end());
  for (size_t i = 0; i < n; ++i) order[i] = keys[i].second;
  return order;
}

Encoded encode_sog(const SplatCloud& cloud, const SogWriteOptions& options, const std::string& where) {
  const size_t n = cloud.size();
  const int width = std::max(4, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n)) / 4.0)) * 4);
  const int height = std::max(4, static_cast<int>(std::ceil(static_cast<double>(n) / width / 4.0)) * 4);
  const size_t pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  const std::vector<uint32_t> order = options.morton_order ? morton_order(cloud) : [&] {
    std::vector<uint32_t> o(n);
    std::iota(o.begin(), o.end(), 0u);
    return o;
  }();
  auto parallel_rows = [&](const std::function<void(size_t i, size_t src)>& f) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) f(i, order[i]);
    });
  };
  auto image = [&] { return std::vector<uint8_t>(pixels * 4, 0); };

  // Positions.
  std::array<float, 3> mins{}, maxs{};
  for (int a = 0; a < 3; ++a) {
    const float lo = n ? cloud.positions.col(a).minCoeff() : 0.f,
                hi = n ? cloud.positions.col(a).maxCoeff() : 0.f;
    mins[static_cast<size_t>(a)] = log_transform(lo);
    maxs[static_cast<size_t>(a)] = log_transform(hi);
  }
  std::vector<uint8_t> means_l = image(), means_u = image(), quats = image(), scales = image(), sh0 = image();
  parallel_rows([&](size_t i, size_t src) {
    const auto e = static_cast<Eigen::Index>(src);
    for (int a = 0; a < 3; ++a) {
      const auto u = static_cast<size_t>(a);
      const float range = maxs[u] - mins[u];
      const float t = range > 0.f ? (log_transform(cloud.positions(e, a)) - mins[u]) / range : 0.f;
      const auto v = static_cast<uint32_t>(std::lround(std::clamp(t, 0.f, 1.f) * 65535.f));
      means_l[4 * i + u] = static_cast<uint8_t>(v & 0xff);
      means_u[4 * i + u] = static_cast<uint8_t>(v >> 8);
    }
    means_l[4 * i + 3] = means_u[4 * i + 3] = 255;
    // Rotation: unit (w, x, y, z), largest component positive, the other three at 8 bits.
    const Eigen::Quaternionf uq = cloud.unit_rotation(src);
    float q[4] = {uq.w(), uq.x(), uq.y(), uq.z()};
    int largest = 0;
    for (int k = 1; k < 4; ++k)
      if (std::abs(q[k]) > std::abs(q[largest])) largest = k;
    const float sign = q[largest] < 0 ? -1.f : 1.f;
    for (int k = 0, j = 0; k < 4; ++k) {
      if (k == largest) continue;
      const float v = (sign * q[k] * kSqrt2 * 0.5f + 0.5f) * 255.f;
      quats[4 * i + static_cast<size_t>(j++)] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
    quats[4 * i + 3] = static_cast<uint8_t>(252 + largest);
    const float alpha = splat_detail::sigmoid(cloud.opacity_logits(e)) * 255.f;
    sh0[4 * i + 3] = static_cast<uint8_t>(std::clamp(std::lround(alpha), 0L, 255L));
    scales[4 * i + 3] = 255;
  });
  for (size_t p = n; p < pixels; ++p) quats[4 * p + 3] = 252;  // padding: the identity

  // Codebooks of log scales and DC colours, pooled over the three channels.
  auto pooled = [&](const RowMatrix3f& m) {
    std::vector<float> v(m.data(), m.data() + m.size());
    return make_codebook(std::move(v));
  };
  const Codebook scale_book = pooled(cloud.log_scales), color_book = pooled(cloud.sh_dc);
  parallel_rows([&](size_t i, size_t src) {
    const auto e = static_cast<Eigen::Index>(src);
    for (int a = 0; a < 3; ++a) {
      scales[4 * i + static_cast<size_t>(a)] = scale_book.label(cloud.log_scales(e, a));
      sh0[4 * i + static_cast<size_t>(a)] = color_book.label(cloud.sh_dc(e, a));
    }
  });

  std::vector<std::tuple<std::string, std::vector<uint8_t>*, int, int>> images = {
      {"means_l.webp", &means_l, width, height},
      {"means_u.webp", &means_u, width, height},
      {"scales.webp", &scales, width, height},
      {"quats.webp", &quats, width, height},
      {"sh0.webp", &sh0, width, height}};

  // SH beyond DC: a palette of at most 65536 entries (splat-transform's size for the count:
  // min(64, 2^⌊log₂(n / 1024)⌋) · 1024) and a codebook of its values.
  const int bands = cloud.sh_degree;
  std::vector<uint8_t> centroids_img, labels_img;
  nlohmann::ordered_json shn;
  if (bands > 0 && n > 0) {
    const int coeffs = sh_coeffs(bands), dims = 3 * coeffs;
    const double e = std::floor(std::log2(static_cast<double>(n) / 1024.0));
    const int target = static_cast<int>(std::min(64.0, std::pow(2.0, e)) * 1024.0);
    const int k = std::clamp(target, 1, 65536);
    MatrixXfR points(static_cast<Eigen::Index>(n), dims);
    parallel_rows([&](size_t i, size_t src) {
      points.row(static_cast<Eigen::Index>(i)) = cloud.sh_rest.row(static_cast<Eigen::Index>(src));
    });
    std::vector<uint32_t> rows(n);
    std::iota(rows.begin(), rows.end(), 0u);
    std::vector<std::vector<float>> palette;
    std::vector<std::pair<uint32_t, uint32_t>> assigned;
    sh_palette_node(points, std::move(rows), k, options.sh_iterations, palette, assigned);
    std::vector<float> values;
    values.reserve(palette.size() * static_cast<size_t>(dims));
    for (const auto& p : palette) values.insert(values.end(), p.begin(), p.end());
    const Codebook sh_book = make_codebook(values);
    const auto entries = static_cast<int>(palette.size());
    const int rows_img = (entries + kPaletteRow - 1) / kPaletteRow;
    centroids_img.assign(static_cast<size_t>(kPaletteRow * coeffs) * static_cast<size_t>(rows_img) * 4, 0);
    for (size_t p = 0; p < palette.size(); ++p)
      for (int j = 0; j < coeffs; ++j) {
        uint8_t* px = &centroids_img[4 * (p * static_cast<size_t>(coeffs) + static_cast<size_t>(j))];
        for (int ch = 0; ch < 3; ++ch)
          px[ch] = sh_book.label(palette[p][3 * static_cast<size_t>(j) + static_cast<size_t>(ch)]);
        px[3] = 255;
      }
    labels_img = image();
    for (const auto& [row, label] : assigned) {
      labels_img[4 * row] = static_cast<uint8_t>(label & 0xff);
      labels_img[4 * row + 1] = static_cast<uint8_t>(label >> 8);
      labels_img[4 * row + 3] = 255;
    }
    images.emplace_back("shN_centroids.webp", &centroids_img, kPaletteRow * coeffs, rows_img);
    images.emplace_back("shN_labels.webp", &labels_img, width, height);
    shn["count"] = entries;
    shn["bands"] = bands;
    shn["codebook"] = sh_book.entries;
    shn["files"] = {"shN_centroids.webp", "shN_labels.webp"};
  }

  Encoded enc;
  enc.files.resize(images.size());
  tbb::parallel_for(size_t{0}, images.size(), [&](size_t i) {
    const auto& [name, rgba, w, h] = images[i];
    enc.files[i] = {name, encode_webp(*rgba, w, h, where, name)};
  });

  nlohmann::ordered_json meta;
  meta["version"] = 2;
  meta["asset"] = {{"generator", "anamorph"}};
  meta["count"] = n;
  meta["means"] = {{"mins", mins}, {"maxs", maxs}, {"files", {"means_l.webp", "means_u.webp"}}};
  meta["scales"] = {{"codebook", scale_book.entries}, {"files", {"scales.webp"}}};
  meta["quats"] = {{"files", {"quats.webp"}}};
  meta["sh0"] = {{"codebook", color_book.entries}, {"files", {"sh0.webp"}}};
  if (!shn.empty()) meta["shN"] = shn;
  enc.files.emplace_back(kMeta, meta.dump());
  return enc;
}

void write_zip(const fs::path& tmp, const Encoded& enc, const std::string& where) {
  int code = 0;
  zip_t* za = zip_open(tmp.string().c_str(), ZIP_CREATE | ZIP_TRUNCATE, &code);
  if (!za) {
    zip_error_t err;
    zip_error_init_with_code(&err, code);
    const std::string why = zip_error_strerror(&err);
    zip_error_fini(&err);
    throw IoError(where + ": cannot create the zip (" + why + ")");
  }
  auto fail = [&](const std::string& what) {
    const std::string why = zip_strerror(za);
    zip_discard(za);
    throw IoError(where + ": " + what + " (" + why + ")");
  };
  // A fixed time stamp (2000-01-01), so that the same cloud gives the same bytes.
  constexpr time_t kStamp = 946684800;
  for (const auto& [name, bytes] : enc.files) {
    zip_source_t* src = zip_source_buffer(za, bytes.data(), bytes.size(), 0);
    if (!src) fail("cannot add " + name);
    const zip_int64_t idx = zip_file_add(za, name.c_str(), src, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE);
    if (idx < 0) {
      zip_source_free(src);
      fail("cannot add " + name);
    }
    const auto u = static_cast<zip_uint64_t>(idx);
    // The images are compressed already; meta.json is small.
    if (zip_set_file_compression(za, u, ZIP_CM_STORE, 0) != 0 || zip_file_set_mtime(za, u, kStamp, 0) != 0)
      fail("cannot add " + name);
  }
  if (zip_close(za) != 0) fail("cannot write the zip");
}

void write_folder(const fs::path& meta_path, const Encoded& enc) {
  fs::path dir = meta_path.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    // A new folder: written whole under a temporary name beside it, then renamed.
    const fs::path parent = dir.parent_path().empty() ? fs::path(".") : dir.parent_path();
    if (!fs::is_directory(parent, ec))
      throw IoError("cannot write '" + meta_path.string() + "': folder '" + parent.string() +
                    "' does not exist");
    static std::atomic<unsigned> counter{0};
    const fs::path tmp = parent / ("." + dir.filename().string() + ".tmp-" + std::to_string(::getpid()) +
                                   "-" + std::to_string(counter++));
    try {
      fs::create_directory(tmp);
      for (const auto& [name, bytes] : enc.files) {
        std::ofstream out(tmp / name, std::ios::binary);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        out.close();
        if (!out) throw IoError("cannot write '" + (tmp / name).string() + "'");
      }
      fs::rename(tmp, dir);
    } catch (const fs::filesystem_error& e) {
      fs::remove_all(tmp, ec);
      throw IoError("cannot write '" + meta_path.string() + "': " + e.what());
    } catch (...) {
      fs::remove_all(tmp, ec);
      throw;
    }
    return;
  }
  if (!fs::is_directory(dir, ec))
    throw IoError("cannot write '" + meta_path.string() + "': '" + dir.string() + "' is not a folder");
  // An existing folder: each file atomically, meta.json (the last of enc.files) last, so that a
  // reader never sees a meta.json whose images are not written yet.
  for (const auto& [name, bytes] : enc.files) write_file_atomically(dir / name, bytes);
}

}  // namespace

bool is_sog_folder_path(const fs::path& path) {
  std::error_code ec;
  if (path.filename() == kMeta) return true;
  return fs::is_directory(path, ec) && fs::is_regular_file(path / kMeta, ec);
}

namespace splat_detail {

SplatCloud read_sog_bundle(const fs::path& path, const FileBytes& bytes, SplatReadInfo* /*info*/) {
  const std::string where = "SOG file '" + path.string() + "'";
  const ZipArchive zip(where, bytes.data.get(), bytes.size);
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

void write_splats_sog(const fs::path& path, const SplatCloud& cloud, const SogWriteOptions& options) {
  const std::string where = "cannot write '" + path.string() + "'";
  const bool bundle = lower(path.extension().string()) == ".sog";
  if (!bundle && path.filename() != kMeta)
    throw InputError(where +
                     ": a SOG path ends in .sog (the bundle) or is named meta.json (the folder form)");
  if (options.sh_iterations < 1 || options.sh_iterations > 1000)
    throw InputError(where + ": SH iterations " + std::to_string(options.sh_iterations) +
                     " are outside 1..1000");
  splat_detail::check_cloud_shape(path, cloud);
  const SplatDefects d = find_splat_defects(cloud);
  std::string bad;
  for (SplatDefect kind : {SplatDefect::kPosition, SplatDefect::kScale, SplatDefect::kOpacity,
                           SplatDefect::kRotation, SplatDefect::kSh}) {
    const size_t count = d.of(kind);
    if (count == 0) continue;
    bad += (bad.empty() ? "" : "; ") + std::to_string(count) + (count == 1 ? " splat" : " splats") +
           " with " + splat_defect_name(kind) + " (first: splat " +
           std::to_string(d.first[static_cast<size_t>(kind)]) + ")";
  }
  if (!bad.empty())
    throw InputError(where + ": SOG cannot store bad values: " + bad +
                     " (a cloud read without keep_invalid has them repaired)");
  if (cloud.size() > uint64_t{kMaxSide} * kMaxSide / 2)
    throw InputError(where + ": " + std::to_string(cloud.size()) +
                     " splats do not fit SOG's 16383x16383 images");
  const Encoded enc = encode_sog(cloud, options, where);
  if (bundle)
    write_atomically(path, [&](const fs::path& tmp) { write_zip(tmp, enc, where); });
  else
    write_folder(path, enc);
}

}  // namespace anamorph
