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
SplatCloud read_dotsplat(const std::filesystem::path& path, const FileBytes& bytes,
                         SplatReadInfo* info);
SplatCloud read_spz(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info);

// Whether a parsed PLY header holds PlayCanvas compressed splats (a `chunk` element and a `vertex`
// element with packed_position).
bool is_compressed_ply_header(const ply::Header& h);
// Whether it holds Inria 3DGS splats (vertex with x, y, z and one of scale_0 / rot_0 / opacity).
bool is_gaussian_ply_header(const ply::Header& h);

// SH degree for a count of f_rest values (0, 9, 24, 45) or -1.
int sh_degree_for_rest_count(size_t count);

inline float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }
// logit with p clamped to [eps, 1 − eps] so that 8-bit alphas of 0 and 255 stay finite.
float clamped_logit(float p);

}  // namespace anamorph::splat_detail
