// Fuzz target: the PLY element reader that the splat and mesh readers share (src/io/ply_elements.h),
// in memory: the header, then every element's rows in file order, ASCII or binary, every scalar and
// every list entry read. Whatever the bytes: a FormatError, or every read stayed inside the data
// (ASan checks the reads; the walk's end offset is checked here). The corpus is the splat_ply and
// mesh PLY seeds (3DGS rows, vertices with faces, both byte orders and ASCII).
#include <string>

#include "fuzz_util.h"
#include "ply_elements.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  fuzz::expect_clean("ply_elements", [&] {
    const ply::Header h = ply::parse_header(data, size, "fuzz.ply");
    const ply::ErrorPrefix err{"PLY file 'fuzz.ply': "};
    double sum = 0;  // every value read, so that no read is optimised away
    if (h.encoding == PlyEncoding::kAscii) {
      ply::AsciiCursor cur{reinterpret_cast<const char*>(data) + h.body_offset,
                           reinterpret_cast<const char*>(data) + size};
      for (const ply::Element& e : h.elements)
        ply::read_ascii_rows(
            e, cur, err,
            [&](uint64_t, size_t i, std::string_view tok) {
              float v = 0;
              if (ply::parse_ascii_value(tok, e.properties[i].type, &v, nullptr)) sum += v;
            },
            [&](uint64_t, size_t, const std::vector<std::string_view>& entries) {
              sum += static_cast<double>(entries.size());
            });
      volatile double sink = sum;
      (void)sink;
      return;
    }
    const bool swap = (h.encoding == PlyEncoding::kBinaryBigEndian) == ply::host_is_little_endian();
    size_t off = h.body_offset;
    for (const ply::Element& e : h.elements) {
      off = ply::read_binary_rows(
          e, data, size, off, swap, err,
          [&](uint64_t, size_t i, const uint8_t* p) {
            sum += ply::read_as_double(p, e.properties[i].type, swap);
          },
          [&](uint64_t, size_t i, uint64_t n, const uint8_t* p) {
            const ply::Type t = e.properties[i].type;
            if (n > 0)
              sum += ply::read_as_double(p + (n - 1) * ply::type_size(t), t, swap);  // the last entry
          });
      if (off > size) fuzz::fail("ply_elements", "the walk ended past the data");
    }
    volatile double sink = sum;  // keeps the reads
    (void)sink;
  });
  return 0;
}
