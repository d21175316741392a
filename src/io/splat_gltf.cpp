// Gaussian splats in glTF 2.0 with KHR_gaussian_splatting: our own GLB container code and nlohmann-json
// (no third-party glTF loader), so that the splat attributes are read exactly as stored.
//
// Layout written (one POINTS primitive; the names and encodings splat-transform 3.10 writes):
//   POSITION                                   VEC3 float, min/max
//   COLOR_0                                    VEC4 unsigned byte normalised: DC colour + 0.5, sigmoid alpha
//   KHR_gaussian_splatting:ROTATION            VEC4 float, (x, y, z, w)
//   KHR_gaussian_splatting:SCALE               VEC3 float, exp(log scale)
//   KHR_gaussian_splatting:OPACITY             SCALAR float, sigmoid(logit)
//   KHR_gaussian_splatting:SH_DEGREE_0_COEF_0  VEC3 float, the DC coefficients as stored
//   KHR_gaussian_splatting:SH_DEGREE_l_COEF_n  VEC3 float, l = 1..degree, n = 0..2l
//   _ANAMORPH_LOG_SCALE, _ANAMORPH_OPACITY_LOGIT, _ANAMORPH_NORMAL (when the cloud has normals):
//       application-specific attributes with the values as the cloud holds them, so that our own files
//       read back bit-exactly (exp/log and sigmoid/logit do not round-trip in float). Used on reading
//       only where they agree with the standard attributes (another tool may have edited those).
// Frame: splat-transform turns the PLY data half a turn about Z (x, y negated; q' = r_z(π) ⊗ q;
// SH coefficients of odd |m| negated), which is exact in float; we do the same both ways.
#include "splat_gltf.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/mesh_io.h"
#include "ply_header.h"
#include "splat_gltf_format.h"
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace fs = std::filesystem;
using nlohmann::json;

static_assert(std::endian::native == std::endian::little, "the glTF reader assumes a little-endian host");

namespace {

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw FormatError("cannot read glTF splats from " + shown(path) + ": " + what);
}

}  // namespace

Container parse_container(const fs::path& path, const uint8_t* data, size_t size,
                          std::vector<std::string>* warnings) {
  Container c;
  std::string_view text;
  if (size >= 4 && le32(data) == kGlbMagic) {
    c.glb = true;
    if (size < 20) fail(path, "the GLB header is truncated (" + std::to_string(size) + " bytes)");
    const uint32_t version = le32(data + 4), length = le32(data + 8);
    if (version != 2) fail(path, "GLB version " + std::to_string(version) + " (only 2 is read)");
    if (length > size)
      fail(path, "the GLB header says " + std::to_string(length) + " bytes but the file has " +
                     std::to_string(size));
    if (length < size && warnings)
      warnings->push_back(std::to_string(size - length) + " trailing bytes after the GLB's declared length");
    size_t at = 12;
    bool have_json = false;
    while (at + 8 <= length) {
      const uint32_t chunk = le32(data + at), type = le32(data + at + 4);
      if (chunk > length - at - 8)
        fail(path, "a GLB chunk of " + std::to_string(chunk) + " bytes at offset " + std::to_string(at) +
                       " runs past the end of the file");
      const std::string_view body(reinterpret_cast<const char*>(data + at + 8), chunk);
      if (!have_json) {
        if (type != kJsonChunk) fail(path, "the first GLB chunk is not JSON");
        text = body;
        have_json = true;
      } else if (type == kBinChunk && c.bin.empty()) {
        c.bin = body;
      }
      at += 8 + static_cast<size_t>(chunk);
    }
    if (!have_json) fail(path, "the GLB has no JSON chunk");
  } else {
    text = std::string_view(reinterpret_cast<const char*>(data), size);
  }
  c.doc = json::parse(text.begin(), text.end(), nullptr, false);
  if (c.doc.is_discarded() || !c.doc.is_object()) fail(path, "its JSON does not parse (or is not an object)");
  return c;
}

bool is_splat_primitive(const json& prim) {
  return prim.is_object() && prim.contains("extensions") && prim["extensions"].is_object() &&
         prim["extensions"].contains(kExtension);
}

namespace {

// ---------------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------------

std::string base64_decode(std::string_view in, bool* ok) {
  static const auto table = [] {
    std::array<int, 256> t{};
    t.fill(-1);
    const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(a[i])] = i;
    return t;
  }();
  std::string out;
  out.reserve(in.size() / 4 * 3);
  uint32_t acc = 0;
  int bits = 0;
  *ok = true;
  for (const char ch : in) {
    if (ch == '=') break;
    const int v = table[static_cast<unsigned char>(ch)];
    if (v < 0) {
      *ok = false;
      return {};
    }
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

class Reader {
 public:
  Reader(const fs::path& path, Container c) : path_(path), c_(std::move(c)) {}

  const json& doc() const { return c_.doc; }

  // Array `key` of the document (empty when absent); FormatError when it is not an array.
  const json& array(const char* key) const {
    static const json kEmpty = json::array();
    if (!c_.doc.contains(key)) return kEmpty;
    const json& a = c_.doc[key];
    if (!a.is_array()) fail(path_, std::string("'") + key + "' is not an array");
    return a;
  }

  const json& element(const char* key, int64_t index, const std::string& item) const {
    const json& a = array(key);
    if (index < 0 || static_cast<size_t>(index) >= a.size() || !a[static_cast<size_t>(index)].is_object())
      fail(path_, item + " refers to " + key + "[" + std::to_string(index) + "], which does not exist");
    return a[static_cast<size_t>(index)];
  }

  // Buffer i's bytes: the GLB binary chunk, a data: URI or a file beside the .gltf.
  std::string_view buffer(int64_t index, const std::string& item) {
    const json& b = element("buffers", index, item);
    const auto it = cache_.find(index);
    std::string_view bytes;
    if (it != cache_.end()) {
      bytes = it->second;
    } else if (!b.contains("uri")) {
      if (!c_.glb || index != 0)
        fail(path_, "buffers[" + std::to_string(index) + "] has no uri and no GLB binary chunk");
      if (c_.bin.empty()) fail(path_, "buffers[0] refers to the GLB binary chunk, which is missing");
      bytes = c_.bin;
    } else {
      if (!b["uri"].is_string()) fail(path_, "buffers[" + std::to_string(index) + "].uri is not a string");
      const std::string uri = b["uri"].get<std::string>();
      std::string data;
      if (uri.rfind("data:", 0) == 0) {
        const size_t comma = uri.find(',');
        if (comma == std::string::npos || uri.substr(0, comma).find(";base64") == std::string::npos)
          fail(path_, "buffers[" + std::to_string(index) + "]: a data URI that is not base64");
        bool ok = false;
        data = base64_decode(std::string_view(uri).substr(comma + 1), &ok);
        if (!ok) fail(path_, "buffers[" + std::to_string(index) + "]: the data URI is not valid base64");
      } else {
        const fs::path rel(uri);
        if (rel.is_absolute() || uri.find("..") != std::string::npos || uri.find(':') != std::string::npos)
          fail(path_,
               "buffers[" + std::to_string(index) + "].uri '" + uri + "' is not a file beside the .gltf");
        const fs::path file = path_.parent_path() / rel;
        std::error_code ec;
        if (!fs::is_regular_file(file, ec))
          fail(path_, "buffers[" + std::to_string(index) + "]: " + shown(file) + " does not exist");
        std::ifstream in(file, std::ios::binary);
        std::ostringstream ss;
        ss << in.rdbuf();
        if (!in && !in.eof())
          fail(path_, "buffers[" + std::to_string(index) + "]: cannot read " + shown(file));
        data = std::move(ss).str();
      }
      bytes = cache_.emplace(index, std::move(data)).first->second;
    }
    if (b.contains("byteLength")) {
      const json& n = b["byteLength"];
      if (!n.is_number_unsigned() || n.get<uint64_t>() > bytes.size())
        fail(path_, "buffers[" + std::to_string(index) + "].byteLength is not a count within the " +
                        std::to_string(bytes.size()) + " bytes it holds");
    }
    return bytes;
  }

  // Where accessor `index`'s elements lie, checked: its type, component type (one of `types`), count
  // and fit within its buffer view; FormatError naming `item` otherwise.
  struct Located {
    const uint8_t* base = nullptr;
    uint64_t stride = 0;
    int component_type = kFloat;
    size_t component_size = 4;
    bool normalized = false;
    std::string what;
  };
  Located locate(int64_t index, const std::string& item, const char* type, int components,
                 std::initializer_list<int> types, size_t count) {
    const json& a = element("accessors", index, item);
    const std::string what = item + " (accessors[" + std::to_string(index) + "])";
    if (!a.contains("type") || !a["type"].is_string() || a["type"].get<std::string>() != type)
      fail(path_, what + " is not of type " + type);
    if (!a.contains("componentType") || !a["componentType"].is_number_integer())
      fail(path_, what + " has no componentType");
    const int ct = a["componentType"].get<int>();
    if (std::find(types.begin(), types.end(), ct) == types.end())
      fail(path_, what + " has component type " + std::to_string(ct) + ", which this attribute cannot have");
    const bool normalized =
        a.contains("normalized") && a["normalized"].is_boolean() && a["normalized"].get<bool>();
    if (!a.contains("count") || !a["count"].is_number_unsigned()) fail(path_, what + " has no count");
    const uint64_t n = a["count"].get<uint64_t>();
    if (n != count)
      fail(path_, what + " has " + std::to_string(n) + " elements but POSITION has " + std::to_string(count));
    if (a.contains("sparse")) fail(path_, what + " is sparse (not supported for splat attributes)");
    const size_t csize = ct == kFloat ? 4 : (ct == kShort || ct == kUShort) ? 2 : 1;
    const size_t esize = csize * static_cast<size_t>(components);
    if (!a.contains("bufferView") || !a["bufferView"].is_number_integer())
      fail(path_, what + " has no bufferView (splat attributes need data)");
    const int64_t vi = a["bufferView"].get<int64_t>();
    const json& v = element("bufferViews", vi, what);
    const std::string vwhat = what + " → bufferViews[" + std::to_string(vi) + "]";
    const auto uint_field = [&](const json& o, const char* key, uint64_t def) -> uint64_t {
      if (!o.contains(key)) return def;
      if (!o[key].is_number_unsigned()) fail(path_, vwhat + ": " + key + " is not a non-negative integer");
      return o[key].get<uint64_t>();
    };
    if (!v.contains("buffer") || !v["buffer"].is_number_integer()) fail(path_, vwhat + " has no buffer");
    const std::string_view buf = buffer(v["buffer"].get<int64_t>(), vwhat);
    const uint64_t voff = uint_field(v, "byteOffset", 0), vlen = uint_field(v, "byteLength", 0);
    const uint64_t stride = uint_field(v, "byteStride", esize), aoff = uint_field(a, "byteOffset", 0);
    if (voff > buf.size() || vlen > buf.size() - voff)
      fail(path_, vwhat + " runs past the end of its buffer (" + std::to_string(buf.size()) + " bytes)");
    if (stride < esize)
      fail(path_, vwhat + ": byteStride " + std::to_string(stride) + " is smaller than an element");
    if (aoff % csize != 0 || stride % csize != 0) fail(path_, what + " is not aligned to its component size");
    if (count > 0) {
      const long double need =
          static_cast<long double>(aoff) + static_cast<long double>(stride) * (count - 1) + esize;
      if (need > static_cast<long double>(vlen))
        fail(path_, what + " needs " + std::to_string(static_cast<uint64_t>(need)) +
                        " bytes but its buffer view has " + std::to_string(vlen));
    }
    return {reinterpret_cast<const uint8_t*>(buf.data()) + voff + aoff, stride, ct, csize, normalized, what};
  }

  // Accessor `index` as floats (count × components), decoded from one of `types` (integer types
  // normalised); FormatError naming `item` when its type, component type or count is not as expected,
  // when it does not fit its buffer view, or when a value is not finite.
  std::vector<float> floats(int64_t index, const std::string& item, const char* type, int components,
                            std::initializer_list<int> types, size_t count) {
    const Located at = locate(index, item, type, components, types, count);
    const int ct = at.component_type;
    const size_t csize = at.component_size;
    const uint64_t stride = at.stride;
    const std::string& what = at.what;
    if (ct != kFloat && !at.normalized) fail(path_, what + " is an integer accessor that is not normalized");
    const uint8_t* base = at.base;
    std::vector<float> out(count * static_cast<size_t>(components));
    for (size_t i = 0; i < count; ++i) {
      const uint8_t* e = base + i * stride;
      for (int k = 0; k < components; ++k) {
        const uint8_t* p = e + static_cast<size_t>(k) * csize;
        float f = 0.f;
        switch (ct) {
          case kFloat:
            std::memcpy(&f, p, 4);
            break;
          case kUByte:
            f = static_cast<float>(*p) / 255.f;
            break;
          case kByte:
            f = std::max(static_cast<float>(static_cast<int8_t>(*p)) / 127.f, -1.f);
            break;
          case kUShort: {
            uint16_t u;
            std::memcpy(&u, p, 2);
            f = static_cast<float>(u) / 65535.f;
            break;
          }
          default: {
            int16_t s;
            std::memcpy(&s, p, 2);
            f = std::max(static_cast<float>(s) / 32767.f, -1.f);
            break;
          }
        }
        if (!std::isfinite(f))
          fail(path_, what + ": component " + std::to_string(k) + " of splat " + std::to_string(i) +
                          " is not finite");
        out[i * static_cast<size_t>(components) + static_cast<size_t>(k)] = f;
      }
    }
    return out;
  }

  // Accessor `index`'s elements of `esize` bytes, packed, exactly as stored.
  std::vector<uint8_t> raw(int64_t index, const std::string& item, const char* type, int components,
                           std::initializer_list<int> types, size_t count, size_t esize) {
    const Located at = locate(index, item, type, components, types, count);
    std::vector<uint8_t> out(count * esize);
    for (size_t i = 0; i < count; ++i) std::memcpy(out.data() + i * esize, at.base + i * at.stride, esize);
    return out;
  }

 private:
  fs::path path_;
  Container c_;
  std::map<int64_t, std::string> cache_;
};

bool is_identity_node(const json& node) {
  if (node.contains("matrix")) {
    const json& m = node["matrix"];
    if (!m.is_array() || m.size() != 16) return false;
    for (size_t i = 0; i < 16; ++i)
      if (!m[i].is_number() || m[i].get<double>() != ((i % 5 == 0) ? 1.0 : 0.0)) return false;
  }
  const auto is = [&](const char* key, std::initializer_list<double> want) {
    if (!node.contains(key)) return true;
    const json& v = node[key];
    if (!v.is_array() || v.size() != want.size()) return false;
    size_t i = 0;
    for (const double w : want)
      if (!v[i].is_number() || v[i++].get<double>() != w) return false;
    return true;
  };
  return is("translation", {0, 0, 0}) && is("rotation", {0, 0, 0, 1}) && is("scale", {1, 1, 1});
}

// One _ANAMORPH_EXTRA_ accessor as a PLY property (layouts in splat_gltf_format.h): the declared PLY
// type, else its component type's; FormatError where the accessor's layout cannot hold that type.
ExtraProperty read_extra(Reader& r, const fs::path& path, const std::string& where, const std::string& name,
                         int64_t index, size_t n) {
  const json& a = r.element("accessors", index, where + " " + name);
  const std::string what = where + ": " + name + " (accessors[" + std::to_string(index) + "])";
  const int ct = a.contains("componentType") && a["componentType"].is_number_integer()
                     ? a["componentType"].get<int>()
                     : 0;
  const std::string layout = a.contains("type") && a["type"].is_string() ? a["type"].get<std::string>() : "";
  std::string type;
  if (a.contains("extras") && a["extras"].is_object() && a["extras"].contains("anamorph_ply_type")) {
    if (!a["extras"]["anamorph_ply_type"].is_string())
      fail(path, what + ": anamorph_ply_type is not a string");
    type = a["extras"]["anamorph_ply_type"].get<std::string>();
  } else {
    const std::map<int, std::string> own = {
        {kByte, "char"}, {kUByte, "uchar"}, {kShort, "short"}, {kUShort, "ushort"}, {kFloat, "float"}};
    if (own.count(ct) == 0) fail(path, what + " has component type " + std::to_string(ct));
    type = own.at(ct);
  }
  const auto t = ply::parse_type(type);
  if (!t) fail(path, what + ": '" + type + "' is not a PLY type");
  const size_t size = ply::type_size(*t);
  const int natural = *t == ply::Type::kInt8      ? kByte
                      : *t == ply::Type::kUInt8   ? kUByte
                      : *t == ply::Type::kInt16   ? kShort
                      : *t == ply::Type::kUInt16  ? kUShort
                      : *t == ply::Type::kFloat32 ? kFloat
                                                  : -1;
  const bool words = ct == kUShort && size >= 4 && layout == (size == 4 ? "VEC2" : "VEC4");
  if (!words && !(ct == natural && layout == "SCALAR"))
    fail(path, what + ": a " + layout + " of component type " + std::to_string(ct) +
                   " cannot hold PLY type '" + type + "'");
  ExtraProperty e;
  e.name = name.substr(kExtraPrefix.size());
  e.type = type;
  e.bytes = r.raw(index, name, layout.c_str(), words ? static_cast<int>(size / 2) : 1, {ct}, n, size);
  return e;
}

// One primitive's splats, in the file's frame and encodings, turned into a cloud in ours.
SplatCloud read_primitive(Reader& r, const fs::path& path, const json& prim, const std::string& where,
                          SplatReadInfo* info) {
  const int mode = prim.contains("mode") && prim["mode"].is_number_integer() ? prim["mode"].get<int>() : 4;
  if (mode != 0)
    fail(path, where + " has KHR_gaussian_splatting but mode " + std::to_string(mode) + " (not POINTS)");
  if (!prim.contains("attributes") || !prim["attributes"].is_object())
    fail(path, where + " has no attributes");
  const json& attrs = prim["attributes"];
  const auto index_of = [&](const std::string& name) -> int64_t {
    if (!attrs.contains(name)) return -1;
    if (!attrs[name].is_number_integer() || attrs[name].get<int64_t>() < 0)
      fail(path, where + ": attribute " + name + " is not an accessor index");
    return attrs[name].get<int64_t>();
  };
  const int64_t pos_i = index_of("POSITION");
  if (pos_i < 0) fail(path, where + " has no POSITION");
  const json& pos_a = r.element("accessors", pos_i, where + " POSITION");
  if (!pos_a.contains("count") || !pos_a["count"].is_number_unsigned())
    fail(path, where + ": POSITION (accessors[" + std::to_string(pos_i) + "]) has no count");
  const uint64_t count64 = pos_a["count"].get<uint64_t>();
  if (count64 > (uint64_t{1} << 31))
    fail(path, where + ": POSITION has " + std::to_string(count64) + " elements");
  const size_t n = static_cast<size_t>(count64);
  const auto required = [&](const std::string& name) {
    const int64_t i = index_of(name);
    if (i < 0) fail(path, where + " has no " + name + " attribute");
    return i;
  };
  const std::vector<float> pos = r.floats(pos_i, "POSITION", "VEC3", 3, {kFloat}, n);
  const std::vector<float> rot =
      r.floats(required(kPrefix + "ROTATION"), kPrefix + "ROTATION", "VEC4", 4, {kFloat, kByte, kShort}, n);
  const std::vector<float> scale = r.floats(required(kPrefix + "SCALE"), kPrefix + "SCALE", "VEC3", 3,
                                            {kFloat, kByte, kUByte, kShort, kUShort}, n);
  std::vector<float> color;  // COLOR_0 as RGBA (VEC3 gets alpha 1), only where needed
  const auto color_rgba = [&]() -> const std::vector<float>& {
    if (!color.empty() || n == 0) return color;
    const int64_t ci = index_of("COLOR_0");
    if (ci < 0) fail(path, where + " has neither the SH degree 0 coefficients nor COLOR_0");
    const json& ca = r.element("accessors", ci, where + " COLOR_0");
    const bool vec3 =
        ca.contains("type") && ca["type"].is_string() && ca["type"].get<std::string>() == "VEC3";
    const std::vector<float> c =
        r.floats(ci, "COLOR_0", vec3 ? "VEC3" : "VEC4", vec3 ? 3 : 4, {kFloat, kUByte, kUShort}, n);
    color.assign(n * 4, 1.f);
    for (size_t i = 0; i < n; ++i)
      for (int k = 0; k < (vec3 ? 3 : 4); ++k)
        color[i * 4 + static_cast<size_t>(k)] = c[i * (vec3 ? 3 : 4) + static_cast<size_t>(k)];
    return color;
  };
  std::vector<float> opacity;
  if (index_of(kPrefix + "OPACITY") >= 0) {
    opacity = r.floats(index_of(kPrefix + "OPACITY"), kPrefix + "OPACITY", "SCALAR", 1,
                       {kFloat, kUByte, kUShort}, n);
  } else {
    const std::vector<float>& c = color_rgba();
    opacity.resize(n);
    for (size_t i = 0; i < n; ++i) opacity[i] = c[i * 4 + 3];
  }
  std::vector<float> dc;
  const std::string dc_name = kPrefix + "SH_DEGREE_0_COEF_0";
  if (index_of(dc_name) >= 0) {
    dc = r.floats(index_of(dc_name), dc_name, "VEC3", 3, {kFloat, kByte, kShort}, n);
  } else {
    const std::vector<float>& c = color_rgba();
    dc.resize(n * 3);
    for (size_t i = 0; i < n; ++i)
      for (size_t k = 0; k < 3; ++k) dc[i * 3 + k] = (c[i * 4 + k] - 0.5f) / kShC0;
  }
  // SH degrees present: every coefficient of degrees 1..d, none of d+1.
  int degree = 0;
  for (int l = 1; l <= 3; ++l) {
    int present = 0;
    for (int k = 0; k <= 2 * l; ++k)
      present += attrs.contains(kPrefix + "SH_DEGREE_" + std::to_string(l) + "_COEF_" + std::to_string(k));
    if (present == 0) break;
    if (present != 2 * l + 1)
      fail(path, where + " has " + std::to_string(present) + " of the " + std::to_string(2 * l + 1) +
                     " SH degree " + std::to_string(l) + " coefficients");
    degree = l;
  }
  for (int l = degree + 2; l <= 4; ++l)
    if (attrs.contains(kPrefix + "SH_DEGREE_" + std::to_string(l) + "_COEF_0"))
      fail(path, where + " has SH degree " + std::to_string(l) + " coefficients but not all of degree " +
                     std::to_string(degree + 1));
  if (attrs.contains(kPrefix + "SH_DEGREE_4_COEF_0"))
    fail(path, where + " has SH degree 4 (up to 3 is read)");

  SplatCloud c;
  const bool with_normals = index_of(kNormal) >= 0;
  c.resize(n, degree, with_normals);
  for (size_t i = 0; i < n; ++i) {
    const auto ii = static_cast<Eigen::Index>(i);
    c.positions.row(ii) << -pos[i * 3], -pos[i * 3 + 1], pos[i * 3 + 2];
    // File (x', y', z', w') = r_z(π) ⊗ q = (−y, x, w, −z) in (x, y, z, w) order … undone exactly.
    c.rotations.row(ii) << rot[i * 4 + 2], rot[i * 4 + 1], -rot[i * 4], -rot[i * 4 + 3];
    for (size_t k = 0; k < 3; ++k) {
      const float s = scale[i * 3 + k];
      if (s < 0.f)
        fail(path, kPrefix + "SCALE: component " + std::to_string(k) + " of splat " + std::to_string(i) +
                       " is negative");
      c.log_scales(ii, static_cast<Eigen::Index>(k)) = std::log(s);
      c.sh_dc(ii, static_cast<Eigen::Index>(k)) = dc[i * 3 + k];
    }
    if (opacity[i] < 0.f || opacity[i] > 1.f)
      fail(path, kPrefix + "OPACITY of splat " + std::to_string(i) + " is outside [0, 1]");
    c.opacity_logits(ii) = clamped_logit(opacity[i]);
  }
  for (int l = 1; l <= degree; ++l)
    for (int m = 0; m <= 2 * l; ++m) {
      const std::string name = kPrefix + "SH_DEGREE_" + std::to_string(l) + "_COEF_" + std::to_string(m);
      const std::vector<float> sh = r.floats(index_of(name), name, "VEC3", 3, {kFloat, kByte, kShort}, n);
      const int k = l * l + m;
      const float sign = kShHalfTurnSign[static_cast<size_t>(k)];
      for (size_t i = 0; i < n; ++i)
        for (int ch = 0; ch < 3; ++ch)
          c.sh_rest(static_cast<Eigen::Index>(i), 3 * (k - 1) + ch) =
              sign * sh[i * 3 + static_cast<size_t>(ch)];
    }
  if (with_normals) {
    const std::vector<float> nrm = r.floats(index_of(kNormal), kNormal, "VEC3", 3, {kFloat}, n);
    for (size_t i = 0; i < n; ++i)
      c.normals.row(static_cast<Eigen::Index>(i)) << -nrm[i * 3], -nrm[i * 3 + 1], nrm[i * 3 + 2];
  }
  // Extra PLY properties (splat_gltf_format.h), in accessor order.
  std::vector<std::pair<int64_t, std::string>> extras;
  for (const auto& [name, value] : attrs.items())
    if (name.rfind(kExtraPrefix, 0) == 0 && name.size() > kExtraPrefix.size())
      extras.emplace_back(index_of(name), name);
  std::sort(extras.begin(), extras.end());
  for (const auto& [index, name] : extras) c.extras.push_back(read_extra(r, path, where, name, index, n));
  // Our exact values, where they still agree with the standard attributes.
  if (index_of(kLogScale) >= 0 && index_of(kOpacityLogit) >= 0) {
    const std::vector<float> ls = r.floats(index_of(kLogScale), kLogScale, "VEC3", 3, {kFloat}, n);
    const std::vector<float> ol = r.floats(index_of(kOpacityLogit), kOpacityLogit, "SCALAR", 1, {kFloat}, n);
    bool agree = true;
    for (size_t i = 0; i < n && agree; ++i) {
      for (size_t k = 0; k < 3; ++k) agree = agree && exp_f(ls[i * 3 + k]) == scale[i * 3 + k];
      agree = agree && sigmoid_f(ol[i]) == opacity[i];
    }
    if (agree) {
      for (size_t i = 0; i < n; ++i) {
        const auto ii = static_cast<Eigen::Index>(i);
        c.log_scales.row(ii) << ls[i * 3], ls[i * 3 + 1], ls[i * 3 + 2];
        c.opacity_logits(ii) = ol[i];
      }
    } else {
      info->warnings.push_back(where + ": " + kLogScale + " / " + kOpacityLogit +
                               " disagree with the standard SCALE / OPACITY (edited by another tool?): "
                               "the standard attributes are used");
    }
  }
  return c;
}

// Appends a primitive's splats; extra properties are kept where both have the same names and types.
void append(SplatCloud& all, SplatCloud part, bool first, std::vector<std::string>& warnings) {
  if (first) {
    all = std::move(part);
    return;
  }
  std::vector<ExtraProperty> extras = std::move(all.extras);
  bool same = extras.size() == part.extras.size();
  for (size_t i = 0; same && i < extras.size(); ++i)
    same = extras[i].name == part.extras[i].name && extras[i].type == part.extras[i].type;
  if (same) {
    for (size_t i = 0; i < extras.size(); ++i)
      extras[i].bytes.insert(extras[i].bytes.end(), part.extras[i].bytes.begin(), part.extras[i].bytes.end());
  } else {
    extras.clear();
    warnings.emplace_back("the splat primitives carry different extra properties: none is kept");
  }
  const int degree = std::max(all.sh_degree, part.sh_degree);
  const bool normals = all.normals.rows() > 0 || part.normals.rows() > 0;
  const size_t na = all.size(), np = part.size();
  SplatCloud out;
  out.resize(na + np, degree, normals);
  out.sh_rest.setZero();
  if (normals) out.normals.setZero();
  const auto put = [&](const SplatCloud& s, size_t at) {
    const auto a = static_cast<Eigen::Index>(at), m = static_cast<Eigen::Index>(s.size());
    out.positions.middleRows(a, m) = s.positions;
    out.log_scales.middleRows(a, m) = s.log_scales;
    out.rotations.middleRows(a, m) = s.rotations;
    out.opacity_logits.segment(a, m) = s.opacity_logits;
    out.sh_dc.middleRows(a, m) = s.sh_dc;
    out.sh_rest.block(a, 0, m, s.sh_rest.cols()) = s.sh_rest;
    if (s.normals.rows() > 0) out.normals.middleRows(a, m) = s.normals;
  };
  put(all, 0);
  put(part, na);
  all = std::move(out);
  all.extras = std::move(extras);
}

}  // namespace

bool looks_like_gltf(const fs::path& path, const std::string& head) {
  if (head.size() >= 4 && le32(reinterpret_cast<const uint8_t*>(head.data())) == kGlbMagic) return true;
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  const size_t first = head.find_first_not_of(" \t\r\n");
  return ext == ".gltf" && first != std::string::npos && head[first] == '{';
}

GltfContent probe_gltf(const fs::path& path) {
  GltfContent out;
  std::ifstream in(path, std::ios::binary);
  std::array<uint8_t, 20> h{};
  in.read(reinterpret_cast<char*>(h.data()), h.size());
  const auto got = static_cast<size_t>(in.gcount());
  std::string text;
  if (got >= 20 && le32(h.data()) == kGlbMagic) {
    if (le32(h.data() + 16) != kJsonChunk) return out;
    const uint32_t len = le32(h.data() + 12);
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec || len > size) return out;
    text.resize(len);
    in.read(text.data(), len);
    if (static_cast<size_t>(in.gcount()) != len) return out;
  } else {
    if (!looks_like_gltf(path, std::string(reinterpret_cast<const char*>(h.data()), got))) return out;
    in.seekg(0);
    std::ostringstream ss;
    ss << in.rdbuf();
    text = std::move(ss).str();
  }
  const json doc = json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("meshes") || !doc["meshes"].is_array())
    return out;
  for (const json& m : doc["meshes"]) {
    if (!m.is_object() || !m.contains("primitives") || !m["primitives"].is_array()) continue;
    for (const json& p : m["primitives"]) (is_splat_primitive(p) ? out.splats : out.meshes) = true;
  }
  return out;
}

SplatCloud read_gltf(const fs::path& path, const io_detail::FileBytes& bytes, SplatReadInfo* info) {
  Reader r(path, parse_container(path, bytes.data.data(), bytes.size, &info->warnings));
  try {
    const json& meshes = r.array("meshes");
    // Which meshes the nodes place, and whether any of them moves its mesh (not supported for splats).
    const json& nodes = r.array("nodes");
    std::vector<int> parent(nodes.size(), -1);
    for (size_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].is_object() && nodes[i].contains("children") && nodes[i]["children"].is_array())
        for (const json& ch : nodes[i]["children"])
          if (ch.is_number_unsigned() && ch.get<size_t>() < nodes.size())
            parent[ch.get<size_t>()] = static_cast<int>(i);
    SplatCloud all;
    bool found = false;
    for (size_t mi = 0; mi < meshes.size(); ++mi) {
      const json& m = meshes[mi];
      if (!m.is_object() || !m.contains("primitives") || !m["primitives"].is_array()) continue;
      for (size_t pi = 0; pi < m["primitives"].size(); ++pi) {
        const json& p = m["primitives"][pi];
        if (!is_splat_primitive(p)) continue;
        const std::string where = "meshes[" + std::to_string(mi) + "].primitives[" + std::to_string(pi) + "]";
        for (size_t ni = 0; ni < nodes.size(); ++ni) {
          if (!nodes[ni].is_object() || !nodes[ni].contains("mesh") ||
              !nodes[ni]["mesh"].is_number_unsigned() || nodes[ni]["mesh"].get<size_t>() != mi)
            continue;
          size_t steps = 0;
          for (int k = static_cast<int>(ni); k >= 0 && steps <= nodes.size();
               k = parent[static_cast<size_t>(k)], ++steps)
            if (!is_identity_node(nodes[static_cast<size_t>(k)]))
              fail(path, "nodes[" + std::to_string(k) + "] moves the splats of " + where +
                             " (a node transform on splats is not supported)");
        }
        append(all, read_primitive(r, path, p, where, info), !found, info->warnings);
        found = true;
      }
    }
    if (!found) fail(path, "no primitive has the KHR_gaussian_splatting extension (a mesh glTF?)");
    return all;
  } catch (const json::exception& e) {
    fail(path, std::string("unexpected JSON: ") + e.what());
  }
}

}  // namespace anamorph::splat_detail
