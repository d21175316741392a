// Gaussian-splat files.
//  - Inria 3DGS PLY: binary little/big endian and ASCII; properties found by name (any order);
//    SH degree inferred from the f_rest count; extra properties kept; reading then writing a standard
//    file reproduces it bit-exactly.
//  - antimatter15 .splat (32 bytes per splat: pos f32×3, scale f32×3, RGBA u8×4, quat u8×4): read/write.
//  - PlayCanvas / SuperSplat compressed.ply (chunk + packed vertex elements): read.
//  - Niantic .spz, versions 2–4 (gzip for ≤3, ZSTD streams for 4): read; write (version 3 by default).
//  - GaussianSplats3D .ksplat, compression levels 0–2, SH degree ≤ 2 (headerless magic: the
//    extension routes it): read.
//  - glTF 2.0 (.glb / .gltf) with KHR_gaussian_splatting, as splat-transform writes it: read; write.
//  - PlayCanvas SOG version 2 (meta.json + lossless WebP images, as a folder or zipped as .sog): read/write.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/model/splat_cloud.h"
#include "anamorph/model/splat_validity.h"

namespace anamorph {

enum class SplatFormat { kPly, kCompressedPly, kSplat, kSpz, kGltf, kSog, kKsplat };

enum class PlyEncoding { kBinaryLittleEndian, kBinaryBigEndian, kAscii };

struct SplatReadOptions {
  // false (default): bad values are repaired or their splats dropped by the rules of
  // anamorph/model/splat_validity.h, so that no NaN or infinity leaves the reader. true: every value
  // is kept as stored (a standard PLY then round-trips bit-exactly); the bad values are still counted.
  bool keep_invalid = false;
};

// What a reader noticed that is not an error (e.g. "12345 trailing bytes after the last vertex", or
// the bad values found and what was done with them: one warning per kind, naming the count).
struct SplatReadInfo {
  SplatFormat format = SplatFormat::kPly;
  std::vector<std::string> warnings;
  SplatDefects defects;  // bad values as found in the file (before any repair), per kind
};

// Short lower-case name for messages and `info` output: "ply", "compressed-ply", "splat", "spz", "gltf",
// "sog", "ksplat".
const char* splat_format_name(SplatFormat format);

// Detects the format from the file's first bytes (and its PLY header). Throws FormatError if unknown.
SplatFormat detect_splat_format(const std::filesystem::path& path);

// Cheap check for routing .ply files: parses only the header (no body) and says whether it holds
// Gaussian splats: a vertex element with x, y, z and one of scale_0 / rot_0 / opacity, or a
// PlayCanvas compressed `chunk` element. False for a mesh PLY, a malformed header or a non-PLY file.
// Throws IoError when the file cannot be opened.
bool is_splat_ply(const std::filesystem::path& path);

// Reads any supported splat file (a SOG folder by its path or its meta.json). Throws IoError / FormatError
// naming the file and the problem. Bad values (NaN, infinities, zero quaternions, absurd magnitudes) follow
// options.keep_invalid and are reported in info; all other values are kept as stored (bit-exact). SPZ is
// converted from its RUB axes to the PLY convention (RDF: x right, y down, z forward), as the Niantic library
// does when asked for PLY axes, so all formats load alike. Lossy formats (.splat, compressed PLY, SPZ) are
// decoded to the 3DGS activations (log scales, logit opacities with the 8-bit alphas 0 and 255 clamped to
// stay finite, SH DC coefficients).
SplatCloud read_splats(const std::filesystem::path& path, SplatReadInfo* info = nullptr,
                       const SplatReadOptions& options = {});

struct PlyWriteOptions {
  PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian;
};
// Writes the standard Inria layout (x y z [nx ny nz] f_dc_0..2 f_rest_* opacity scale_0..2 rot_0..3,
// then extras), atomically.
void write_splats_ply(const std::filesystem::path& path, const SplatCloud& cloud,
                      const PlyWriteOptions& options = {});
// Writes antimatter15 .splat, atomically (lossy: colour to 8 bits, SH degree > 0 dropped).
void write_splats_dotsplat(const std::filesystem::path& path, const SplatCloud& cloud);
// Writes a .glb (or a self-contained .gltf) with one KHR_gaussian_splatting point primitive, atomically,
// in splat-transform's frame (the PLY convention turned half a turn about Z; read_splats turns it back).
// Float attributes read back bit-exactly; extras are not stored. See docs/formats.md.
void write_splats_gltf(const std::filesystem::path& path, const SplatCloud& cloud);

struct SpzWriteOptions {
  // 3 (default): gzip, "smallest three" rotations: what web viewers read (Spark 2.1 reads 1–3 only).
  // 4: the Niantic library's current default (32-byte header, one ZSTD stream per attribute).
  // 2: gzip with (x, y, z) rotations, for old readers.
  int version = 3;
  // Bits kept of the 8 stored per SH coefficient (degree 1, degrees 2–3), as the Niantic library's
  // PackOptions (same defaults): fewer bits compress better. 8 keeps the full 8-bit precision.
  int sh1_bits = 5;
  int sh_rest_bits = 4;
};

// Writes Niantic .spz, atomically, in the format's RUB axes (converted from the PLY convention as
// the Niantic library does for PackOptions{from = RDF}; read_splats converts back). Quantisation,
// per value, is the format's: positions 24-bit fixed point with 12 fractional bits (fewer only when a
// coordinate reaches ±2048), log scales to 1/16, opacity to 1/255 after the sigmoid, DC colour to
// 1/(0.15·255), rotations to 9 bits per component (version 2: 8), SH to 1/128 and then to the bits
// of `options`. Writing what read_splats returned for a file we wrote gives the same bytes again.
// Throws InputError naming the file when the cloud does not fit: bad values (NaN positions, ...,
// see anamorph/model/splat_validity.h; read without keep_invalid to repair them), coordinates
// beyond the 24-bit range, too many splats (check_spz_capacity), bad options. Normals and extras
// are not stored (SPZ has no place for them).
void write_splats_spz(const std::filesystem::path& path, const SplatCloud& cloud,
                      const SpzWriteOptions& options = {});

// Throws InputError naming `path` when `count` splats of `sh_degree` do not fit an SPZ file of
// options.version: the header's count is 32-bit, and read_splats refuses SPZ files that decompress
// to more than 4 GiB (about 214 million splats of degree 0, 66 million of degree 3 in version 3).
void check_spz_capacity(const std::filesystem::path& path, uint64_t count, int sh_degree,
                        const SpzWriteOptions& options = {});

struct SogWriteOptions {
  // Reorders the splats along a Morton (Z-order) curve, as splat-transform does: neighbouring pixels
  // then hold neighbouring splats and the images compress far better. false keeps the cloud's order.
  bool morton_order = true;
  // Lloyd iterations of the k-means behind the SH palette (shN_centroids); more is slower and closer.
  int sh_iterations = 10;
};

// Whether `path` names a SOG folder: an existing directory holding meta.json, or a file named
// meta.json. (A bundled .sog is recognised by read_splats from its zip bytes.)
bool is_sog_folder_path(const std::filesystem::path& path);

// Writes PlayCanvas SOG version 2, atomically: a path ending in .sog gets the bundle (a zip of
// meta.json and the images), a path named meta.json the folder form (meta.json and the .webp images
// beside it; a new folder is written whole under a temporary name and renamed, an existing one gets
// each file atomically, meta.json last). Kept, in the PLY axes as splat-transform stores them:
// positions 16 bits per axis after sign(x)·ln(|x|+1) between the meta's mins and maxs; rotations
// normalised, smallest three at 8 bits each; log scales and DC colours through 256-entry codebooks
// (1-D k-means); opacity to 1/255 after the sigmoid; SH degree 1–3 as a palette (k-means, up to 65536
// entries, each coefficient through a 256-entry codebook) with a 16-bit palette index per splat.
// Deterministic: the same cloud and options give the same bytes. Normals and extras are not stored.
// Throws InputError naming the file for bad values (see anamorph/model/splat_validity.h), more splats
// than the format's 16383×16383 images hold, another name, or bad options.
void write_splats_sog(const std::filesystem::path& path, const SplatCloud& cloud,
                      const SogWriteOptions& options = {});

}  // namespace anamorph
