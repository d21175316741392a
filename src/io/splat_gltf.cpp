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
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace fs = std::filesystem;
using nlohmann::json;

static_assert(std::endian::native == std::endian::little, "the glTF reader assumes a little-endian host");

namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kJsonChunk = 0x4E4F534A;
constexpr uint32_t kBinChunk = 0x004E4942;
constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kFloat = 5126;
constexpr const char* kExtension = "KHR_gaussian_splatting";
constexpr const char* kGenerator = "Anamorph";

const std::string kPrefix = "KHR_gaussian_splatting:";
const std::string kLogScale = "_ANAMORPH_LOG_SCALE";
const std::string kOpacityLogit = "_ANAMORPH_OPACITY_LOGIT";
const std::string kNormal = "_ANAMORPH_NORMAL";

// Sign of SH coefficient k (1..15, 3DGS order) under the half turn about Z: odd |m| flips.
constexpr std::array<float, 16> kShHalfTurnSign = {1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1};
// k = l² + n with m = n − l: |m| odd ⇔ (k − l² − l) odd ⇔ k odd, as l² + l is even: the table above.

float exp_f(float x) { return static_cast<float>(std::exp(static_cast<double>(x))); }
float sigmoid_f(float x) { return static_cast<float>(1.0 / (1.0 + std::exp(-static_cast<double>(x)))); }

uint32_t le32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

std::string shown(const fs::path& p) { return "'" + p.string() + "'"; }

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw FormatError("cannot read glTF splats from " + shown(path) + ": " + what);
}

// The JSON and the GLB binary chunk (empty for .gltf).
struct Container {  // NOLINT(bugprone-exception-escape): nlohmann::json's constructors
  json doc;
  std::string_view bin;
  bool glb = false;
};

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

  // Accessor `index` as floats (count × components), decoded from one of `types` (integer types
  // normalised); FormatError naming `item` when its type, component type or count is not as expected,
  // when it does not fit its buffer view, or when a value is not finite.
  std::vector<float> floats(int64_t index, const std::string& item, const char* type, int components,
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
    if (ct != kFloat && !normalized) fail(path_, what + " is an integer accessor that is not normalized");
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
    std::vector<float> out(count * static_cast<size_t>(components));
    const auto* base = reinterpret_cast<const uint8_t*>(buf.data()) + voff + aoff;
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

void append(SplatCloud& all, SplatCloud part) {
  if (all.empty() && all.sh_rest.cols() == 0 && all.normals.rows() == 0) {
    all = std::move(part);
    return;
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
  Reader r(path, parse_container(path, bytes.data.get(), bytes.size, &info->warnings));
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
        append(all, read_primitive(r, path, p, where, info));
        found = true;
      }
    }
    if (!found) fail(path, "no primitive has the KHR_gaussian_splatting extension (a mesh glTF?)");
    return all;
  } catch (const json::exception& e) {
    fail(path, std::string("unexpected JSON: ") + e.what());
  }
}

// ---------------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------------

namespace {

struct BinWriter {
  std::string bin;
  json views = json::array(), accessors = json::array();
  size_t view_base = 0, accessor_base = 0;

  // Appends `data` (4-byte aligned) as a new buffer view and accessor; returns the accessor index.
  template <typename T>
  size_t add(const std::vector<T>& data, int component_type, const char* type, size_t count,
             bool normalized = false, const json& min = nullptr, const json& max = nullptr) {
    while (bin.size() % 4 != 0) bin.push_back('\0');
    const size_t offset = bin.size(), length = data.size() * sizeof(T);
    bin.append(reinterpret_cast<const char*>(data.data()), length);
    views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}, {"target", 34962}});
    json a = {{"bufferView", view_base + views.size() - 1},
              {"componentType", component_type},
              {"count", count},
              {"type", type}};
    if (normalized) a["normalized"] = true;
    if (!min.is_null()) {
      a["min"] = min;
      a["max"] = max;
    }
    accessors.push_back(std::move(a));
    return accessor_base + accessors.size() - 1;
  }
};

void check_finite(const fs::path& path, const SplatCloud& c) {
  const auto bad = [&](const char* what) {
    throw InputError("cannot write '" + path.string() + "': the cloud has non-finite " + what +
                     " (read without keep_invalid to repair them)");
  };
  if (!c.positions.allFinite()) bad("positions");
  if (!c.rotations.allFinite()) bad("rotations");
  if (!c.log_scales.allFinite()) bad("log scales");
  if (!c.opacity_logits.allFinite()) bad("opacities");
  if (!c.sh_dc.allFinite() || !c.sh_rest.allFinite()) bad("SH coefficients");
  if (c.normals.rows() > 0 && !c.normals.allFinite()) bad("normals");
  if (c.log_scales.size() > 0 && c.log_scales.maxCoeff() > 80.f)
    throw InputError("cannot write '" + path.string() +
                     "': a log scale above 80 (its exp overflows a float)");
}

std::string base64_encode(std::string_view in) {
  static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = static_cast<uint32_t>(static_cast<uint8_t>(in[i])) << 16 |
                       static_cast<uint32_t>(static_cast<uint8_t>(in[i + 1])) << 8 |
                       static_cast<uint8_t>(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(a[(v >> s) & 63]);
  }
  if (i < in.size()) {
    uint32_t v = static_cast<uint32_t>(static_cast<uint8_t>(in[i])) << 16;
    if (i + 1 < in.size()) v |= static_cast<uint32_t>(static_cast<uint8_t>(in[i + 1])) << 8;
    out.push_back(a[(v >> 18) & 63]);
    out.push_back(a[(v >> 12) & 63]);
    out.push_back(i + 1 < in.size() ? a[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::string read_file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) throw IoError("cannot read " + shown(p));
  return std::move(ss).str();
}

void put32(std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }

}  // namespace

void turn_meshes_half_z(std::vector<TriMesh>& meshes) {
  for (TriMesh& m : meshes) {
    m.vertices.leftCols<2>() *= -1.f;
    if (m.normals.rows() > 0) m.normals.leftCols<2>() *= -1.f;
  }
}

void write_gltf(const fs::path& path, const SplatCloud& cloud, const std::vector<TriMesh>& meshes) {
  check_cloud_shape(path, cloud);
  check_finite(path, cloud);
  if (cloud.empty()) throw InputError("cannot write '" + path.string() + "': the cloud has no splats");
  if (cloud.size() > (size_t{1} << 31))
    throw InputError("cannot write '" + path.string() + "': too many splats for glTF accessors");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  const bool glb = ext == ".glb";

  // The meshes first, through the mesh writer (to a temporary GLB beside the destination), turned
  // into the file's frame with the splats.
  json doc;
  std::string bin;
  if (!meshes.empty()) {
    std::vector<TriMesh> turned = meshes;
    turn_meshes_half_z(turned);
    const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".meshes.tmp.glb");
    struct Remove {
      fs::path p;
      ~Remove() {
        std::error_code ec;
        fs::remove(p, ec);
      }
    } remove{tmp};
    write_meshes(tmp, turned);
    const std::string bytes = read_file_bytes(tmp);
    io_detail::FileBytes fb;
    fb.size = bytes.size();
    fb.data = std::make_unique<uint8_t[]>(bytes.size());
    std::memcpy(fb.data.get(), bytes.data(), bytes.size());
    Container c = parse_container(tmp, fb.data.get(), fb.size, nullptr);
    doc = std::move(c.doc);
    bin = std::string(c.bin);
    if (doc.contains("buffers") && doc["buffers"].size() > 1)
      throw Error("internal: the mesh writer's GLB has more than one buffer");
  } else {
    doc = {{"asset", {{"version", "2.0"}}}};
  }
  doc["asset"]["generator"] = kGenerator;
  for (const char* key : {"accessors", "bufferViews", "meshes", "nodes", "scenes"})
    if (!doc.contains(key)) doc[key] = json::array();

  BinWriter w;
  w.bin = std::move(bin);
  w.view_base = doc["bufferViews"].size();
  w.accessor_base = doc["accessors"].size();

  const size_t n = cloud.size();
  const auto N = static_cast<Eigen::Index>(n);
  std::vector<float> v3(n * 3), v4(n * 4), v1(n);
  json attributes = json::object();
  // POSITION, with bounds (in the file's frame).
  std::array<float, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (Eigen::Index i = 0; i < N; ++i) {
    const std::array<float, 3> p = {-cloud.positions(i, 0), -cloud.positions(i, 1), cloud.positions(i, 2)};
    for (size_t k = 0; k < 3; ++k) {
      v3[static_cast<size_t>(i) * 3 + k] = p[k];
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  attributes["POSITION"] = w.add(v3, kFloat, "VEC3", n, false, lo, hi);
  // COLOR_0: display colour of the DC term and sigmoid alpha, as splat-transform writes it.
  std::vector<uint8_t> rgba(n * 4);
  const auto to8 = [](double x) {
    return static_cast<uint8_t>(std::clamp(std::round(x * 255.0), 0.0, 255.0));
  };
  for (Eigen::Index i = 0; i < N; ++i) {
    for (Eigen::Index k = 0; k < 3; ++k)
      rgba[static_cast<size_t>(i * 4 + k)] = to8(static_cast<double>(cloud.sh_dc(i, k)) * kShC0 + 0.5);
    rgba[static_cast<size_t>(i * 4 + 3)] = to8(sigmoid_f(cloud.opacity_logits(i)));
  }
  attributes["COLOR_0"] = w.add(rgba, kUByte, "VEC4", n, true);
  // ROTATION (x, y, z, w) of r_z(π) ⊗ q: (−y, x, w, −z).
  for (Eigen::Index i = 0; i < N; ++i) {
    const float qw = cloud.rotations(i, 0), qx = cloud.rotations(i, 1), qy = cloud.rotations(i, 2),
                qz = cloud.rotations(i, 3);
    float* o = &v4[static_cast<size_t>(i) * 4];
    o[0] = -qy;
    o[1] = qx;
    o[2] = qw;
    o[3] = -qz;
  }
  attributes[kPrefix + "ROTATION"] = w.add(v4, kFloat, "VEC4", n);
  for (size_t i = 0; i < n * 3; ++i) v3[i] = exp_f(cloud.log_scales.data()[i]);
  attributes[kPrefix + "SCALE"] = w.add(v3, kFloat, "VEC3", n);
  for (size_t i = 0; i < n; ++i) v1[i] = sigmoid_f(cloud.opacity_logits(static_cast<Eigen::Index>(i)));
  attributes[kPrefix + "OPACITY"] = w.add(v1, kFloat, "SCALAR", n);
  std::memcpy(v3.data(), cloud.sh_dc.data(), n * 3 * sizeof(float));
  attributes[kPrefix + "SH_DEGREE_0_COEF_0"] = w.add(v3, kFloat, "VEC3", n);
  for (int l = 1; l <= cloud.sh_degree; ++l)
    for (int m = 0; m <= 2 * l; ++m) {
      const int k = l * l + m;
      const float sign = kShHalfTurnSign[static_cast<size_t>(k)];
      for (Eigen::Index i = 0; i < N; ++i)
        for (Eigen::Index ch = 0; ch < 3; ++ch)
          v3[static_cast<size_t>(i * 3 + ch)] = sign * cloud.sh_rest(i, 3 * (k - 1) + ch);
      attributes[kPrefix + "SH_DEGREE_" + std::to_string(l) + "_COEF_" + std::to_string(m)] =
          w.add(v3, kFloat, "VEC3", n);
    }
  // Our exact values (see the file comment).
  std::memcpy(v3.data(), cloud.log_scales.data(), n * 3 * sizeof(float));
  attributes[kLogScale] = w.add(v3, kFloat, "VEC3", n);
  std::memcpy(v1.data(), cloud.opacity_logits.data(), n * sizeof(float));
  attributes[kOpacityLogit] = w.add(v1, kFloat, "SCALAR", n);
  if (cloud.normals.rows() > 0) {
    for (Eigen::Index i = 0; i < N; ++i) {
      v3[static_cast<size_t>(i) * 3] = -cloud.normals(i, 0);
      v3[static_cast<size_t>(i) * 3 + 1] = -cloud.normals(i, 1);
      v3[static_cast<size_t>(i) * 3 + 2] = cloud.normals(i, 2);
    }
    attributes[kNormal] = w.add(v3, kFloat, "VEC3", n);
  }
  while (w.bin.size() % 4 != 0) w.bin.push_back('\0');

  for (json& v : w.views) doc["bufferViews"].push_back(std::move(v));
  for (json& a : w.accessors) doc["accessors"].push_back(std::move(a));
  json ext_obj = {{"kernel", "ellipse"},
                  {"colorSpace", "srgb_rec709_display"},
                  {"sortingMethod", "cameraDistance"},
                  {"projection", "perspective"}};
  json prim = {{"attributes", attributes}, {"mode", 0}, {"extensions", {{kExtension, ext_obj}}}};
  doc["meshes"].push_back({{"name", "splats"}, {"primitives", json::array({prim})}});
  doc["nodes"].push_back({{"name", "splats"}, {"mesh", doc["meshes"].size() - 1}});
  const size_t node = doc["nodes"].size() - 1;
  if (doc["scenes"].empty()) doc["scenes"].push_back({{"nodes", json::array()}});
  const size_t scene =
      doc.contains("scene") && doc["scene"].is_number_unsigned() ? doc["scene"].get<size_t>() : 0;
  doc["scene"] = scene;
  doc["scenes"][scene]["nodes"].push_back(node);
  if (!doc.contains("extensionsUsed")) doc["extensionsUsed"] = json::array();
  doc["extensionsUsed"].push_back(kExtension);
  doc["buffers"] = json::array({{{"byteLength", w.bin.size()}}});

  std::string out;
  if (glb) {
    std::string text = doc.dump();
    while (text.size() % 4 != 0) text.push_back(' ');
    const uint64_t total = 12 + 8 + text.size() + 8 + w.bin.size();
    if (total > std::numeric_limits<uint32_t>::max())
      throw InputError("cannot write '" + path.string() + "': " + std::to_string(total) +
                       " bytes exceed the GLB's 4 GiB limit (write .gltf)");
    out.reserve(total);
    put32(out, kGlbMagic);
    put32(out, 2);
    put32(out, static_cast<uint32_t>(total));
    put32(out, static_cast<uint32_t>(text.size()));
    put32(out, kJsonChunk);
    out += text;
    put32(out, static_cast<uint32_t>(w.bin.size()));
    put32(out, kBinChunk);
    out += w.bin;
  } else {
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64_encode(w.bin);
    out = doc.dump();
  }
  write_file_atomically(path, out);
}

}  // namespace anamorph::splat_detail
