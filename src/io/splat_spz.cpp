// Reading Niantic `.spz`, versions 2, 3 and 4 (the writer is splat_spz_write.cpp).
//  v2/v3: the whole file is gzip; inside, a 16-byte header (magic "NGSP" 0x5053474e, version,
//         numPoints u32, shDegree u8, fractionalBits u8, flags u8, reserved u8), optional extension
//         records (flag 0x2), then per attribute: positions 3×24-bit signed fixed point, alphas u8,
//         colours u8×3, scales u8×3, rotations (v2: xyz u8×3; v3: u32 "smallest three"), SH u8
//         (coefficient-major, channel fastest).
//  v4:    a plain 32-byte header (the v3 fields, byte 15 = number of streams, u32 at 16 = offset of
//         the table of contents), extension records between header and table, the table (per stream
//         u64 compressed size, u64 uncompressed size), then one ZSTD frame per attribute, same
//         order.
// Coordinates: SPZ stores RUB (x right, y up, z back, three.js). We load in the PLY convention
// (RDF: x right, y down, z forward), converting exactly as the Niantic library does for
// UnpackOptions{to = RDF}: negate y and z of positions, the y and z quaternion components, and the
// SH coefficients that are odd in y·z parity.
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "anamorph/core/error.h"
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace {

constexpr size_t kExtensionAllowance = size_t{1} << 20;  // extension records we accept in v2/v3
// Decompression bombs: what a header may declare is bounded by what the compressed bytes can hold
// (deflate expands at most 1032:1; a ZSTD block of 128 KiB takes at least 4 bytes, so < 32768:1 —
// 65536 leaves a margin) and by an absolute cap on the decompressed size (4 GiB: some 60 million
// splats of degree 3, far beyond any real scene).
constexpr uint64_t kMaxDeflateRatio = 1032;
constexpr uint64_t kMaxZstdRatio = 65536;

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw FormatError("SPZ file '" + path.string() + "': " + what);
}

uint32_t u32le(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
uint64_t u64le(const uint8_t* p) { return uint64_t(u32le(p)) | uint64_t(u32le(p + 4)) << 32; }

struct Streams {
  const uint8_t* positions;
  const uint8_t* alphas;
  const uint8_t* colors;
  const uint8_t* scales;
  const uint8_t* rotations;
  const uint8_t* sh;
};

// Inflates a gzip stream, never holding more than what the SPZ header inside says it needs.
std::vector<uint8_t> gunzip_spz(const std::filesystem::path& path, const uint8_t* d, size_t size) {
  z_stream zs{};
  if (inflateInit2(&zs, 16 + MAX_WBITS) != Z_OK) fail(path, "cannot initialise zlib");
  zs.next_in = const_cast<Bytef*>(d);
  zs.avail_in = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
  size_t in_left = size - zs.avail_in;
  std::vector<uint8_t> out;
  uint64_t limit = 16;  // grows once the header is known
  bool header_known = false;
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    const size_t old = out.size();
    const size_t want = static_cast<size_t>(std::min<uint64_t>(limit + 1 - old, size_t{4} << 20));
    out.resize(old + std::max<size_t>(want, 1));
    zs.next_out = out.data() + old;
    zs.avail_out = static_cast<uInt>(out.size() - old);
    ret = inflate(&zs, Z_NO_FLUSH);
    out.resize(out.size() - zs.avail_out);
    if (zs.avail_in == 0 && in_left > 0) {
      zs.avail_in = static_cast<uInt>(std::min<size_t>(in_left, 1u << 30));
      in_left -= zs.avail_in;
    }
    if (ret == Z_BUF_ERROR && zs.avail_in == 0) {
      inflateEnd(&zs);
      fail(path, "gzip stream is truncated after " + std::to_string(out.size()) + " bytes");
    }
    if (ret != Z_OK && ret != Z_STREAM_END && ret != Z_BUF_ERROR) {
      inflateEnd(&zs);
      fail(path, std::string("gzip data is corrupt (") + (zs.msg ? zs.msg : "inflate error") + ")");
    }
    if (!header_known && out.size() >= 16) {
      header_known = true;
      if (u32le(out.data()) != kSpzMagic) {
        inflateEnd(&zs);
        fail(path, "gzip content does not start with the NGSP magic");
      }
      const uint32_t version = u32le(out.data() + 4);
      const int degree = out[12];
      if (version < 2 || version > 3 || degree > 4) {
        inflateEnd(&zs);
        fail(path, "unsupported gzip SPZ version " + std::to_string(version) + " / SH degree " +
                       std::to_string(degree) + " (supported: versions 2 and 3, degree 0–4)");
      }
      const uint64_t n = u32le(out.data() + 8);
      const uint64_t need = 16 + spz_payload_bytes(n, static_cast<int>(version), degree);
      const uint64_t can_hold = kMaxDeflateRatio * size + 4096;
      if (need > can_hold || need > kSpzMaxDecompressed) {
        inflateEnd(&zs);
        fail(path, "header declares " + std::to_string(n) + " splats, which need " + std::to_string(need) +
                       " bytes decompressed, but " +
                       (need > can_hold ? std::to_string(size) + " bytes of gzip data cannot hold that"
                                        : std::string("the reader's cap is ") +
                                              std::to_string(kSpzMaxDecompressed) + " bytes") +
                       " (lying header or decompression bomb)");
      }
      limit = std::min(need + kExtensionAllowance, can_hold);
    }
    if (out.size() > limit) {
      inflateEnd(&zs);
      fail(path, "decompresses to more than the " + std::to_string(limit) + " bytes its header allows");
    }
  }
  inflateEnd(&zs);
  return out;
}

// Decompresses one ZSTD frame into exactly `expected` bytes (growing the buffer with the output).
std::vector<uint8_t> unzstd(const std::filesystem::path& path, const uint8_t* d, size_t size,
                            uint64_t expected, int stream) {
  ZSTD_DStream* ds = ZSTD_createDStream();
  if (!ds) fail(path, "cannot create a ZSTD decoder");
  ZSTD_initDStream(ds);
  std::vector<uint8_t> out;
  ZSTD_inBuffer in{d, size, 0};
  size_t ret = 1;
  while (ret != 0) {
    const size_t old = out.size();
    const size_t grow = static_cast<size_t>(std::min<uint64_t>(expected + 1 - old, size_t{8} << 20));
    out.resize(old + std::max<size_t>(grow, 1));
    ZSTD_outBuffer ob{out.data(), out.size(), old};
    ret = ZSTD_decompressStream(ds, &ob, &in);
    out.resize(ob.pos);
    if (ZSTD_isError(ret)) {
      const std::string msg = ZSTD_getErrorName(ret);
      ZSTD_freeDStream(ds);
      fail(path, "stream " + std::to_string(stream) + ": ZSTD error: " + msg);
    }
    if (out.size() > expected) {
      ZSTD_freeDStream(ds);
      fail(path, "stream " + std::to_string(stream) + " decompresses to more than its " +
                     std::to_string(expected) + " bytes");
    }
    if (ret != 0 && in.pos == in.size && ob.pos < ob.size) {
      ZSTD_freeDStream(ds);
      fail(path, "stream " + std::to_string(stream) + " is truncated");
    }
  }
  ZSTD_freeDStream(ds);
  if (out.size() != expected)
    fail(path, "stream " + std::to_string(stream) + " holds " + std::to_string(out.size()) +
                   " bytes, expected " + std::to_string(expected));
  return out;
}

SplatCloud decode(const Streams& s, size_t n, int version, int file_degree, int frac_bits) {
  const int degree = std::min(file_degree, 3);
  const int dim = spz_sh_dim(file_degree);
  const int keep = spz_sh_dim(degree);
  SplatCloud c;
  c.resize(n, degree);
  const float pos_scale = 1.f / static_cast<float>(1u << frac_bits);
  for (size_t i = 0; i < n; ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    for (int k = 0; k < 3; ++k) {
      const uint8_t* p = s.positions + 9 * i + 3 * k;
      int32_t v = int32_t(p[0]) | int32_t(p[1]) << 8 | int32_t(p[2]) << 16;
      if (v & 0x800000) v |= static_cast<int32_t>(0xff000000u);
      const float flip = k == 0 ? 1.f : -1.f;
      c.positions(row, k) = flip * static_cast<float>(v) * pos_scale;
      c.log_scales(row, k) = static_cast<float>(s.scales[3 * i + k]) / 16.f - 10.f;
      c.sh_dc(row, k) = (static_cast<float>(s.colors[3 * i + k]) / 255.f - 0.5f) / kSpzColorScale;
    }
    c.opacity_logits[row] = clamped_logit(static_cast<float>(s.alphas[i]) / 255.f);
    float xyzw[4];
    spz_unpack_rotation(s.rotations + (version == 2 ? 3 : 4) * i, version, xyzw);
    // (w, x, y, z) with the RUB → RDF flip of y and z.
    c.rotations(row, 0) = xyzw[3];
    c.rotations(row, 1) = xyzw[0];
    c.rotations(row, 2) = -xyzw[1];
    c.rotations(row, 3) = -xyzw[2];
    const uint8_t* sh = s.sh ? s.sh + static_cast<size_t>(3 * dim) * i : nullptr;
    for (int k = 0; k < keep; ++k)
      for (int ch = 0; ch < 3; ++ch)
        c.sh_rest(row, 3 * k + ch) = kSpzShFlip[k] * (static_cast<float>(sh[3 * k + ch]) - 128.f) / 128.f;
  }
  return c;
}

}  // namespace

void spz_unpack_rotation(const uint8_t* p, int version, float xyzw[4]) {
  if (version == 2) {
    float sq = 0.f;
    for (int k = 0; k < 3; ++k) {
      xyzw[k] = static_cast<float>(p[k]) / 127.5f - 1.f;
      sq += xyzw[k] * xyzw[k];
    }
    xyzw[3] = std::sqrt(std::max(0.f, 1.f - sq));
    return;
  }
  constexpr float kSqrtHalf = 0.70710678118654752f;
  uint32_t comp = u32le(p);
  const int largest = static_cast<int>(comp >> 30);
  float sq = 0.f;
  for (int k = 3; k >= 0; --k) {
    if (k == largest) continue;
    const uint32_t mag = comp & 511u;
    const bool neg = (comp >> 9) & 1u;
    comp >>= 10;
    xyzw[k] = kSqrtHalf * static_cast<float>(mag) / 511.f * (neg ? -1.f : 1.f);
    sq += xyzw[k] * xyzw[k];
  }
  xyzw[largest] = std::sqrt(std::max(0.f, 1.f - sq));
}

SplatCloud read_spz(const std::filesystem::path& path, const FileBytes& bytes, SplatReadInfo* info) {
  const uint8_t* d = bytes.data.data();
  const size_t size = bytes.size;
  std::vector<uint8_t> inflated;
  const bool gzip = size >= 2 && d[0] == 0x1f && d[1] == 0x8b;
  if (gzip) {
    inflated = gunzip_spz(path, d, size);
    d = inflated.data();
  }
  const size_t sz = gzip ? inflated.size() : size;
  if (sz < 16) fail(path, "too short for an SPZ header (" + std::to_string(sz) + " bytes)");
  if (u32le(d) != kSpzMagic) fail(path, "bad magic (expected NGSP)");
  const uint32_t version = u32le(d + 4);
  const uint64_t n = u32le(d + 8);
  const int degree = d[12];
  const int frac = d[13];
  const uint8_t flags = d[14];
  if (degree > 4) fail(path, "SH degree " + std::to_string(degree) + " is not supported (0–4)");
  if (frac > 24) fail(path, "fractional bits " + std::to_string(frac) + " exceed 24");
  if (degree == 4) info->warnings.push_back("SH degree 4 coefficients dropped (SplatCloud holds degree ≤ 3)");
  if (flags & 0x2) info->warnings.push_back("SPZ extension records were skipped");
  const uint64_t dim3 = 3 * static_cast<uint64_t>(spz_sh_dim(degree));
  Streams s{};

  if (version == 2 || version == 3) {
    const uint64_t payload = spz_payload_bytes(n, static_cast<int>(version), degree);
    if (sz < 16 + payload)
      fail(path, "payload holds " + std::to_string(sz - 16) + " bytes but " + std::to_string(n) +
                     " splats need " + std::to_string(payload) + " (truncated file or lying header)");
    // Extension records (if any) sit between header and data: the data is the last `payload` bytes.
    size_t off = 16;
    if (sz > 16 + payload) {
      if (flags & 0x2)
        off = sz - static_cast<size_t>(payload);
      else
        info->warnings.push_back(std::to_string(sz - 16 - payload) + " trailing bytes after the splats");
    }
    s.positions = d + off;
    s.alphas = s.positions + 9 * n;
    s.colors = s.alphas + n;
    s.scales = s.colors + 3 * n;
    s.rotations = s.scales + 3 * n;
    s.sh = degree > 0 ? s.rotations + (version == 3 ? 4 : 3) * n : nullptr;
    return decode(s, static_cast<size_t>(n), static_cast<int>(version), degree, frac);
  }
  if (version != 4)
    fail(path, "unsupported SPZ version " + std::to_string(version) + " (supported: 2, 3, 4)");
  if (gzip) fail(path, "version 4 must not be gzip-wrapped");
  if (sz < 32) fail(path, "too short for a version 4 header");
  const size_t streams = d[15];
  const uint64_t toc = u32le(d + 16);
  const size_t want_streams = degree > 0 ? 6 : 5;
  // The Niantic writer leaves out empty streams: an empty cloud has none.
  if (streams != want_streams && !(n == 0 && streams == 0))
    fail(path, "has " + std::to_string(streams) + " streams; expected " + std::to_string(want_streams));
  if (toc < 32 || toc + 16 * streams > sz) fail(path, "table of contents lies outside the file");
  const uint64_t expected[6] = {9 * n, n, 3 * n, 3 * n, 4 * n, dim3 * n};
  uint64_t total = 0;
  for (size_t k = 0; k < streams; ++k) total += expected[k];
  if (total > kSpzMaxDecompressed)
    fail(path, "header declares " + std::to_string(n) + " splats (" + std::to_string(total) +
                   " bytes decompressed), more than the reader's cap of " +
                   std::to_string(kSpzMaxDecompressed) + " bytes");
  std::vector<std::vector<uint8_t>> data(streams);
  uint64_t off = toc + 16 * streams;
  for (size_t k = 0; k < streams; ++k) {
    const uint64_t csize = u64le(d + toc + 16 * k);
    const uint64_t usize = u64le(d + toc + 16 * k + 8);
    if (usize != expected[k])
      fail(path, "stream " + std::to_string(k) + " says " + std::to_string(usize) + " bytes; " +
                     std::to_string(n) + " splats need " + std::to_string(expected[k]));
    if (csize > sz - off)
      fail(path, "stream " + std::to_string(k) + " needs " + std::to_string(csize) + " bytes but only " +
                     std::to_string(sz - off) + " remain (truncated file)");
    if (usize > kMaxZstdRatio * csize + 1024)
      fail(path, "stream " + std::to_string(k) + " declares " + std::to_string(usize) + " bytes from " +
                     std::to_string(csize) + " compressed bytes, more than ZSTD " +
                     "can expand to (lying header or decompression bomb)");
    data[k] = unzstd(path, d + off, static_cast<size_t>(csize), usize, static_cast<int>(k));
    off += csize;
  }
  if (off < sz) info->warnings.push_back(std::to_string(sz - off) + " trailing bytes after the streams");
  if (n == 0) return decode(s, 0, 4, degree, frac);  // possibly no streams at all
  s.positions = data[0].data();
  s.alphas = data[1].data();
  s.colors = data[2].data();
  s.scales = data[3].data();
  s.rotations = data[4].data();
  s.sh = degree > 0 ? data[5].data() : nullptr;
  return decode(s, static_cast<size_t>(n), 4, degree, frac);
}

}  // namespace anamorph::splat_detail
