// Reading PLY element rows (see src/io/ply_elements.h).
#include "ply_elements.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "anamorph/core/error.h"

namespace anamorph::ply {

void ErrorPrefix::fail(const std::string& what) const { throw FormatError(text + what); }

std::string shown(std::string_view tok) {
  std::string s(tok.substr(0, 40));
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  return s;
}

bool parse_ascii_value(std::string_view tok, Type t, float* as_float, uint8_t* bytes) {
  if (t == Type::kFloat32) {
    float v;
    if (!parse_number(tok, v)) return false;
    if (as_float) *as_float = v;
    if (bytes) std::memcpy(bytes, &v, 4);
    return true;
  }
  if (t == Type::kFloat64) {
    double v;
    if (!parse_number(tok, v)) return false;
    if (as_float) *as_float = static_cast<float>(v);
    if (bytes) std::memcpy(bytes, &v, 8);
    return true;
  }
  int64_t v;
  if (!parse_number(tok, v)) return false;
  auto put = [&](auto typed, int64_t lo, int64_t hi) {
    if (v < lo || v > hi) return false;
    typed = static_cast<decltype(typed)>(v);
    if (bytes) std::memcpy(bytes, &typed, sizeof(typed));
    if (as_float) *as_float = static_cast<float>(v);
    return true;
  };
  switch (t) {
    case Type::kInt8:
      return put(int8_t{}, -128, 127);
    case Type::kUInt8:
      return put(uint8_t{}, 0, 255);
    case Type::kInt16:
      return put(int16_t{}, -32768, 32767);
    case Type::kUInt16:
      return put(uint16_t{}, 0, 65535);
    case Type::kInt32:
      return put(int32_t{}, std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max());
    case Type::kUInt32:
      return put(uint32_t{}, 0, std::numeric_limits<uint32_t>::max());
    default:
      return false;
  }
}

uint64_t min_row_bytes(const Element& e) {
  uint64_t n = 0;
  for (const auto& p : e.properties) n += type_size(p.is_list ? p.count_type : p.type);
  return n;
}

namespace {

// a·b, or the largest uint64 when it overflows (for messages).
uint64_t saturating_product(uint64_t a, uint64_t b) {
  return b != 0 && a > std::numeric_limits<uint64_t>::max() / b ? std::numeric_limits<uint64_t>::max()
                                                                : a * b;
}

}  // namespace

void check_binary_rows_fit(const Element& e, uint64_t avail, const ErrorPrefix& err) {
  const uint64_t row = min_row_bytes(e);
  if (row == 0 || e.count <= avail / row) return;
  err.fail("the header announces " + std::to_string(e.count) + " '" + e.name + "' rows of " +
           (e.has_lists() ? "at least " : "") + std::to_string(row) + " bytes (" +
           std::to_string(saturating_product(e.count, row)) + " bytes) but only " + std::to_string(avail) +
           " bytes follow (truncated file or lying header)");
}

void check_ascii_rows_fit(const Element& e, uint64_t avail, const ErrorPrefix& err) {
  const uint64_t values = e.properties.size();
  if (values == 0 || e.count <= (avail + 1) / (2 * values)) return;
  err.fail("the header announces " + std::to_string(e.count) + " '" + e.name + "' rows of " +
           std::to_string(values) + " values (at least " +
           std::to_string(saturating_product(e.count, 2 * values)) + " bytes of text) but only " +
           std::to_string(avail) + " bytes follow (truncated file or lying header)");
}

}  // namespace anamorph::ply
