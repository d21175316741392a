// PLY header parsing and binary element extents (see src/io/ply_header.h; rows: ply_elements.h).
#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <limits>

#include "anamorph/core/error.h"
#include "ply_elements.h"
#include "ply_header.h"

namespace anamorph::ply {

namespace {

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw FormatError("PLY file '" + path.string() + "': " + what);
}

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

// The line as messages show it: non-printable bytes as '?', at most 80 characters.
std::string printable(std::string_view line) {
  std::string s(line.substr(0, 80));
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  if (line.size() > 80) s += "...";
  return s;
}

// An element that declares rows but nothing in them would make row walks spin for nothing.
void check_element_done(const Header& h, const std::filesystem::path& path) {
  if (h.elements.empty()) return;
  const Element& e = h.elements.back();
  if (e.count > 0 && e.properties.empty())
    fail(path, "element '" + e.name + "' declares " + std::to_string(e.count) + " rows but no properties" +
                   h.where(e.line));
}

template <typename T>
T load(const uint8_t* p, bool swap) {
  T v;
  if (!swap) {
    std::memcpy(&v, p, sizeof(T));
  } else {
    uint8_t b[sizeof(T)];
    for (size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

}  // namespace

size_t type_size(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUInt8:
      return 1;
    case Type::kInt16:
    case Type::kUInt16:
      return 2;
    case Type::kInt32:
    case Type::kUInt32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 0;
}

std::optional<Type> parse_type(std::string_view n) {
  if (n == "char" || n == "int8") return Type::kInt8;
  if (n == "uchar" || n == "uint8") return Type::kUInt8;
  if (n == "short" || n == "int16") return Type::kInt16;
  if (n == "ushort" || n == "uint16") return Type::kUInt16;
  if (n == "int" || n == "int32") return Type::kInt32;
  if (n == "uint" || n == "uint32") return Type::kUInt32;
  if (n == "float" || n == "float32") return Type::kFloat32;
  if (n == "double" || n == "float64") return Type::kFloat64;
  return std::nullopt;
}

bool host_is_little_endian() { return std::endian::native == std::endian::little; }

bool Element::has_lists() const {
  return std::any_of(properties.begin(), properties.end(), [](const Property& p) { return p.is_list; });
}

size_t Element::row_bytes() const {
  size_t n = 0;
  for (const auto& p : properties) n += type_size(p.type);
  return n;
}

int Element::find(std::string_view property) const {
  for (size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == property) return static_cast<int>(i);
  return -1;
}

std::string Header::where(int line) const {
  if (line < 1 || static_cast<size_t>(line) > lines.size()) return {};
  return " (header line " + std::to_string(line) + ": '" + lines[static_cast<size_t>(line) - 1] + "')";
}

int Header::find(std::string_view element) const {
  for (size_t i = 0; i < elements.size(); ++i)
    if (elements[i].name == element) return static_cast<int>(i);
  return -1;
}

bool has_ply_magic(const uint8_t* data, size_t size) {
  return size >= 4 && data[0] == 'p' && data[1] == 'l' && data[2] == 'y' &&
         (data[3] == '\n' || (data[3] == '\r' && size >= 5 && data[4] == '\n'));
}

Header parse_header(const uint8_t* data, size_t size, const std::filesystem::path& path) {
  if (!has_ply_magic(data, size)) fail(path, "does not start with the 'ply' magic line");
  const std::string_view text(reinterpret_cast<const char*>(data), std::min(size, kMaxHeaderBytes));
  Header h;
  bool have_format = false;
  size_t pos = 0;
  int line_no = 0;
  while (true) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos)
      fail(path, size > kMaxHeaderBytes ? "no 'end_header' within the first 1 MiB (header line " +
                                              std::to_string(line_no + 1) + " and on)"
                                        : "header ends without 'end_header' (truncated file?)");
    std::string_view line = text.substr(pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl + 1;
    ++line_no;
    h.lines.push_back(printable(line));
    if (line_no == 1) continue;  // "ply"
    const auto w = split_words(line);
    if (w.empty()) continue;
    const std::string where = h.where(line_no);
    if (w[0] == "end_header") break;
    if (w[0] == "comment" || w[0] == "obj_info") {
      h.comments.emplace_back(line);
      continue;
    }
    if (w[0] == "format") {
      if (have_format) fail(path, "second format line" + where);
      if (w.size() < 2) fail(path, "format line without a format" + where);
      if (w[1] == "ascii")
        h.encoding = PlyEncoding::kAscii;
      else if (w[1] == "binary_little_endian")
        h.encoding = PlyEncoding::kBinaryLittleEndian;
      else if (w[1] == "binary_big_endian")
        h.encoding = PlyEncoding::kBinaryBigEndian;
      else
        fail(path, "unknown format '" + printable(w[1]) + "'" + where);
      have_format = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) fail(path, "malformed element line" + where);
      check_element_done(h, path);
      Element e;
      e.name = std::string(w[1]);
      e.line = line_no;
      const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size())
        fail(path,
             "element '" + printable(e.name) + "' has an invalid count '" + printable(w[2]) + "'" + where);
      if (h.find(e.name) >= 0) fail(path, "element '" + printable(e.name) + "' is declared twice" + where);
      h.elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (h.elements.empty()) fail(path, "property before any element" + where);
      Property p;
      p.line = line_no;
      if (w.size() == 5 && w[1] == "list") {
        p.is_list = true;
        const auto ct = parse_type(w[2]);
        const auto it = parse_type(w[3]);
        if (!ct || ct == Type::kFloat32 || ct == Type::kFloat64)
          fail(path, "unsupported list count type '" + printable(w[2]) + "'" + where);
        if (!it) fail(path, "unsupported property type '" + printable(w[3]) + "'" + where);
        p.count_type = *ct;
        p.count_type_text = std::string(w[2]);
        p.type = *it;
        p.type_text = std::string(w[3]);
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        const auto t = parse_type(w[1]);
        if (!t)
          fail(path, "unsupported property type '" + printable(w[1]) + "' for property '" + printable(w[2]) +
                         "'" + where);
        p.type = *t;
        p.type_text = std::string(w[1]);
        p.name = std::string(w[2]);
      } else {
        fail(path, "malformed property line" + where);
      }
      Element& e = h.elements.back();
      if (e.find(p.name) >= 0)
        fail(path, "property '" + printable(p.name) + "' of element '" + printable(e.name) +
                       "' appears twice" + where);
      e.properties.push_back(std::move(p));
    } else {
      fail(path, "unknown header keyword '" + printable(w[0]) + "'" + where);
    }
  }
  if (!have_format) fail(path, "header has no format line");
  check_element_done(h, path);
  h.body_offset = pos;
  return h;
}

double read_as_double(const uint8_t* p, Type t, bool swap) {
  switch (t) {
    case Type::kInt8:
      return static_cast<int8_t>(p[0]);
    case Type::kUInt8:
      return p[0];
    case Type::kInt16:
      return load<int16_t>(p, swap);
    case Type::kUInt16:
      return load<uint16_t>(p, swap);
    case Type::kInt32:
      return load<int32_t>(p, swap);
    case Type::kUInt32:
      return load<uint32_t>(p, swap);
    case Type::kFloat32:
      return load<float>(p, swap);
    case Type::kFloat64:
      return load<double>(p, swap);
  }
  return 0.0;
}

uint64_t read_as_count(const uint8_t* p, Type t, bool swap) {
  switch (t) {
    case Type::kInt8:
      return static_cast<uint64_t>(std::max<int>(0, static_cast<int8_t>(p[0])));
    case Type::kUInt8:
      return p[0];
    case Type::kInt16:
      return static_cast<uint64_t>(std::max<int>(0, load<int16_t>(p, swap)));
    case Type::kUInt16:
      return load<uint16_t>(p, swap);
    case Type::kInt32:
      return static_cast<uint64_t>(std::max<int32_t>(0, load<int32_t>(p, swap)));
    case Type::kUInt32:
      return load<uint32_t>(p, swap);
    default:
      return 0;
  }
}

size_t binary_element_end(const Header& h, size_t e, const uint8_t* data, size_t size, size_t begin,
                          const std::filesystem::path& path) {
  const Element& el = h.elements[e];
  const ErrorPrefix err{"PLY file '" + path.string() + "': "};
  if (!el.has_lists()) {  // fixed rows: the count against the size, without touching the data
    check_binary_rows_fit(el, begin <= size ? size - begin : 0, err);
    return begin + static_cast<size_t>(el.count * el.row_bytes());
  }
  const bool swap = (h.encoding == PlyEncoding::kBinaryBigEndian) == host_is_little_endian();
  return read_binary_rows(
      el, data, size, begin, swap, err, [](uint64_t, size_t, const uint8_t*) {},
      [](uint64_t, size_t, uint64_t, const uint8_t*) {});
}

}  // namespace anamorph::ply
