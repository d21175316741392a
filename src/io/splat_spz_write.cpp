// Writing Niantic `.spz` (versions 2, 3, 4; layouts in splat_spz.cpp), packed as the Niantic
// library's saveSpz packs a cloud given in the PLY axes (PackOptions{from = RDF}): the same
// quantisation per value, the same stream order, gzip with its settings (versions 2 and 3) or one
// ZSTD frame per non-empty attribute at its level 12 (version 4). Where we differ from it:
//  - coordinates that do not fit 24 bits at 12 fractional bits lower the header's fractional bits
//    (the library wraps them around); beyond ±8388607 the write is refused;
//  - a rotation is stored so that decode-then-encode gives it back (almost always the library's
//    own encoding; it differs only where two components nearly tie), so that writing what
//    read_splats returned for one of our files gives the same bytes again.
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "splat_internal.h"

namespace anamorph {

namespace {

using splat_detail::kSpzShFlip;
using splat_detail::spz_sh_dim;

constexpr int kFractionalBits = 12;           // the Niantic library's choice (≈ 0.25 mm in metres)
constexpr int32_t kMaxFixed = (1 << 23) - 1;  // symmetric, so that a re-write picks the same bits
constexpr int kZstdLevel = 12;
constexpr float kSqrtHalf = 0.707106781186547524401f;

// v is never NaN here (bad values are refused before packing).
uint8_t to_u8(float v) { return static_cast<uint8_t>(std::clamp(std::round(v), 0.f, 255.f)); }

void put_u32(std::string& s, uint32_t v) {
  for (int b = 0; b < 4; ++b) s.push_back(static_cast<char>((v >> (8 * b)) & 0xffu));
}
void put_u64(std::string& s, uint64_t v) {
  put_u32(s, static_cast<uint32_t>(v));
  put_u32(s, static_cast<uint32_t>(v >> 32));
}

// The unit quaternion x y z w in SPZ's RUB axes of a quaternion (w, x, y, z) stored in the PLY axes,
// normalised as SplatCloud::unit_rotation does.
std::array<float, 4> rub_unit(float w, float x, float y, float z) {
  Eigen::Quaternionf q(w, x, y, z);
  const float n = q.norm();
  if (!(n > 0.f) || !std::isfinite(n)) return {0.f, 0.f, 0.f, 1.f};
  q.coeffs() /= n;
  return {q.x(), -q.y(), -q.z(), q.w()};
}

void pack_rotation(const std::array<float, 4>& q, int version, uint8_t* out) {
  if (version == 2) {  // x y z with w made non-negative (w is recomputed on load)
    const float s = q[3] < 0 ? -127.5f : 127.5f;
    for (int k = 0; k < 3; ++k) out[k] = to_u8(q[k] * s + 127.5f);
    return;
  }
  // Smallest three: the largest component's index, then the others (sign bit and 9-bit magnitude of
  // |q_i| / √½, ≤ 1 since no other component exceeds √½) with q negated to make the largest positive.
  int largest = 0;
  for (int k = 1; k < 4; ++k)
    if (std::abs(q[k]) > std::abs(q[largest])) largest = k;
  const bool negate = q[largest] < 0;
  auto comp = static_cast<uint32_t>(largest);
  for (int k = 0; k < 4; ++k) {
    if (k == largest) continue;
    // signbit, not q < 0: a −0 decoded from a stored sign with magnitude 0 keeps its sign bit.
    const uint32_t sign = std::signbit(q[k]) != negate;
    const auto mag =
        std::min(static_cast<uint32_t>(std::lround(511.f * (std::abs(q[k]) / kSqrtHalf))), uint32_t{511});
    comp = comp << 10 | sign << 9 | mag;
  }
  for (int b = 0; b < 4; ++b) out[b] = static_cast<uint8_t>((comp >> (8 * b)) & 0xffu);
}

// Stores a rotation so that writing what the reader decodes from it gives the same bytes: encode,
// then follow encode(decode(·)) until it repeats. Almost always the first encoding is already
// stable; where the two largest components nearly tie (or v2's x y z squares sum past 1) the walk
// can end in a cycle of two encodings, and the smaller one is taken: the same cycle, hence the same
// choice, is reached again from either of them.
void store_rotation(const RowMatrix4f& rotations, Eigen::Index row, int version, uint8_t* out) {
  const size_t size = version == 2 ? 3 : 4;
  constexpr int kSteps = 8;
  std::array<uint32_t, kSteps + 1> seen{};  // the encodings walked, as integers
  auto as_int = [&](const uint8_t* b) {
    uint32_t v = 0;
    for (size_t k = 0; k < size; ++k) v |= uint32_t{b[k]} << (8 * k);
    return v;
  };
  pack_rotation(rub_unit(rotations(row, 0), rotations(row, 1), rotations(row, 2), rotations(row, 3)), version,
                out);
  seen[0] = as_int(out);
  for (int step = 1; step <= kSteps; ++step) {
    float d[4];
    splat_detail::spz_unpack_rotation(out, version, d);
    // read_splats stores (w, x, −y, −z) of the decoded RUB quaternion.
    pack_rotation(rub_unit(d[3], d[0], -d[1], -d[2]), version, out);
    seen[step] = as_int(out);
    for (int k = step - 1; k >= 0; --k) {
      if (seen[k] != seen[step]) continue;
      const uint32_t pick = *std::min_element(seen.begin() + k, seen.begin() + step);
      for (size_t b = 0; b < size; ++b) out[b] = static_cast<uint8_t>((pick >> (8 * b)) & 0xffu);
      return;
    }
  }
}

// Rounds to 8 bits, then to the nearest multiple of the bucket (the Niantic library's quantizeSH).
uint8_t quantize_sh(float x, int bucket) {
  // |x| ≥ 2 saturates anyway; the clamp keeps the conversion to int defined.
  int q = static_cast<int>(std::round(std::clamp(x, -2.f, 2.f) * 128.f) + 128.f);
  q = (q + bucket / 2) / bucket * bucket;
  return static_cast<uint8_t>(std::clamp(q, 0, 255));
}

void check_options(const std::filesystem::path& path, const SpzWriteOptions& o) {
  const std::string where = "cannot write '" + path.string() + "': ";
  if (o.version < 2 || o.version > 4)
    throw InputError(where + "SPZ version " + std::to_string(o.version) +
                     " cannot be written (versions 2, 3 and 4 can)");
  if (o.sh1_bits < 1 || o.sh1_bits > 8 || o.sh_rest_bits < 1 || o.sh_rest_bits > 8)
    throw InputError(where + "SH bits " + std::to_string(o.sh1_bits) + " / " +
                     std::to_string(o.sh_rest_bits) + " are outside 1..8");
}

void check_cloud(const std::filesystem::path& path, const SplatCloud& c) {
  splat_detail::check_cloud_shape(path, c);
  const std::string where = "cannot write '" + path.string() + "': ";
  // SPZ has no code for these (a tiny scale saturates to the smallest stored one; normals are not
  // stored).
  if (const std::string bad = splat_detail::describe_defects(c); !bad.empty())
    throw InputError(where + "SPZ cannot store bad values: " + bad +
                     " (a cloud read without keep_invalid has them repaired)");
}

// The most fractional bits (≤ 12) at which every coordinate fits the 24-bit range.
int fractional_bits(const std::filesystem::path& path, const SplatCloud& c) {
  if (c.empty()) return kFractionalBits;
  Eigen::Index at = 0;
  const float max_abs = c.positions.cwiseAbs().rowwise().maxCoeff().maxCoeff(&at);
  for (int f = kFractionalBits; f >= 0; --f)
    if (std::round(max_abs * static_cast<float>(1 << f)) <= static_cast<float>(kMaxFixed)) return f;
  throw InputError("cannot write '" + path.string() + "': splat " + std::to_string(at) +
                   " has a coordinate of magnitude " + std::to_string(max_abs) + ", beyond the ±" +
                   std::to_string(kMaxFixed) + " that SPZ's 24-bit fixed point holds");
}

// The attribute streams in file order: positions, alphas, colours, scales, rotations, SH.
std::array<std::string, 6> pack(const SplatCloud& c, int frac, const SpzWriteOptions& o) {
  const size_t n = c.size();
  const int dim = spz_sh_dim(c.sh_degree);
  const size_t rot_bytes = o.version == 2 ? 3 : 4;
  std::array<std::string, 6> s;
  s[0].resize(9 * n);
  s[1].resize(n);
  s[2].resize(3 * n);
  s[3].resize(3 * n);
  s[4].resize(rot_bytes * n);
  s[5].resize(3 * static_cast<size_t>(dim) * n);
  auto* pos = reinterpret_cast<uint8_t*>(s[0].data());
  auto* alpha = reinterpret_cast<uint8_t*>(s[1].data());
  auto* col = reinterpret_cast<uint8_t*>(s[2].data());
  auto* scale = reinterpret_cast<uint8_t*>(s[3].data());
  auto* rot = reinterpret_cast<uint8_t*>(s[4].data());
  auto* sh = reinterpret_cast<uint8_t*>(s[5].data());
  const float fixed = static_cast<float>(1 << frac);
  const float flip[3] = {1.f, -1.f, -1.f};  // PLY (RDF) → SPZ (RUB)
  const int bucket1 = 1 << (8 - o.sh1_bits), bucket_rest = 1 << (8 - o.sh_rest_bits);
  for (size_t i = 0; i < n; ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<int32_t>(std::round(c.positions(row, k) * fixed * flip[k]));
      for (int b = 0; b < 3; ++b)
        pos[9 * i + 3 * static_cast<size_t>(k) + static_cast<size_t>(b)] =
            static_cast<uint8_t>((static_cast<uint32_t>(v) >> (8 * b)) & 0xffu);
      col[3 * i + static_cast<size_t>(k)] =
          to_u8(c.sh_dc(row, k) * (splat_detail::kSpzColorScale * 255.f) + 0.5f * 255.f);
      scale[3 * i + static_cast<size_t>(k)] = to_u8((c.log_scales(row, k) + 10.f) * 16.f);
    }
    alpha[i] = to_u8(splat_detail::sigmoid(c.opacity_logits[row]) * 255.f);
    store_rotation(c.rotations, row, o.version, rot + rot_bytes * i);
    uint8_t* out = sh + 3 * static_cast<size_t>(dim) * i;
    for (int k = 0; k < dim; ++k)
      for (int ch = 0; ch < 3; ++ch)
        out[3 * k + ch] =
            quantize_sh(kSpzShFlip[k] * c.sh_rest(row, 3 * k + ch), k < 3 ? bucket1 : bucket_rest);
  }
  return s;
}

// gzip (as the Niantic library: default level, 16 + MAX_WBITS, memLevel 9) of the concatenated parts.
std::string gzip(const std::filesystem::path& path, const std::string& header,
                 const std::array<std::string, 6>& parts) {
  z_stream zs{};
  if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 9, Z_DEFAULT_STRATEGY) != Z_OK)
    throw IoError("cannot write '" + path.string() + "': cannot initialise zlib");
  std::string out;
  auto feed = [&](const std::string& in, bool last) {
    size_t done = 0;
    do {
      const size_t chunk = std::min<size_t>(in.size() - done, size_t{1} << 30);
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + done));
      zs.avail_in = static_cast<uInt>(chunk);
      done += chunk;
      const int flush = last && done == in.size() ? Z_FINISH : Z_NO_FLUSH;
      int ret = Z_OK;
      do {
        const size_t old = out.size();
        out.resize(old + (size_t{1} << 16));
        zs.next_out = reinterpret_cast<Bytef*>(out.data() + old);
        zs.avail_out = 1u << 16;
        ret = deflate(&zs, flush);
        out.resize(out.size() - zs.avail_out);
        if (ret == Z_STREAM_ERROR) {
          deflateEnd(&zs);
          throw IoError("cannot write '" + path.string() + "': zlib deflate failed");
        }
      } while (zs.avail_out == 0 || (flush == Z_FINISH && ret != Z_STREAM_END));
    } while (done < in.size());
  };
  feed(header, false);
  for (size_t k = 0; k < parts.size(); ++k) feed(parts[k], k + 1 == parts.size());
  deflateEnd(&zs);
  return out;
}

std::string zstd(const std::filesystem::path& path, const std::string& in) {
  std::string out(ZSTD_compressBound(in.size()), '\0');
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  if (!cctx) throw IoError("cannot write '" + path.string() + "': cannot create a ZSTD encoder");
  ZSTD_CCtx_setParameter(cctx, ZSTD_c_compressionLevel, kZstdLevel);
  const size_t size = ZSTD_compress2(cctx, out.data(), out.size(), in.data(), in.size());
  ZSTD_freeCCtx(cctx);
  if (ZSTD_isError(size))
    throw IoError("cannot write '" + path.string() + "': ZSTD error: " + ZSTD_getErrorName(size));
  out.resize(size);
  return out;
}

}  // namespace

void check_spz_capacity(const std::filesystem::path& path, uint64_t count, int sh_degree,
                        const SpzWriteOptions& options) {
  check_options(path, options);
  const std::string where = "cannot write '" + path.string() + "': ";
  if (sh_degree < 0 || sh_degree > 3)
    throw InputError(where + "SH degree " + std::to_string(sh_degree) + " is outside 0..3");
  if (count > UINT32_MAX)
    throw InputError(where + std::to_string(count) + " splats are more than the " +
                     std::to_string(UINT32_MAX) + " an SPZ header can count");
  const uint64_t header = options.version <= 3 ? 16 : 0;  // inside the gzip stream, or not
  const uint64_t per_splat = splat_detail::spz_payload_bytes(1, options.version, sh_degree);
  if (header + count * per_splat > splat_detail::kSpzMaxDecompressed)
    throw InputError(
        where + std::to_string(count) + " splats of SH degree " + std::to_string(sh_degree) + " need " +
        std::to_string(header + count * per_splat) + " bytes decompressed, more than the " +
        std::to_string(splat_detail::kSpzMaxDecompressed) + " read_splats accepts in an SPZ file (at most " +
        std::to_string((splat_detail::kSpzMaxDecompressed - header) / per_splat) +
        " splats of this degree in SPZ version " + std::to_string(options.version) +
        "; write .ply, or split the cloud)");
}

void write_splats_spz(const std::filesystem::path& path, const SplatCloud& cloud,
                      const SpzWriteOptions& options) {
  check_options(path, options);
  check_cloud(path, cloud);
  check_spz_capacity(path, cloud.size(), cloud.sh_degree, options);
  const int frac = fractional_bits(path, cloud);
  const std::array<std::string, 6> streams = pack(cloud, frac, options);
  std::string header;
  put_u32(header, splat_detail::kSpzMagic);
  put_u32(header, static_cast<uint32_t>(options.version));
  put_u32(header, static_cast<uint32_t>(cloud.size()));
  header.push_back(static_cast<char>(cloud.sh_degree));
  header.push_back(static_cast<char>(frac));
  header.push_back(0);  // flags: not antialiased, no extension records
  std::string file;
  if (options.version <= 3) {
    header.push_back(0);  // reserved
    file = gzip(path, header, streams);
  } else {
    // 32-byte header (byte 15: number of streams; u32 at 16: offset of the table of contents),
    // table (compressed and uncompressed size per stream), then the streams; empty ones left out.
    std::string toc, body;
    uint8_t count = 0;
    for (const std::string& s : streams) {
      if (s.empty()) continue;
      const std::string z = zstd(path, s);
      put_u64(toc, z.size());
      put_u64(toc, s.size());
      body += z;
      ++count;
    }
    header.push_back(static_cast<char>(count));
    put_u32(header, 32);
    header.resize(32, '\0');
    file = header + toc + body;
  }
  write_file_atomically(path, file);
}

}  // namespace anamorph
