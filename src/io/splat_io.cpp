// Splat-file format detection and dispatch (read_splats, detect_splat_format, is_splat_ply) and the
// helpers the per-format readers share.
#include "anamorph/io/splat_io.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "anamorph/core/error.h"
#include "splat_internal.h"

namespace anamorph {

namespace splat_detail {

FileBytes read_file_bytes(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw IoError("cannot open '" + path.string() + "': not a regular file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError("cannot open '" + path.string() + "'");
  FileBytes out;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) {
    std::fclose(f);
    throw IoError("cannot stat '" + path.string() + "': " + ec.message());
  }
  out.size = static_cast<size_t>(size);
  out.data.reset(new uint8_t[std::max<size_t>(out.size, 1)]);
  const size_t got = out.size ? std::fread(out.data.get(), 1, out.size, f) : 0;
  std::fclose(f);
  if (got != out.size)
    throw IoError("cannot read '" + path.string() + "': got " + std::to_string(got) + " of " +
                  std::to_string(out.size) + " bytes");
  return out;
}

bool is_compressed_ply_header(const ply::Header& h) {
  const int v = h.find("vertex");
  return h.find("chunk") >= 0 && v >= 0 && h.elements[v].find("packed_position") >= 0;
}

bool is_gaussian_ply_header(const ply::Header& h) {
  const int v = h.find("vertex");
  if (v < 0) return false;
  const auto& e = h.elements[v];
  const bool xyz = e.find("x") >= 0 && e.find("y") >= 0 && e.find("z") >= 0;
  return xyz && (e.find("scale_0") >= 0 || e.find("rot_0") >= 0 || e.find("opacity") >= 0);
}

int sh_degree_for_rest_count(size_t count) {
  switch (count) {
    case 0:
      return 0;
    case 9:
      return 1;
    case 24:
      return 2;
    case 45:
      return 3;
    default:
      return -1;
  }
}

float clamped_logit(float p) {
  constexpr float kEps = 1e-6f;
  p = std::clamp(p, kEps, 1.f - kEps);
  return std::log(p / (1.f - p));
}

}  // namespace splat_detail

namespace {

using splat_detail::FileBytes;

bool has_extension(const std::filesystem::path& path, const char* ext) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ext;
}

SplatFormat detect_from_bytes(const std::filesystem::path& path, const FileBytes& b,
                              ply::Header* header) {
  if (b.size == 0) throw FormatError("splat file '" + path.string() + "' is empty");
  if (ply::has_ply_magic(b.data.get(), b.size)) {
    ply::Header h = ply::parse_header(b.data.get(), b.size, path);
    const bool compressed = splat_detail::is_compressed_ply_header(h);
    if (header) *header = std::move(h);
    return compressed ? SplatFormat::kCompressedPly : SplatFormat::kPly;
  }
  const uint8_t* d = b.data.get();
  if (b.size >= 2 && d[0] == 0x1f && d[1] == 0x8b) return SplatFormat::kSpz;    // gzip: SPZ v1–3
  if (b.size >= 4 && std::memcmp(d, "NGSP", 4) == 0) return SplatFormat::kSpz;  // SPZ v4 / raw
  if (has_extension(path, ".splat")) return SplatFormat::kSplat;  // headerless: trust the name
  throw FormatError("splat file '" + path.string() +
                    "': unknown format (not PLY, not gzip/NGSP SPZ, and no .splat extension)");
}

}  // namespace

const char* splat_format_name(SplatFormat format) {
  switch (format) {
    case SplatFormat::kPly:
      return "ply";
    case SplatFormat::kCompressedPly:
      return "compressed-ply";
    case SplatFormat::kSplat:
      return "splat";
    case SplatFormat::kSpz:
      return "spz";
  }
  return "unknown";
}

SplatFormat detect_splat_format(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "'");
  uint8_t head[8] = {};
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const size_t got = static_cast<size_t>(in.gcount());
  if (got == 0) throw FormatError("splat file '" + path.string() + "' is empty");
  if (ply::has_ply_magic(head, got)) {
    const ply::Header h = ply::read_header(path);
    return splat_detail::is_compressed_ply_header(h) ? SplatFormat::kCompressedPly
                                                     : SplatFormat::kPly;
  }
  FileBytes b;
  b.size = got;
  b.data.reset(new uint8_t[got]);
  std::memcpy(b.data.get(), head, got);
  return detect_from_bytes(path, b, nullptr);
}

bool is_splat_ply(const std::filesystem::path& path) {
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError("cannot open '" + path.string() + "'");
  }
  try {
    const ply::Header h = ply::read_header(path);
    return splat_detail::is_gaussian_ply_header(h) || splat_detail::is_compressed_ply_header(h);
  } catch (const FormatError&) {
    return false;
  }
}

namespace {

// The one pass over every decoded cloud, whatever its format: bad values found, repaired unless kept.
void apply_value_rules(SplatCloud& cloud, SplatReadInfo* info, const SplatReadOptions& options) {
  info->defects = options.keep_invalid ? find_splat_defects(cloud) : repair_splat_defects(cloud);
  for (std::string& w : describe_splat_defects(info->defects)) info->warnings.push_back(std::move(w));
}

}  // namespace

SplatCloud read_splats(const std::filesystem::path& path, SplatReadInfo* info, const SplatReadOptions& options) {
  SplatReadInfo local;
  SplatReadInfo* out = info ? info : &local;
  *out = SplatReadInfo{};
  SplatCloud cloud;
  // Binary PLYs are streamed through a small buffer instead of being copied whole into memory.
  if (detect_splat_format(path) == SplatFormat::kPly) {
    const ply::Header h = ply::read_header(path);
    if (splat_detail::can_stream_ply(h)) {
      out->format = SplatFormat::kPly;
      cloud = splat_detail::read_ply(path, nullptr, std::filesystem::file_size(path), h, out);
      apply_value_rules(cloud, out, options);
      return cloud;
    }
  }
  const FileBytes bytes = splat_detail::read_file_bytes(path);
  ply::Header header;
  out->format = detect_from_bytes(path, bytes, &header);
  switch (out->format) {
    case SplatFormat::kPly:
      cloud = splat_detail::read_ply(path, &bytes, bytes.size, header, out);
      break;
    case SplatFormat::kCompressedPly:
      cloud = splat_detail::read_compressed_ply(path, bytes, header, out);
      break;
    case SplatFormat::kSplat:
      cloud = splat_detail::read_dotsplat(path, bytes, out);
      break;
    case SplatFormat::kSpz:
      cloud = splat_detail::read_spz(path, bytes, out);
      break;
  }
  apply_value_rules(cloud, out, options);
  return cloud;
}

}  // namespace anamorph
