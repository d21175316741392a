// PLY elements kept beside the splats (see src/io/ply_extra_elements.h).
#include "ply_extra_elements.h"

#include <algorithm>
#include <charconv>
#include <cstring>
#include <vector>

#include "anamorph/core/error.h"

namespace anamorph::ply {

namespace {

void append_bytes(std::vector<uint8_t>& out, const uint8_t* p, size_t n, bool swap) {
  const size_t at = out.size();
  out.insert(out.end(), p, p + n);
  if (swap) std::reverse(out.begin() + static_cast<std::ptrdiff_t>(at), out.end());
}

void store_count(std::vector<uint8_t>& out, uint64_t n, Type t) {
  auto put = [&](auto v) {
    v = static_cast<decltype(v)>(n);
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(v));
  };
  switch (t) {
    case Type::kInt8:
      return put(int8_t{});
    case Type::kUInt8:
      return put(uint8_t{});
    case Type::kInt16:
      return put(int16_t{});
    case Type::kUInt16:
      return put(uint16_t{});
    case Type::kInt32:
      return put(int32_t{});
    default:
      return put(uint32_t{});
  }
}

void declare(const Element& e, ExtraElement& out) {
  out.name = e.name;
  out.count = e.count;
  out.properties.clear();
  out.bytes.clear();
  for (const Property& p : e.properties) {
    ExtraElement::Property q;
    q.name = p.name;
    q.type = p.type_text;
    if (p.is_list) q.count_type = p.count_type_text;
    out.properties.push_back(std::move(q));
  }
}

// The parsed layout of a kept element: per property, its value type and (lists) its count type.
struct Layout {
  Type type;
  bool is_list;
  Type count_type;
};

std::vector<Layout> layout_of(const ExtraElement& x, const std::string& where) {
  std::vector<Layout> out;
  for (const auto& p : x.properties) {
    const auto t = parse_type(p.type);
    if (!t) throw InputError(where + "property '" + p.name + "' has unknown type '" + p.type + "'");
    Layout l{*t, !p.count_type.empty(), Type::kUInt8};
    if (l.is_list) {
      const auto c = parse_type(p.count_type);
      if (!c || *c == Type::kFloat32 || *c == Type::kFloat64)
        throw InputError(where + "list property '" + p.name + "' has count type '" + p.count_type + "'");
      l.count_type = *c;
    }
    out.push_back(l);
  }
  return out;
}

// Walks x's rows: value(p, type) for every scalar and list entry, count(p, type, n) before a list's
// entries. Returns false when the bytes end early or hold more than x.count rows.
template <typename Value, typename Count>
bool walk(const ExtraElement& x, const std::vector<Layout>& layout, Value&& value, Count&& count) {
  const uint8_t* p = x.bytes.data();
  const uint8_t* end = p + x.bytes.size();
  for (uint64_t r = 0; r < x.count; ++r) {
    for (const Layout& l : layout) {
      const size_t ts = type_size(l.type);
      uint64_t n = 1;
      if (l.is_list) {
        const size_t cs = type_size(l.count_type);
        if (static_cast<size_t>(end - p) < cs) return false;
        n = read_as_count(p, l.count_type, false);
        count(p, l.count_type, n);
        p += cs;
      }
      if (n > static_cast<uint64_t>(end - p) / ts) return false;
      for (uint64_t k = 0; k < n; ++k, p += ts) value(p, l.type);
    }
    if (layout.empty()) break;
  }
  return p == end;
}

bool is_word(const std::string& s) { return !s.empty() && s.find_first_of(" \t\r\n") == std::string::npos; }

}  // namespace

size_t read_extra_element_binary(const Element& e, const uint8_t* data, size_t size, size_t off, bool swap,
                                 const ErrorPrefix& err, ExtraElement& out) {
  declare(e, out);
  return read_binary_rows(
      e, data, size, off, swap, err,
      [&](uint64_t, size_t i, const uint8_t* p) {
        append_bytes(out.bytes, p, type_size(e.properties[i].type), swap);
      },
      [&](uint64_t, size_t i, uint64_t n, const uint8_t* p) {
        const Property& q = e.properties[i];
        append_bytes(out.bytes, p - type_size(q.count_type), type_size(q.count_type), swap);
        const size_t ts = type_size(q.type);
        for (uint64_t k = 0; k < n; ++k) append_bytes(out.bytes, p + k * ts, ts, swap);
      });
}

void read_extra_element_ascii(const Element& e, AsciiCursor& cur, const ErrorPrefix& err, ExtraElement& out) {
  declare(e, out);
  uint8_t buf[8];
  const auto value = [&](uint64_t r, const Property& q, std::string_view tok) {
    if (!parse_ascii_value(tok, q.type, nullptr, buf))
      err.fail("invalid value '" + shown(tok) + "' for property '" + q.name + "' of element '" + e.name +
               "' at row " + std::to_string(r));
    out.bytes.insert(out.bytes.end(), buf, buf + type_size(q.type));
  };
  read_ascii_rows(
      e, cur, err, [&](uint64_t r, size_t i, std::string_view tok) { value(r, e.properties[i], tok); },
      [&](uint64_t r, size_t i, const std::vector<std::string_view>& entries) {
        const Property& q = e.properties[i];
        uint8_t count[4];
        if (!parse_ascii_value(std::to_string(entries.size()), q.count_type, nullptr, count))
          err.fail("list '" + q.name + "' of element '" + e.name + "' at row " + std::to_string(r) + " has " +
                   std::to_string(entries.size()) + " entries, more than its count type '" +
                   q.count_type_text + "' holds");
        store_count(out.bytes, entries.size(), q.count_type);
        for (const std::string_view tok : entries) value(r, q, tok);
      });
}

void check_extra_element(const std::filesystem::path& path, const ExtraElement& x) {
  const std::string where = "cannot write '" + path.string() + "': element '" + x.name + "': ";
  if (!is_word(x.name) || x.name == "vertex")
    throw InputError("cannot write '" + path.string() + "': extra element name '" + x.name +
                     "' is empty, has spaces or is 'vertex'");
  for (size_t i = 0; i < x.properties.size(); ++i) {
    if (!is_word(x.properties[i].name))
      throw InputError(where + "property name '" + x.properties[i].name + "' is empty or has spaces");
    for (size_t j = 0; j < i; ++j)
      if (x.properties[j].name == x.properties[i].name)
        throw InputError(where + "property '" + x.properties[i].name + "' appears twice");
  }
  if (x.count > 0 && x.properties.empty()) throw InputError(where + "rows but no properties");
  const std::vector<Layout> layout = layout_of(x, where);
  if (!walk(
          x, layout, [](const uint8_t*, Type) {}, [](const uint8_t*, Type, uint64_t) {}))
    throw InputError(where + "its " + std::to_string(x.bytes.size()) + " bytes do not hold exactly " +
                     std::to_string(x.count) + " rows");
}

std::string extra_element_header(const ExtraElement& x) {
  std::string h = "element " + x.name + " " + std::to_string(x.count) + "\n";
  for (const auto& p : x.properties) {
    if (p.count_type.empty())
      h += "property " + p.type + " " + p.name + "\n";
    else
      h += "property list " + p.count_type + " " + p.type + " " + p.name + "\n";
  }
  return h;
}

void append_extra_element_binary(std::string& out, const ExtraElement& x, bool swap) {
  if (!swap) {
    out.append(reinterpret_cast<const char*>(x.bytes.data()), x.bytes.size());
    return;
  }
  const std::vector<Layout> layout = layout_of(x, "");
  const auto put = [&](const uint8_t* p, Type t) {
    const size_t n = type_size(t);
    for (size_t k = 0; k < n; ++k) out += static_cast<char>(p[n - 1 - k]);
  };
  walk(x, layout, put, [&](const uint8_t* p, Type t, uint64_t) { put(p, t); });
}

void append_extra_element_ascii(std::string& out, const ExtraElement& x) {
  const std::vector<Layout> layout = layout_of(x, "");
  // One line per row: a row ends after its last property's last value.
  const uint8_t* p = x.bytes.data();
  for (uint64_t r = 0; r < x.count && !layout.empty(); ++r) {
    bool first = true;
    const auto sep = [&] {
      if (!first) out += ' ';
      first = false;
    };
    for (const Layout& l : layout) {
      const size_t ts = type_size(l.type);
      uint64_t n = 1;
      if (l.is_list) {
        n = read_as_count(p, l.count_type, false);
        sep();
        out += std::to_string(n);
        p += type_size(l.count_type);
      }
      for (uint64_t k = 0; k < n; ++k, p += ts) {
        sep();
        append_ascii_value(out, p, l.type);
      }
    }
    out += '\n';
  }
}

void append_ascii_value(std::string& out, const uint8_t* p, Type t) {
  char buf[40];
  std::to_chars_result r{};
  auto as = [&](auto v) {
    std::memcpy(&v, p, sizeof(v));
    r = std::to_chars(buf, buf + sizeof(buf), v);  // floats: the shortest round-trip form
  };
  switch (t) {
    case Type::kInt8:
      as(int8_t{});
      break;
    case Type::kUInt8:
      as(uint8_t{});
      break;
    case Type::kInt16:
      as(int16_t{});
      break;
    case Type::kUInt16:
      as(uint16_t{});
      break;
    case Type::kInt32:
      as(int32_t{});
      break;
    case Type::kUInt32:
      as(uint32_t{});
      break;
    case Type::kFloat32:
      as(float{});
      break;
    case Type::kFloat64:
      as(double{});
      break;
  }
  out.append(buf, r.ptr);
}

}  // namespace anamorph::ply
