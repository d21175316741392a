// Internal to anamorph::io: the PLY header (format, elements, properties) and the byte layout of
// binary element data. Shared by the splat readers (standard and compressed PLY), is_splat_ply and
// the mesh reader; the element rows are read by ply_elements.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "anamorph/io/splat_io.h"

namespace anamorph::ply {

enum class Type : uint8_t { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

size_t type_size(Type t);
// Accepts both spellings of the PLY spec: char/int8, uchar/uint8, short/int16, ushort/uint16,
// int/int32, uint/uint32, float/float32, double/float64.
std::optional<Type> parse_type(std::string_view name);

// Headers longer than this are refused (a header is a few KiB; this bounds what a reader holds).
constexpr size_t kMaxHeaderBytes = size_t{1} << 20;

struct Property {
  std::string name;
  int line = 0;           // header line it was declared on (1-based, the magic is line 1)
  std::string type_text;  // the type as the file spelled it (kept for writing extras back)
  Type type = Type::kFloat32;
  bool is_list = false;
  Type count_type = Type::kUInt8;  // lists only
  std::string count_type_text;     // lists only: as the file spelled it
};

struct Element {
  std::string name;
  int line = 0;
  uint64_t count = 0;
  std::vector<Property> properties;

  bool has_lists() const;
  // Bytes per row when no property is a list.
  size_t row_bytes() const;
  // Index of the property with that name, or -1.
  int find(std::string_view property) const;
};

struct Header {
  PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian;
  std::vector<Element> elements;
  size_t body_offset = 0;             // first byte after "end_header\n"
  std::vector<std::string> lines;     // the header's lines, printable (for messages)
  std::vector<std::string> comments;  // its comment and obj_info lines, verbatim (keyword included)

  int find(std::string_view element) const;  // index or -1
  // " (header line N: 'text')" for messages about what line N declared.
  std::string where(int line) const;
};

// Parses the header at the start of data (which may hold more than the header). Throws FormatError
// naming `path` and the line (number and text) when the text is not a PLY header or is malformed
// (unknown keyword or type, bad count, property before any element, an element or property declared
// twice, missing end_header, more than kMaxHeaderBytes, ...).
Header parse_header(const uint8_t* data, size_t size, const std::filesystem::path& path);

// True when the bytes start like a PLY file ("ply" then a line break).
bool has_ply_magic(const uint8_t* data, size_t size);

// End offset of element `e` in a binary body starting at `begin` (absolute offsets into data).
// Fixed-size rows are checked against the size without touching the data; rows with lists are
// walked. Throws FormatError naming the expected and available sizes when the data is too short.
size_t binary_element_end(const Header& h, size_t e, const uint8_t* data, size_t size, size_t begin,
                          const std::filesystem::path& path);

// Reads a scalar of type t from p (file byte order swapped when `swap`) as double/uint64.
double read_as_double(const uint8_t* p, Type t, bool swap);
uint64_t read_as_count(const uint8_t* p, Type t, bool swap);

bool host_is_little_endian();

}  // namespace anamorph::ply
