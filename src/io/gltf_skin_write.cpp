// Skinned glTF 2.0 written with nlohmann::json (no tinygltf: the reader, gltf_skin.cpp, is the only
// file that includes it): the skeleton's joints as nodes 0 … J−1 with their TRS, one skin over all of
// them with its inverse bind matrices, one mesh node per TriMesh, one animation per clip; one buffer,
// in a .glb's BIN chunk or, for .gltf, as a data URI (one file either way). Floats are written as
// stored and the JSON's doubles print round-trip exact, so a file read back holds the same bits.
#include <algorithm>
#include <cctype>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/image_io.h"
#include "gltf_detail.h"
#include "gltf_skin.h"

namespace anamorph::io_detail {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kUShort = 5123, kUInt = 5125, kFloat = 5126;
constexpr int kArrayBuffer = 34962, kElementBuffer = 34963;

std::string base64(const std::string& in) {
  static const char* const t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (size_t i = 0; i < in.size(); i += 3) {
    const size_t n = std::min<size_t>(3, in.size() - i);
    uint32_t v = 0;
    for (size_t k = 0; k < 3; ++k) v = (v << 8) | (k < n ? static_cast<uint8_t>(in[i + k]) : 0u);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? t[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// One buffer under construction, with its bufferViews and accessors.
class Out {
 public:
  json doc = {{"asset", {{"version", "2.0"}, {"generator", "Anamorph"}}}};
  std::string bin;

  int view(const void* bytes, size_t n, int target) {
    while (bin.size() % 4 != 0) bin += '\0';
    json bv = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", n}};
    if (target != 0) bv["target"] = target;
    bin.append(static_cast<const char*>(bytes), n);
    doc["bufferViews"].push_back(std::move(bv));
    return static_cast<int>(doc["bufferViews"].size() - 1);
  }

  template <typename T>
  int accessor(const std::vector<T>& values, int ctype, const char* type, int comps, int target,
               bool bounds = false) {
    json a = {{"bufferView", view(values.data(), values.size() * sizeof(T), target)},
              {"componentType", ctype},
              {"type", type},
              {"count", values.size() / static_cast<size_t>(comps)}};
    if (bounds && !values.empty()) {
      std::vector<double> lo(static_cast<size_t>(comps), std::numeric_limits<double>::infinity()),
          hi(static_cast<size_t>(comps), -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < values.size(); ++i) {
        const size_t c = i % static_cast<size_t>(comps);
        lo[c] = std::min(lo[c], static_cast<double>(values[i]));
        hi[c] = std::max(hi[c], static_cast<double>(values[i]));
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    doc["accessors"].push_back(std::move(a));
    return static_cast<int>(doc["accessors"].size() - 1);
  }
};

void check_character(const fs::path& path, const std::vector<TriMesh>& meshes, const Character& ch) {
  const std::string where = "cannot save '" + path.string() + "': ";
  const Skeleton& sk = ch.skeleton;
  const size_t nj = sk.joints.size();
  if (nj > 65535)
    throw InputError(where + std::to_string(nj) + " joints (glTF JOINTS hold at most 65535 here)");
  if (!sk.inverse_bind.empty() && sk.inverse_bind.size() != nj)
    throw InputError(where + std::to_string(sk.inverse_bind.size()) + " inverse bind matrices for " +
                     std::to_string(nj) + " joints");
  for (size_t j = 0; j < nj; ++j)
    if (sk.joints[j].parent >= static_cast<int>(j))
      throw InputError(where + "joint '" + sk.joints[j].name + "' comes before its parent");
  for (const TriMesh& t : meshes) {
    if (t.skin.empty()) continue;
    if (t.skin.joints.rows() != t.vertices.rows() || t.skin.weights.rows() != t.vertices.rows())
      throw InputError(where + "mesh '" + t.name + "': skin rows do not match its " +
                       std::to_string(t.vertices.rows()) + " vertices");
    if (t.skin.joints.minCoeff() < 0 || t.skin.joints.maxCoeff() >= static_cast<int>(nj))
      throw InputError(where + "mesh '" + t.name + "': a skin joint index is out of range (" +
                       std::to_string(nj) + " joints)");
    if (!t.skin.weights.allFinite() || t.skin.weights.minCoeff() < 0.f)
      throw InputError(where + "mesh '" + t.name + "': skin weights must be finite and non-negative");
  }
  for (const Clip& clip : ch.clips)
    for (const ClipChannel& c : clip.channels) {
      const std::string cw = where + "clip '" + clip.name + "': a channel";
      if (c.joint < 0 || static_cast<size_t>(c.joint) >= nj)
        throw InputError(cw + " names joint " + std::to_string(c.joint));
      const size_t per = (c.interpolation == ClipInterpolation::kCubicSpline ? 3u : 1u) *
                         static_cast<size_t>(c.components());
      if (c.times.empty() || c.values.size() != c.times.size() * per)
        throw InputError(cw + " has " + std::to_string(c.values.size()) + " values for " +
                         std::to_string(c.times.size()) + " keys");
      for (size_t k = 1; k < c.times.size(); ++k)
        if (!(static_cast<float>(c.times[k]) > static_cast<float>(c.times[k - 1])))
          throw InputError(cw + " has keyframe times that are not strictly increasing (as floats)");
    }
}

json primitive(Out& out, const TriMesh& t, bool skinned) {
  const auto nv = static_cast<size_t>(t.vertices.rows());
  json attr;
  attr["POSITION"] = out.accessor(std::vector<float>(t.vertices.data(), t.vertices.data() + nv * 3), kFloat,
                                  "VEC3", 3, kArrayBuffer, true);
  if (t.normals.rows() > 0) {
    Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> n = t.normals;
    make_unit_normals(n, t.vertices, t);
    attr["NORMAL"] =
        out.accessor(std::vector<float>(n.data(), n.data() + nv * 3), kFloat, "VEC3", 3, kArrayBuffer);
  }
  if (t.uvs.rows() > 0) {
    std::vector<float> uv(nv * 2);
    for (size_t v = 0; v < nv; ++v) {
      uv[v * 2] = t.uvs(static_cast<Eigen::Index>(v), 0);
      uv[v * 2 + 1] = 1.f - t.uvs(static_cast<Eigen::Index>(v), 1);  // glTF's origin is top-left
    }
    attr["TEXCOORD_0"] = out.accessor(uv, kFloat, "VEC2", 2, kArrayBuffer);
  }
  if (t.colors.rows() > 0) {
    std::vector<float> col(nv * 4);
    for (size_t v = 0; v < nv; ++v)
      for (int c = 0; c < 4; ++c) {
        const float x = t.colors(static_cast<Eigen::Index>(v), c);
        col[v * 4 + static_cast<size_t>(c)] = c < 3 ? srgb_to_linear(x) : x;
      }
    attr["COLOR_0"] = out.accessor(col, kFloat, "VEC4", 4, kArrayBuffer);
  }
  if (skinned) {
    const bool second = (t.skin.weights.rightCols<4>().array() != 0.f).any();
    for (int set = 0; set < (second ? 2 : 1); ++set) {
      std::vector<uint16_t> js(nv * 4);
      std::vector<float> ws(nv * 4);
      for (size_t v = 0; v < nv; ++v)
        for (int c = 0; c < 4; ++c) {
          const auto r = static_cast<Eigen::Index>(v);
          js[v * 4 + static_cast<size_t>(c)] = static_cast<uint16_t>(t.skin.joints(r, set * 4 + c));
          ws[v * 4 + static_cast<size_t>(c)] = t.skin.weights(r, set * 4 + c);
        }
      attr["JOINTS_" + std::to_string(set)] = out.accessor(js, kUShort, "VEC4", 4, kArrayBuffer);
      attr["WEIGHTS_" + std::to_string(set)] = out.accessor(ws, kFloat, "VEC4", 4, kArrayBuffer);
    }
  }
  std::vector<uint32_t> idx(static_cast<size_t>(t.faces.size()));
  for (Eigen::Index f = 0; f < t.faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) idx[static_cast<size_t>(f * 3 + c)] = static_cast<uint32_t>(t.faces(f, c));
  return {
      {"attributes", attr}, {"indices", out.accessor(idx, kUInt, "SCALAR", 1, kElementBuffer)}, {"mode", 4}};
}

// The material: the base-colour factor (linear in glTF) and texture (an embedded PNG).
int material(Out& out, const TriMesh& t) {
  json pbr = {{"baseColorFactor",
               {srgb_to_linear(t.base_color_factor[0]), srgb_to_linear(t.base_color_factor[1]),
                srgb_to_linear(t.base_color_factor[2]), t.base_color_factor[3]}},
              {"metallicFactor", 0.0},
              {"roughnessFactor", 1.0}};
  if (!t.base_color_texture.empty()) {
    const std::vector<uint8_t> png =
        encode_image(t.base_color_texture, ".png", "texture of mesh '" + t.name + "'");
    out.doc["images"].push_back(
        {{"mimeType", "image/png"}, {"bufferView", out.view(png.data(), png.size(), 0)}});
    out.doc["textures"].push_back({{"source", out.doc["images"].size() - 1}});
    pbr["baseColorTexture"] = {{"index", out.doc["textures"].size() - 1}};
  }
  json m = {{"pbrMetallicRoughness", pbr}};
  if (!t.name.empty()) m["name"] = t.name;
  out.doc["materials"].push_back(std::move(m));
  return static_cast<int>(out.doc["materials"].size() - 1);
}

void put32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
}

}  // namespace

void write_skinned_gltf(const fs::path& path, const std::vector<TriMesh>& meshes, const Character& ch) {
  check_meshes_for_writing(path, meshes);
  check_character(path, meshes, ch);
  Out out;
  const Skeleton& sk = ch.skeleton;
  const size_t nj = sk.joints.size();
  json roots = json::array();
  json nodes = json::array();
  for (size_t j = 0; j < nj; ++j) {
    const Joint& jt = sk.joints[j];
    json node = {{"name", jt.name}};
    if (jt.translation != Eigen::Vector3d::Zero())
      node["translation"] = {jt.translation.x(), jt.translation.y(), jt.translation.z()};
    if (jt.rotation.coeffs() != Eigen::Quaterniond::Identity().coeffs())
      node["rotation"] = {jt.rotation.x(), jt.rotation.y(), jt.rotation.z(), jt.rotation.w()};
    if (jt.scale != Eigen::Vector3d::Ones()) node["scale"] = {jt.scale.x(), jt.scale.y(), jt.scale.z()};
    nodes.push_back(std::move(node));
    if (jt.parent >= 0)
      nodes[static_cast<size_t>(jt.parent)]["children"].push_back(j);
    else
      roots.push_back(j);
  }
  const bool has_skin = nj > 0;
  if (has_skin) {
    std::vector<float> ib;
    ib.reserve(nj * 16);
    json joints = json::array();
    for (size_t j = 0; j < nj; ++j) {
      joints.push_back(j);
      const Eigen::Matrix4d m = j < sk.inverse_bind.size() ? sk.inverse_bind[j] : Eigen::Matrix4d::Identity();
      for (int e = 0; e < 16; ++e) ib.push_back(static_cast<float>(m(e % 4, e / 4)));  // column-major
    }
    json skin = {{"joints", joints}, {"inverseBindMatrices", out.accessor(ib, kFloat, "MAT4", 16, 0)}};
    if (roots.size() == 1) skin["skeleton"] = roots[0];
    out.doc["skins"].push_back(std::move(skin));
  }
  json scene_nodes = roots;
  for (const TriMesh& t : meshes) {
    const bool skinned = has_skin && !t.skin.empty();
    json prim = primitive(out, t, skinned);
    prim["material"] = material(out, t);
    json mesh = {{"primitives", {prim}}};
    json node = {{"mesh", out.doc["meshes"].is_null() ? 0 : out.doc["meshes"].size()}};
    if (!t.name.empty()) mesh["name"] = node["name"] = t.name;
    if (skinned) node["skin"] = 0;
    out.doc["meshes"].push_back(std::move(mesh));
    nodes.push_back(std::move(node));
    scene_nodes.push_back(nodes.size() - 1);
  }
  for (const Clip& clip : ch.clips) {
    json samplers = json::array(), channels = json::array();
    for (const ClipChannel& c : clip.channels) {
      const std::vector<float> times(c.times.begin(), c.times.end()),
          values(c.values.begin(), c.values.end());
      const bool rot = c.path == ClipPath::kRotation;
      samplers.push_back(
          {{"input", out.accessor(times, kFloat, "SCALAR", 1, 0, true)},
           {"output", out.accessor(values, kFloat, rot ? "VEC4" : "VEC3", rot ? 4 : 3, 0)},
           {"interpolation", c.interpolation == ClipInterpolation::kStep          ? "STEP"
                             : c.interpolation == ClipInterpolation::kCubicSpline ? "CUBICSPLINE"
                                                                                  : "LINEAR"}});
      const char* target = c.path == ClipPath::kTranslation ? "translation" : rot ? "rotation" : "scale";
      channels.push_back(
          {{"sampler", samplers.size() - 1}, {"target", {{"node", c.joint}, {"path", target}}}});
    }
    if (channels.empty()) continue;
    json anim = {{"samplers", samplers}, {"channels", channels}};
    if (!clip.name.empty()) anim["name"] = clip.name;
    out.doc["animations"].push_back(std::move(anim));
  }
  out.doc["nodes"] = std::move(nodes);
  out.doc["scenes"] = json::array({{{"nodes", scene_nodes}}});
  out.doc["scene"] = 0;
  while (out.bin.size() % 4 != 0) out.bin += '\0';
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  json buffer = {{"byteLength", out.bin.size()}};
  if (ext != ".glb") {
    buffer["uri"] = "data:application/octet-stream;base64," + base64(out.bin);
    out.doc["buffers"] = json::array({buffer});
    write_file_atomically(path, out.doc.dump(1) + "\n");
    return;
  }
  out.doc["buffers"] = json::array({buffer});
  std::string text = out.doc.dump();
  while (text.size() % 4 != 0) text += ' ';
  std::string glb = "glTF";
  put32(glb, 2);
  put32(glb, static_cast<uint32_t>(12 + 8 + text.size() + 8 + out.bin.size()));
  put32(glb, static_cast<uint32_t>(text.size()));
  put32(glb, 0x4E4F534Au);  // JSON
  glb += text;
  put32(glb, static_cast<uint32_t>(out.bin.size()));
  put32(glb, 0x004E4942u);  // BIN
  glb += out.bin;
  write_file_atomically(path, glb);
}

}  // namespace anamorph::io_detail
