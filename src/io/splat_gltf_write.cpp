// Writing Gaussian splats as glTF 2.0 with KHR_gaussian_splatting (write_gltf; the layout is in
// splat_gltf.cpp's head), meshes beside them through the mesh writer.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/mesh_io.h"
#include "ply_header.h"
#include "splat_gltf.h"
#include "splat_gltf_format.h"
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace fs = std::filesystem;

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
    return add_accessor(component_type, type, count, normalized, min, max);
  }

  // Appends `count` elements of `esize` bytes each (esize < 4: padded to 4-byte strides, as vertex
  // attributes must be aligned) as a new buffer view and accessor.
  size_t add_strided(const uint8_t* data, size_t esize, int component_type, const char* type, size_t count) {
    while (bin.size() % 4 != 0) bin.push_back('\0');
    const size_t stride = (esize + 3) / 4 * 4, offset = bin.size();
    bin.resize(offset + stride * count, '\0');
    for (size_t i = 0; i < count; ++i) std::memcpy(bin.data() + offset + i * stride, data + i * esize, esize);
    json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", stride * count}, {"target", 34962}};
    if (stride != esize) view["byteStride"] = stride;
    views.push_back(std::move(view));
    return add_accessor(component_type, type, count, false, nullptr, nullptr);
  }

  size_t add_accessor(int component_type, const char* type, size_t count, bool normalized, const json& min,
                      const json& max) {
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
    Container c = parse_container(tmp, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), nullptr);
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
  // Extra PLY properties, bit for bit, in order (see splat_gltf_format.h).
  for (const ExtraProperty& e : cloud.extras) {
    const auto t = ply::parse_type(e.type);
    const size_t size = t ? ply::type_size(*t) : 0;
    if (!t || e.bytes.size() != size * n)
      throw InputError("cannot write '" + path.string() + "': extra property '" + e.name + "' (" + e.type +
                       ") does not hold " + std::to_string(n) + " values");
    if (attributes.contains(kExtraPrefix + e.name))
      throw InputError("cannot write '" + path.string() + "': two extra properties are named '" + e.name +
                       "'");
    // 1- and 2-byte types and finite floats as themselves; the rest (glTF's mesh attributes have no
    // 32-bit integer or double, and the validator refuses non-finite floats) as their 16-bit words.
    bool finite = *t == ply::Type::kFloat32;
    for (size_t i = 0; finite && i < n; ++i) {
      float f = 0.f;
      std::memcpy(&f, e.bytes.data() + 4 * i, 4);
      finite = std::isfinite(f);
    }
    int component = kUShort;
    const char* type = size == 4 ? "VEC2" : size == 8 ? "VEC4" : "SCALAR";
    if (*t == ply::Type::kInt8) component = kByte;
    if (*t == ply::Type::kUInt8) component = kUByte;
    if (*t == ply::Type::kInt16) component = kShort;
    if (finite) {
      component = kFloat;
      type = "SCALAR";
    }
    const size_t index = w.add_strided(e.bytes.data(), size, component, type, n);
    w.accessors.back()["extras"] = {{"anamorph_ply_type", e.type}};
    attributes[kExtraPrefix + e.name] = index;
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
