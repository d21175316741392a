// Writing PlayCanvas SOG version 2 (write_splats_sog): the images and meta.json as splat_sog.cpp's
// head describes, as a zip (.sog) or a folder (meta.json beside the images), both atomically.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <unistd.h>
#include <webp/encode.h>
#include <zip.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/splat_io.h"
#include "splat_internal.h"
#include "splat_sog_internal.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

using sog_detail::Codebook;
using sog_detail::kMaxSide;
using sog_detail::kMeta;
using sog_detail::kPaletteRow;
using sog_detail::kSqrt2;
using sog_detail::lower;
using sog_detail::make_codebook;
using sog_detail::MatrixXfR;
using sog_detail::sh_coeffs;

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
    sog_detail::sh_palette(points, std::move(rows), k, options.sh_iterations, palette, assigned);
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
  if (const std::string bad = splat_detail::describe_defects(cloud); !bad.empty())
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
