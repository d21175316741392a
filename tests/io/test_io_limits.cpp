// Resource limits of the readers: headers that declare more than the file can hold, endless header
// lines, headers without end_header, and decompression bombs in .spz are clear FormatErrors, found
// before anything large is allocated (checked by the error, the time taken and the bytes read).
// The files are generated here.
#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <chrono>
#include <fstream>
#include <random>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "test_expect.h"
#include "test_splat_util.h"

namespace fs = std::filesystem;
using namespace anamorph;
using anamorph::test::contains;
using anamorph::test::message_of;

namespace {

// Bytes this process has read through read(2) so far (-1 where /proc/self/io is unavailable).
long long bytes_read_so_far() {
  std::ifstream in("/proc/self/io");
  std::string key;
  long long value = -1;
  while (in >> key >> value)
    if (key == "rchar:") return value;
  return -1;
}

std::string splat_header(const std::string& format, const std::string& count) {
  std::string h = "ply\nformat " + format + " 1.0\nelement vertex " + count + "\n";
  for (const char* p : {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
                        "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    h += std::string("property float ") + p + "\n";
  return h + "end_header\n";
}

std::string gzip(const std::string& raw) {
  z_stream zs{};
  deflateInit2(&zs, 9, Z_DEFLATED, 16 + MAX_WBITS, 9, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&zs, raw.size()) + 64, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
  zs.avail_in = static_cast<uInt>(raw.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

std::string spz_header(uint32_t version, uint32_t n, int degree) {
  std::string h;
  test::put_le<uint32_t>(h, 0x5053474e);
  test::put_le<uint32_t>(h, version);
  test::put_le<uint32_t>(h, n);
  h += static_cast<char>(degree);
  h += static_cast<char>(12);
  h += '\0';
  h += '\0';
  return h;
}

class IoLimits : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anamorph_io_limits_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& bytes) {
    test::write_all(dir_ / name, bytes);
    return dir_ / name;
  }
  // The FormatError of load_model, which must come quickly (no allocation of what the file declares).
  std::string refused(const fs::path& p) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string m = message_of<FormatError>([&] { load_model(p); });
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(s, 2.0) << p << " took " << s << " s to refuse";
    return m;
  }
  fs::path dir_;
};

}  // namespace

TEST_F(IoLimits, FourBillionSplatsAreRefusedBeforeAllocating) {
  const std::string row(14 * 4, '\0');
  for (const char* format : {"binary_little_endian", "binary_big_endian", "ascii"}) {
    const std::string body =
        std::string(format) == "ascii" ? std::string("0 0 0 0 0 0 0 0 0 0 0 1 0 0 0\n") : row + row;
    const std::string m = refused(write("big.ply", splat_header(format, "4000000000") + body));
    EXPECT_TRUE(contains(m, "4000000000") && contains(m, "big.ply")) << format << ": " << m;
  }
  // .splat: the count comes from the size, which must be a multiple of 32.
  const std::string m = refused(write("x.splat", std::string(32 * 2 + 1, '\0')));
  EXPECT_TRUE(contains(m, "multiple of 32")) << m;
}

TEST_F(IoLimits, FourBillionMeshVerticesOrFacesAreRefused) {
  const std::string v =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n" +
      std::string(64, '\0');
  std::string m = refused(write("v.ply", v));
  EXPECT_TRUE(contains(m, "4000000000")) << m;
  const std::string f =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4000000000\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  m = refused(write("f.ply", f));
  EXPECT_TRUE(contains(m, "4000000000")) << m;
}

TEST_F(IoLimits, EndlessHeaderLineAndMissingEndHeader) {
  // A 64 MiB comment line: refused after reading about 1 MiB, not 64.
  std::string huge = "ply\nformat binary_little_endian 1.0\ncomment " + std::string(64 << 20, 'a') + "\n";
  const std::string rest = splat_header("binary_little_endian", "1");
  huge += rest.substr(rest.find("element"));
  const fs::path p = write("line.ply", huge);
  huge.clear();
  huge.shrink_to_fit();
  const long long before = bytes_read_so_far();
  std::string m = refused(p);
  const long long after = bytes_read_so_far();
  EXPECT_TRUE(contains(m, "1 MiB")) << m;
  if (before >= 0) {
    EXPECT_LT(after - before, 4ll << 20) << "bytes read to refuse a 64 MiB header line";
  }
  m = message_of<FormatError>([&] { read_meshes(p); });
  EXPECT_TRUE(contains(m, "1 MiB")) << m;
  m = message_of<FormatError>([&] { read_splats(p); });
  EXPECT_TRUE(contains(m, "1 MiB")) << m;
  // Comment lines without end: 2 MiB of header.
  std::string lines = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n";
  while (lines.size() < (2u << 20)) lines += "comment no end in sight\n";
  m = refused(write("noend.ply", lines));
  EXPECT_TRUE(contains(m, "end_header")) << m;
}

TEST_F(IoLimits, SpzGzipBombsStopAtTheDeclaredSize) {
  // The header declares 4·10⁹ splats: more than 1 KiB of gzip can ever inflate to.
  std::string m = refused(write("n.spz", gzip(spz_header(3, 4000000000u, 0) + std::string(1000, '\0'))));
  EXPECT_TRUE(contains(m, "4000000000") && contains(m, "cannot hold")) << m;
  // An honest header (10 splats) followed by 64 MiB of zeros (a 64 KiB file): stopped as soon as
  // the output passes what 10 splats and the extension allowance need.
  const size_t payload = 10 * (9 + 1 + 3 + 3 + 4);
  const fs::path bomb =
      write("bomb.spz", gzip(spz_header(3, 10, 0) + std::string(payload + (64u << 20), '\0')));
  m = refused(bomb);
  EXPECT_TRUE(contains(m, "decompresses to more than")) << m;
  // 70 million splats of degree 3 (4.5 GB) from 5 MB of incompressible data: within deflate's ratio,
  // but over the reader's absolute cap.
  std::string noise = spz_header(3, 70000000, 3);
  std::mt19937 rng(1);
  while (noise.size() < (5u << 20)) noise += static_cast<char>(rng() & 0xff);
  m = refused(write("cap.spz", gzip(noise)));
  EXPECT_TRUE(contains(m, "70000000") && contains(m, "cap")) << m;
}

TEST_F(IoLimits, SpzZstdStreamsCannotClaimMoreThanTheyHold) {
  // Version 4: the table of contents says 9·n bytes for the positions stream, from 20 bytes.
  auto v4 = [&](uint32_t n, uint64_t csize_claim) {
    std::string h = spz_header(4, n, 0);
    h[15] = 5;
    test::put_le<uint32_t>(h, 32);
    h.resize(32, '\0');
    const std::string one(16, '\0');
    std::string z(ZSTD_compressBound(one.size()), '\0');
    z.resize(ZSTD_compress(z.data(), z.size(), one.data(), one.size(), 3));
    const uint64_t sizes[5] = {9ull * n, n, 3ull * n, 3ull * n, 4ull * n};
    std::string toc;
    for (uint64_t s : sizes) test::put_le<uint64_t>(toc, csize_claim), test::put_le<uint64_t>(toc, s);
    std::string body;
    for (int k = 0; k < 5; ++k)
      body += z + std::string(csize_claim > z.size() ? csize_claim - z.size() : 0, '\0');
    return h + toc + body;
  };
  std::string m = refused(write("z.spz", v4(100000000, 20)));
  EXPECT_TRUE(contains(m, "more than ZSTD can expand to") || contains(m, "cap")) << m;
  m = refused(write("zn.spz", v4(4000000000u, 20)));
  EXPECT_TRUE(contains(m, "4000000000") && contains(m, "cap")) << m;
}
