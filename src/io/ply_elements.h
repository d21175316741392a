// Internal to anamorph::io: the one reader of PLY element rows, behind the splat readers (3DGS and
// compressed PLY) and the mesh reader; the header is ply_header.h. It has the ASCII tokenizer and
// the walks over one element's rows, ASCII and binary (either byte order), properties by index with
// their types, list properties (faces) included. Every count is checked against the bytes left
// before a caller allocates for it, and every read against the data, so a lying header is a
// FormatError, never a large allocation, a read out of bounds or a long loop.
//
// The walks call back per value and are templates so that the callbacks inline: the per-value cost
// is the read itself. The 3DGS reader's binary vertex rows (fixed layout, the hot path) are decoded
// by its own copy plan from the offsets that Element::row_bytes gives; their count is checked by
// binary_element_end (ply_header.h), which walks elements with lists through read_binary_rows.
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "ply_header.h"

namespace anamorph::ply {

// How a reader's errors start ("cannot read mesh 'a.ply': ", "splat PLY 'b.ply': "); fail throws
// FormatError(text + what).
struct ErrorPrefix {
  std::string text;
  [[noreturn]] void fail(const std::string& what) const;
};

// The ASCII body: whitespace-separated tokens (space, tab, CR, LF).
struct AsciiCursor {
  const char* p;
  const char* end;
  // The next token, or an empty view at the end of the data.
  std::string_view next() {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')) ++p;
    const char* b = p;
    while (p < end && *p != ' ' && *p != '\t' && *p != '\n' && *p != '\r') ++p;
    return {b, static_cast<size_t>(p - b)};
  }
  uint64_t remaining() const { return static_cast<uint64_t>(end - p); }
};

// The whole token as a number of type T (an optional leading '+'; from_chars otherwise).
template <typename T>
bool parse_number(std::string_view tok, T& out) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b < e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e;
}

// A token as messages show it: at most 40 characters, non-printable bytes as '?'.
std::string shown(std::string_view tok);

// One ASCII value of PLY type t: writes its float value to *as_float and its host-order bytes (of
// type t) to bytes, each when non-null. False for a token that is not a number of that type
// (integers out of the type's range included).
bool parse_ascii_value(std::string_view tok, Type t, float* as_float, uint8_t* bytes);

// The fewest bytes a binary row of e can take (lists empty).
uint64_t min_row_bytes(const Element& e);

// FormatError unless e.count rows can fit in `avail` bytes: binary rows of min_row_bytes each, ASCII
// rows of two characters per value (a digit and a separator). The message names the counts.
void check_binary_rows_fit(const Element& e, uint64_t avail, const ErrorPrefix& err);
void check_ascii_rows_fit(const Element& e, uint64_t avail, const ErrorPrefix& err);

// Walks element e's binary rows starting at data + off (data holds `size` bytes) in file order,
// `swap` when the file's byte order is not the host's. For row r and property i:
// scalar(r, i, p) with p at the value's bytes; list(r, i, n, p) with p at the first of its n entries
// (each type_size(property.type) bytes). Checks the rows' fit first (check_binary_rows_fit) and every
// read; returns the offset after the element.
template <typename Scalar, typename List>
size_t read_binary_rows(const Element& e, const uint8_t* data, size_t size, size_t off, bool swap,
                        const ErrorPrefix& err, Scalar&& scalar, List&& list) {
  if (off > size) off = size;
  check_binary_rows_fit(e, size - off, err);
  const auto truncated = [&](uint64_t r) {
    err.fail("element '" + e.name + "' is truncated at row " + std::to_string(r) + " of " +
             std::to_string(e.count));
  };
  for (uint64_t r = 0; r < e.count; ++r) {
    for (size_t i = 0; i < e.properties.size(); ++i) {
      const Property& p = e.properties[i];
      const size_t ts = type_size(p.type);
      if (!p.is_list) {
        if (ts > size - off) truncated(r);
        scalar(r, i, data + off);
        off += ts;
        continue;
      }
      const size_t cs = type_size(p.count_type);
      if (cs > size - off) truncated(r);
      const uint64_t n = read_as_count(data + off, p.count_type, swap);
      off += cs;
      if (n > (size - off) / ts)
        err.fail("element '" + e.name + "' row " + std::to_string(r) + " declares " + std::to_string(n) +
                 " entries but the file ends first (truncated file?)");
      list(r, i, n, data + off);
      off += static_cast<size_t>(n) * ts;
    }
  }
  return off;
}

// Walks element e's ASCII rows from the cursor: scalar(r, i, tok) per scalar value, list(r, i,
// tokens) per list with its entries' tokens (a std::vector<std::string_view>, reused). Checks the
// rows' fit first (check_ascii_rows_fit); FormatError for the data ending inside the element or a
// list count that is not a whole number.
template <typename Scalar, typename List>
void read_ascii_rows(const Element& e, AsciiCursor& cur, const ErrorPrefix& err, Scalar&& scalar,
                     List&& list) {
  check_ascii_rows_fit(e, cur.remaining(), err);
  std::vector<std::string_view> entries;
  const auto need = [&](uint64_t r) {
    const std::string_view tok = cur.next();
    if (tok.empty())
      err.fail("ASCII body ends inside element '" + e.name + "' at row " + std::to_string(r) + " of " +
               std::to_string(e.count) + " (truncated file or lying header)");
    return tok;
  };
  for (uint64_t r = 0; r < e.count; ++r) {
    for (size_t i = 0; i < e.properties.size(); ++i) {
      const Property& p = e.properties[i];
      if (!p.is_list) {
        scalar(r, i, need(r));
        continue;
      }
      const std::string_view count = need(r);
      uint64_t n = 0;
      if (!parse_number(count, n))
        err.fail("invalid list count '" + shown(count) + "' for '" + p.name + "' of element '" + e.name +
                 "' at row " + std::to_string(r));
      entries.clear();
      for (uint64_t k = 0; k < n; ++k)
        entries.push_back(need(r));  // each entry holds ≥ 2 bytes: n is bounded
      list(r, i, entries);
    }
  }
}

}  // namespace anamorph::ply
