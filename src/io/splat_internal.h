// Internal to anamorph::io: the per-format splat readers behind read_splats, and small helpers they
// share (SH layout conversion, finiteness checks).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "anamorph/io/splat_io.h"
#include "file_probe.h"
#include "ply_header.h"

namespace anamorph::splat_detail {

using io_detail::FileBytes;

// read_splats on a file already probed (its header parsed once; see file_probe.h).
SplatCloud read_splats_probed(const io_detail::FileProbe& probe, SplatReadInfo* info,
                              const SplatReadOptions& options = {});

// read_splats of a SOG folder (is_sog_folder_path), with the value rules every reader applies.
SplatCloud read_sog_folder_checked(const std::filesystem::path& path, SplatReadInfo* info,
                                   const SplatReadOptions& options = {});

// Routing for load_model: whether a PLY header is meant as splats. Broader than is_splat_ply: a
// vertex element with any Gaussian property (f_dc_*, f_rest_*, scale_*, rot_*, opacity) or a
// compressed layout, so that a damaged splat header gets the splat reader's message (what is
// missing) rather than the mesh reader's.
bool is_splat_ply_header_for_routing(const ply::Header& h);

// Readers; `info` is never null here. Each throws FormatError naming the file and the problem.
// Standard PLY. With bytes == nullptr the vertex rows are streamed from the file (binary layouts
// for which can_stream_ply holds); file_size is then the file's size.
SplatCloud read_ply(const std::filesystem::path& path, const FileBytes* bytes, uint64_t file_size,
                    const ply::Header& h, SplatReadInfo* info);
bool can_stream_ply(const ply::Header& h);
SplatCloud read_compressed_ply(const std::filesystem::path& path, const FileBytes& bytes,
                               const ply::Header& h, SplatReadInfo* info);
SplatCloud read_dotsplat(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info);
SplatCloud read_spz(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info);
// SOG (splat_sog.cpp): the bundle (.sog, a zip) from its bytes; the folder by its path or its meta.json.
SplatCloud read_sog_bundle(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info);
SplatCloud read_sog_folder(const std::filesystem::path& path, SplatReadInfo* info);
SplatCloud read_ksplat(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info);

// Whether a parsed PLY header holds PlayCanvas compressed splats (a `chunk` element and a `vertex`
// element with packed_position).
bool is_compressed_ply_header(const ply::Header& h);
// Whether it holds Inria 3DGS splats (vertex with x, y, z and one of scale_0 / rot_0 / opacity).
bool is_gaussian_ply_header(const ply::Header& h);

// SH degree for a count of f_rest values (0, 9, 24, 45) or -1.
int sh_degree_for_rest_count(size_t count);

// SPZ, shared by its reader (splat_spz.cpp) and writer (splat_spz_write.cpp).
constexpr uint32_t kSpzMagic = 0x5053474e;  // "NGSP"
// The most a file may decompress to: the reader refuses more (some 60 million splats of degree 3,
// far beyond any real scene), and the writer refuses to write what the reader would refuse.
constexpr uint64_t kSpzMaxDecompressed = uint64_t{4} << 30;
constexpr float kSpzColorScale = 0.15f;  // DC colour c is stored as c·0.15·255 + 127.5
// RUB ↔ RDF sign of SH coefficient k = 1..15 (reference 3DGS ordering), from the y·z parity.
constexpr float kSpzShFlip[15] = {-1, -1, 1, -1, 1, 1, -1, 1, -1, 1, -1, -1, 1, -1, 1};
// SH coefficients per channel beyond DC for a degree (0..4).
constexpr int spz_sh_dim(int degree) { return (degree + 1) * (degree + 1) - 1; }
// Bytes of the attribute data of n splats (all streams together).
constexpr uint64_t spz_payload_bytes(uint64_t n, int version, int degree) {
  return n * (9 + 1 + 3 + 3 + (version >= 3 ? 4 : 3) + 3 * static_cast<uint64_t>(spz_sh_dim(degree)));
}
// Decodes one stored rotation (version 2: 3 bytes x y z; 3 and 4: the u32 "smallest three") to a
// unit quaternion x y z w in the file's axes.
void spz_unpack_rotation(const uint8_t* p, int version, float xyzw[4]);

inline float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }
// logit with p clamped to [eps, 1 − eps] so that 8-bit alphas of 0 and 255 stay finite.
float clamped_logit(float p);

// The writers' check of a cloud's layout: SH degree 0..3, every array n rows, sh_rest 3·(K−1) columns,
// normals absent or n rows. Throws InputError naming the file ("cannot write 'PATH': ...").
void check_cloud_shape(const std::filesystem::path& path, const SplatCloud& c);

// The bad values of a cloud (find_splat_defects) in words, for a writer whose format cannot store them:
// "2 splats with a non-finite position (first: splat 7); …", or "" when there are none.
std::string describe_defects(const SplatCloud& cloud);

}  // namespace anamorph::splat_detail
