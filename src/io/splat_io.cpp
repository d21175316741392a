// Splat-file format detection and dispatch (read_splats, detect_splat_format, is_splat_ply) and the
// helpers the per-format readers share.
#include "anamorph/io/splat_io.h"

#include <algorithm>
#include <cstring>

#include "anamorph/core/error.h"
#include "anamorph/model/splat_validity.h"
#include "splat_gltf.h"
#include "splat_internal.h"

namespace anamorph {

namespace splat_detail {

void check_cloud_shape(const std::filesystem::path& path, const SplatCloud& c) {
  const auto n = static_cast<Eigen::Index>(c.size());
  const std::string where = "cannot write '" + path.string() + "': ";
  if (c.sh_degree < 0 || c.sh_degree > 3)
    throw InputError(where + "SH degree " + std::to_string(c.sh_degree) + " is outside 0..3");
  const auto rest_cols = 3 * (sh_coeff_count(c.sh_degree) - 1);
  if (c.log_scales.rows() != n || c.rotations.rows() != n || c.opacity_logits.size() != n ||
      c.sh_dc.rows() != n || c.sh_rest.rows() != n || c.sh_rest.cols() != rest_cols ||
      (c.normals.rows() != 0 && c.normals.rows() != n))
    throw InputError(where + "the cloud's arrays do not all have " + std::to_string(n) +
                     " rows (or sh_rest does not have " + std::to_string(rest_cols) + " columns)");
}

std::string describe_defects(const SplatCloud& cloud) {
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
  return bad;
}

bool is_compressed_ply_header(const ply::Header& h) {
  const int v = h.find("vertex");
  return h.find("chunk") >= 0 && v >= 0 && h.elements[v].find("packed_position") >= 0;
}

bool is_splat_ply_header_for_routing(const ply::Header& h) {
  if (is_gaussian_ply_header(h) || is_compressed_ply_header(h)) return true;
  const int v = h.find("vertex");
  if (v < 0) return false;
  int gaussian = 0;
  for (const auto& p : h.elements[static_cast<size_t>(v)].properties) {
    const std::string& n = p.name;
    gaussian += n.rfind("f_dc_", 0) == 0 || n.rfind("f_rest_", 0) == 0 || n.rfind("scale_", 0) == 0 ||
                n.rfind("rot_", 0) == 0 || n == "opacity";
  }
  return gaussian >= 2;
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

using io_detail::FileProbe;

bool has_extension(const std::filesystem::path& path, const char* ext) {
  std::string e = path.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ext;
}

// The format of a probed file: a PLY by its (already parsed) header, the others by magic bytes.
SplatFormat detect(const FileProbe& p) {
  if (p.size == 0) throw FormatError("splat file '" + p.path.string() + "' is empty");
  if (p.ply)
    return splat_detail::is_compressed_ply_header(*p.ply) ? SplatFormat::kCompressedPly : SplatFormat::kPly;
  const auto* d = reinterpret_cast<const uint8_t*>(p.head.data());
  const size_t n = p.head.size();
  if (n >= 2 && d[0] == 0x1f && d[1] == 0x8b) return SplatFormat::kSpz;          // gzip: SPZ v1–3
  if (n >= 4 && std::memcmp(d, "NGSP", 4) == 0) return SplatFormat::kSpz;        // SPZ v4 / raw
  if (splat_detail::looks_like_gltf(p.path, p.head)) return SplatFormat::kGltf;  // GLB magic / .gltf JSON
  if (n >= 4 && std::memcmp(d, "PK\x03\x04", 4) == 0) return SplatFormat::kSog;  // zip: bundled SOG
  if (has_extension(p.path, ".splat")) return SplatFormat::kSplat;               // headerless: trust the name
  if (has_extension(p.path, ".ksplat")) return SplatFormat::kKsplat;             // no magic either
  throw FormatError("splat file '" + p.path.string() +
                    "': unknown format (not PLY, not gzip/NGSP SPZ, and no .splat or .ksplat extension)");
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
    case SplatFormat::kKsplat:
      return "ksplat";
    case SplatFormat::kGltf:
      return "gltf";
    case SplatFormat::kSog:
      return "sog";
  }
  return "unknown";
}

SplatFormat detect_splat_format(const std::filesystem::path& path) {
  if (is_sog_folder_path(path)) return SplatFormat::kSog;
  return detect(io_detail::probe_file(path));
}

bool is_splat_ply(const std::filesystem::path& path) {
  try {
    const FileProbe p = io_detail::probe_file(path);
    return p.ply &&
           (splat_detail::is_gaussian_ply_header(*p.ply) || splat_detail::is_compressed_ply_header(*p.ply));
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

namespace splat_detail {

SplatCloud read_splats_probed(const FileProbe& probe, SplatReadInfo* info, const SplatReadOptions& options) {
  SplatReadInfo local;
  SplatReadInfo* out = info ? info : &local;
  *out = SplatReadInfo{};
  const std::filesystem::path& path = probe.path;
  out->format = detect(probe);
  SplatCloud cloud;
  // Binary PLYs are streamed through a small buffer instead of being copied whole into memory.
  if (out->format == SplatFormat::kPly && can_stream_ply(*probe.ply)) {
    cloud = read_ply(path, nullptr, probe.size, *probe.ply, out);
    apply_value_rules(cloud, out, options);
    return cloud;
  }
  const FileBytes bytes = io_detail::read_whole(probe);
  switch (out->format) {
    case SplatFormat::kPly:
      cloud = read_ply(path, &bytes, bytes.size, *probe.ply, out);
      break;
    case SplatFormat::kCompressedPly:
      cloud = read_compressed_ply(path, bytes, *probe.ply, out);
      break;
    case SplatFormat::kSplat:
      cloud = read_dotsplat(path, bytes, out);
      break;
    case SplatFormat::kSpz:
      cloud = read_spz(path, bytes, out);
      break;
    case SplatFormat::kKsplat:
      cloud = read_ksplat(path, bytes, out);
      break;
    case SplatFormat::kGltf:
      cloud = read_gltf(path, bytes, out);
      break;
    case SplatFormat::kSog:
      cloud = read_sog_bundle(path, bytes, out);
      break;
  }
  apply_value_rules(cloud, out, options);
  return cloud;
}

SplatCloud read_sog_folder_checked(const std::filesystem::path& path, SplatReadInfo* info,
                                   const SplatReadOptions& options) {
  SplatReadInfo local;
  SplatReadInfo* out = info ? info : &local;
  *out = SplatReadInfo{};
  out->format = SplatFormat::kSog;
  SplatCloud cloud = read_sog_folder(path, out);
  apply_value_rules(cloud, out, options);
  return cloud;
}

}  // namespace splat_detail

void write_splats_gltf(const std::filesystem::path& path, const SplatCloud& cloud) {
  splat_detail::write_gltf(path, cloud, {});
}

SplatCloud read_splats(const std::filesystem::path& path, SplatReadInfo* info,
                       const SplatReadOptions& options) {
  if (is_sog_folder_path(path)) return splat_detail::read_sog_folder_checked(path, info, options);
  return splat_detail::read_splats_probed(io_detail::probe_file(path), info, options);
}

}  // namespace anamorph
