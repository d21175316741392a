// shot.glb: the rest mesh, an animated camera and one morph target per frame (anamorph/io/shot_gltf.h).
// Written here rather than through assimp: its exporter joins identical vertices (the per-frame
// vertex cache must keep the rest's vertex order) and writes neither sparse accessors nor animated
// cameras. The GLB container: a 12-byte header, the JSON chunk (padded with spaces to 4 bytes) and
// the BIN chunk (padded with zeros); every buffer view starts on a 4-byte boundary.
#include "anamorph/io/shot_gltf.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/image_io.h"
#include "gltf_detail.h"

namespace anamorph {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kFloat = 5126;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// The binary chunk and its buffer views.
struct Bin {
  std::string bytes;
  json views = json::array();

  // target: the GL binding (ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER), 0 for none.
  int add(const void* data, size_t size, int target = 0) {
    bytes.resize((bytes.size() + 3) & ~size_t{3}, '\0');
    json view = {{"buffer", 0}, {"byteOffset", bytes.size()}, {"byteLength", size}};
    if (target != 0) view["target"] = target;
    bytes.append(static_cast<const char*>(data), size);
    views.push_back(std::move(view));
    return static_cast<int>(views.size() - 1);
  }
  template <class T>
  int add(const std::vector<T>& v, int target = 0) {
    return add(v.data(), v.size() * sizeof(T), target);
  }
};

// The smallest unsigned component type that holds max_value, and its size.
std::pair<int, size_t> index_type(uint64_t max_value) {
  if (max_value <= 0xff) return {kUnsignedByte, 1};
  if (max_value <= 0xffff) return {kUnsignedShort, 2};
  return {kUnsignedInt, 4};
}

// Packs indices into the bytes of the given component size (little endian, as x86/ARM store them).
std::vector<uint8_t> pack_indices(const std::vector<uint32_t>& indices, size_t size) {
  std::vector<uint8_t> out(indices.size() * size);
  for (size_t i = 0; i < indices.size(); ++i) {
    const uint32_t v = indices[i];
    if (size == 1) out[i] = static_cast<uint8_t>(v);
    if (size == 2) {
      const auto s = static_cast<uint16_t>(v);
      std::memcpy(&out[2 * i], &s, 2);
    }
    if (size == 4) std::memcpy(&out[4 * i], &v, 4);
  }
  return out;
}

json vec(const float* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(static_cast<double>(v[i]));
  return a;
}

// min/max of a VEC3 float array (glTF requires them for POSITION accessors, targets included).
std::pair<json, json> bounds3(const float* xyz, size_t count, bool with_zero) {
  float lo[3], hi[3];
  for (int c = 0; c < 3; ++c) {
    lo[c] = with_zero || count == 0 ? 0.f : std::numeric_limits<float>::infinity();
    hi[c] = with_zero || count == 0 ? 0.f : -std::numeric_limits<float>::infinity();
  }
  for (size_t i = 0; i < count; ++i)
    for (int c = 0; c < 3; ++c)
      lo[c] = std::min(lo[c], xyz[3 * i + c]), hi[c] = std::max(hi[c], xyz[3 * i + c]);
  return {vec(lo, 3), vec(hi, 3)};
}

// The mesh writers' checks, and finite normals, UVs and colours (they go into morph targets' deltas).
void check_rest(const fs::path& path, const std::vector<TriMesh>& rest) {
  io_detail::check_meshes_for_writing(path, rest);
  for (size_t i = 0; i < rest.size(); ++i) {
    const TriMesh& m = rest[i];
    if (!m.normals.allFinite() || !m.uvs.allFinite() || !m.colors.allFinite())
      throw InputError("cannot write " + quoted(path) + ": mesh " + std::to_string(i) + " ('" + m.name +
                       "') has non-finite normals, UVs or colours");
  }
}

void check_camera(const fs::path& path, size_t frame, const Camera& c) {
  const std::string who = "cannot write " + quoted(path) + ": frame " + std::to_string(frame) + ": camera ";
  if (!c.R.allFinite() || !c.t.allFinite()) throw InputError(who + "pose is not finite");
  const double off = (c.R.transpose() * c.R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > 1e-6 || c.R.determinant() < 0)
    throw InputError(who + "R is not a rotation (|RᵀR − I| = " + std::to_string(off) +
                     ", det = " + std::to_string(c.R.determinant()) + ")");
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy))
    throw InputError(who + "focal lengths must be positive and finite");
  if (c.width <= 0 || c.height <= 0) throw InputError(who + "image size must be positive");
}

// The glTF camera node's pose of an OpenCV camera: rotation Rᵀ·diag(1, −1, −1), translation eye.
Eigen::Quaterniond gltf_rotation(const Camera& c) {
  const Eigen::Matrix3d m = c.R.transpose() * Eigen::Vector3d(1, -1, -1).asDiagonal();
  return Eigen::Quaterniond(m).normalized();
}

}  // namespace

struct ShotGlbWriter::State {
  fs::path path;
  std::vector<TriMesh> rest;
  ShotGlbOptions options;
  Bin bin;
  json accessors = json::array();
  json images = json::array();
  json materials = json::array();
  std::vector<json> primitives;  // per mesh; a target appended per frame
  std::vector<Camera> cameras;   // per frame
  Eigen::Vector3d lo, hi;        // bounds of every position, rest and deformed
  bool finished = false;
  std::vector<float> delta, ndelta, gathered;  // per-frame scratch
  ShotVertices unit;
  std::vector<uint32_t> moved;

  int add_accessor(json a) {
    accessors.push_back(std::move(a));
    return static_cast<int>(accessors.size() - 1);
  }
  int add_float_accessor(const std::vector<float>& data, const char* type, int components, int target = 0) {
    const int view = bin.add(data, target);
    return add_accessor({{"bufferView", view},
                         {"componentType", kFloat},
                         {"count", data.size() / static_cast<size_t>(components)},
                         {"type", type}});
  }
  void extend(const float* xyz, size_t count) {
    for (size_t i = 0; i < count; ++i) {
      const Eigen::Vector3d p(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
      lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    }
  }
  std::string who() const { return "cannot write " + quoted(path) + ": "; }

  void add_materials();
  void add_rest();
  // One target per primitive; pos[k] / nrm[k] (nrm[k] may be null) are mesh k's deformed data.
  void add_frame(const Camera& camera, const std::vector<const ShotVertices*>& pos,
                 const std::vector<const ShotVertices*>& nrm);
  // Frame k's target for mesh p from delta / ndelta / moved.
  json encode_target(size_t p);
  // Adds the animation and writes the file (the state is used up).
  void write();
};

void ShotGlbWriter::State::add_materials() {
  // Textures: identical images are stored once (as write_meshes does).
  std::vector<int> texture_of(rest.size(), -1);
  std::vector<size_t> owner;
  for (size_t i = 0; i < rest.size(); ++i) {
    const Image& img = rest[i].base_color_texture;
    if (img.empty()) continue;
    size_t k = 0;
    for (; k < owner.size(); ++k) {
      const Image& o = rest[owner[k]].base_color_texture;
      if (o.width == img.width && o.height == img.height && o.channels == img.channels && o.data == img.data)
        break;
    }
    if (k == owner.size()) {
      owner.push_back(i);
      const std::vector<uint8_t> png =
          encode_image(img, ".png", "the texture of mesh '" + rest[i].name + "'");
      images.push_back({{"bufferView", bin.add(png)}, {"mimeType", "image/png"}});
    }
    texture_of[i] = static_cast<int>(k);
  }
  for (size_t i = 0; i < rest.size(); ++i) {
    const Eigen::Vector4f& f = rest[i].base_color_factor;
    json pbr = {{"baseColorFactor",
                 {io_detail::srgb_to_linear(std::clamp(f[0], 0.f, 1.f)),
                  io_detail::srgb_to_linear(std::clamp(f[1], 0.f, 1.f)),
                  io_detail::srgb_to_linear(std::clamp(f[2], 0.f, 1.f)), std::clamp(f[3], 0.f, 1.f)}},
                {"metallicFactor", 0.0}};
    if (texture_of[i] >= 0) pbr["baseColorTexture"] = {{"index", texture_of[i]}};
    json mat = {{"name", "material" + std::to_string(i)}, {"pbrMetallicRoughness", pbr}};
    if (f[3] < 1.f) mat["alphaMode"] = "BLEND";
    materials.push_back(std::move(mat));
  }
}

void ShotGlbWriter::State::add_rest() {
  for (size_t i = 0; i < rest.size(); ++i) {
    const TriMesh& m = rest[i];
    const auto nv = static_cast<size_t>(m.vertices.rows());
    extend(m.vertices.data(), nv);
    json attributes;
    const std::vector<float> pos(m.vertices.data(), m.vertices.data() + 3 * nv);
    auto [pmin, pmax] = bounds3(pos.data(), nv, false);
    const int pa = add_float_accessor(pos, "VEC3", 3, kArrayBuffer);
    accessors[pa]["min"] = std::move(pmin), accessors[pa]["max"] = std::move(pmax);
    attributes["POSITION"] = pa;
    if (m.normals.rows() > 0) {
      const std::vector<float> n(m.normals.data(), m.normals.data() + 3 * nv);
      attributes["NORMAL"] = add_float_accessor(n, "VEC3", 3, kArrayBuffer);
    }
    if (m.uvs.rows() > 0) {  // v flipped: glTF's UV origin is the image's top-left corner
      std::vector<float> uv(2 * nv);
      for (size_t v = 0; v < nv; ++v) {
        const auto r = static_cast<Eigen::Index>(v);
        uv[2 * v] = m.uvs(r, 0), uv[2 * v + 1] = 1.f - m.uvs(r, 1);
      }
      attributes["TEXCOORD_0"] = add_float_accessor(uv, "VEC2", 2, kArrayBuffer);
    }
    if (m.colors.rows() > 0) {
      std::vector<float> c(4 * nv);
      for (size_t v = 0; v < nv; ++v) {
        const auto r = static_cast<Eigen::Index>(v);
        for (int k = 0; k < 3; ++k)
          c[4 * v + k] = io_detail::srgb_to_linear(std::clamp(m.colors(r, k), 0.f, 1.f));
        c[4 * v + 3] = std::clamp(m.colors(r, 3), 0.f, 1.f);
      }
      attributes["COLOR_0"] = add_float_accessor(c, "VEC4", 4, kArrayBuffer);
    }
    const auto [itype, isize] = index_type(nv - 1);
    const std::vector<uint32_t> idx(m.faces.data(), m.faces.data() + m.faces.size());
    const int iv = bin.add(pack_indices(idx, isize), kElementArrayBuffer);
    const int ia = add_accessor(
        {{"bufferView", iv}, {"componentType", itype}, {"count", idx.size()}, {"type", "SCALAR"}});
    primitives.push_back({{"attributes", attributes},
                          {"indices", ia},
                          {"material", i},
                          {"mode", 4},
                          {"targets", json::array()}});
  }
}

json ShotGlbWriter::State::encode_target(size_t p) {
  const bool normals = rest[p].normals.rows() > 0;
  const auto nv = static_cast<size_t>(rest[p].vertices.rows());
  const size_t m = moved.size();
  json target;
  if (m == 0) {  // nothing moves: accessors without data read as zeros
    target["POSITION"] = add_accessor({{"componentType", kFloat},
                                       {"count", nv},
                                       {"type", "VEC3"},
                                       {"min", {0.0, 0.0, 0.0}},
                                       {"max", {0.0, 0.0, 0.0}}});
    if (normals)
      target["NORMAL"] = add_accessor({{"componentType", kFloat}, {"count", nv}, {"type", "VEC3"}});
    return target;
  }
  const auto [index_ctype, index_size] = index_type(nv - 1);
  const int itype = index_ctype;  // clang 14 cannot capture a structured binding
  const size_t isize = index_size;
  const size_t per_vertex = normals ? 24 : 12;
  if (m * (isize + per_vertex) >= nv * per_vertex) {  // dense is no larger
    auto [lo3, hi3] = bounds3(delta.data(), nv, false);
    const int pa = add_float_accessor(delta, "VEC3", 3, kArrayBuffer);
    accessors[pa]["min"] = std::move(lo3), accessors[pa]["max"] = std::move(hi3);
    target["POSITION"] = pa;
    if (normals) target["NORMAL"] = add_float_accessor(ndelta, "VEC3", 3, kArrayBuffer);
    return target;
  }
  // Sparse: the moved vertices' indices (shared by POSITION and NORMAL) and their values.
  const int iv = bin.add(pack_indices(moved, isize));
  const auto sparse_of = [&](const std::vector<float>& all) {
    gathered.resize(3 * m);
    for (size_t j = 0; j < m; ++j)
      for (int c = 0; c < 3; ++c) gathered[3 * j + c] = all[3 * moved[j] + c];
    return json{{"count", m},
                {"indices", {{"bufferView", iv}, {"componentType", itype}}},
                {"values", {{"bufferView", bin.add(gathered)}}}};
  };
  json pos = {{"componentType", kFloat}, {"count", nv}, {"type", "VEC3"}, {"sparse", sparse_of(delta)}};
  auto [lo3, hi3] = bounds3(gathered.data(), m, m < nv);
  pos["min"] = std::move(lo3), pos["max"] = std::move(hi3);
  target["POSITION"] = add_accessor(std::move(pos));
  if (normals)
    target["NORMAL"] = add_accessor(
        {{"componentType", kFloat}, {"count", nv}, {"type", "VEC3"}, {"sparse", sparse_of(ndelta)}});
  return target;
}

void ShotGlbWriter::State::add_frame(const Camera& camera, const std::vector<const ShotVertices*>& pos,
                                     const std::vector<const ShotVertices*>& nrm) {
  if (finished) throw InputError(who() + "add_frame after finish");
  const size_t k = cameras.size();
  const std::string at = who() + "frame " + std::to_string(k) + ": ";
  if (k >= kMaxShotGlbFrames)
    throw InputError(at + "a shot.glb holds at most " + std::to_string(kMaxShotGlbFrames) + " frames");
  check_camera(path, k, camera);
  if (pos.size() != rest.size())
    throw InputError(at + std::to_string(pos.size()) + " meshes for the rest's " +
                     std::to_string(rest.size()));
  for (size_t p = 0; p < rest.size(); ++p) {  // everything checked before anything is added
    const Eigen::Index nv = rest[p].vertices.rows();
    if (pos[p]->rows() != nv)
      throw InputError(at + "mesh " + std::to_string(p) + " has " + std::to_string(pos[p]->rows()) +
                       " vertices, the rest " + std::to_string(nv));
    if (!pos[p]->allFinite())
      throw InputError(at + "mesh " + std::to_string(p) + " has non-finite positions");
    if (nrm[p] && nrm[p]->rows() != 0 && rest[p].normals.rows() != 0) {
      if (nrm[p]->rows() != nv)
        throw InputError(at + "mesh " + std::to_string(p) + " has " + std::to_string(nrm[p]->rows()) +
                         " normals for " + std::to_string(nv) + " vertices");
      if (!nrm[p]->allFinite())
        throw InputError(at + "mesh " + std::to_string(p) + " has non-finite normals");
    }
  }
  for (size_t p = 0; p < rest.size(); ++p) {
    const TriMesh& m = rest[p];
    const auto nv = static_cast<size_t>(m.vertices.rows());
    const bool normals = m.normals.rows() > 0;
    const ShotVertices* n = nullptr;
    if (normals && nrm[p] && nrm[p]->rows() > 0) {
      unit = *nrm[p];
      io_detail::make_unit_normals(unit, *pos[p], m);  // as the rest's (glTF wants unit normals)
      n = &unit;
    }
    const float* a = pos[p]->data();
    const float* r = m.vertices.data();
    delta.assign(3 * nv, 0.f);
    ndelta.assign(normals ? 3 * nv : 0, 0.f);
    moved.clear();
    for (size_t v = 0; v < nv; ++v) {
      bool move = false;
      for (size_t c = 3 * v; c < 3 * v + 3; ++c) {
        // In double, so that rest + delta rounds to the deformed float (within half an ulp).
        delta[c] = static_cast<float>(static_cast<double>(a[c]) - static_cast<double>(r[c]));
        move = move || delta[c] != 0.f;
      }
      if (n) {
        bool turn = false;
        for (size_t c = 3 * v; c < 3 * v + 3; ++c) {
          ndelta[c] = static_cast<float>(static_cast<double>(n->data()[c]) -
                                         static_cast<double>(m.normals.data()[c]));
          turn = turn || std::abs(ndelta[c]) > options.normal_tolerance;
        }
        if (!move && !turn) ndelta[3 * v] = ndelta[3 * v + 1] = ndelta[3 * v + 2] = 0.f;
        move = move || turn;
      }
      if (move) moved.push_back(static_cast<uint32_t>(v));
    }
    extend(a, nv);
    primitives[p]["targets"].push_back(encode_target(p));
  }
  cameras.push_back(camera);
}

void ShotGlbWriter::State::write() {
  finished = true;
  const size_t n = cameras.size();
  Bin& b = bin;  // the animation's data goes after the frames'
  json& acc = accessors;
  const auto add_acc = [&](json a) {
    acc.push_back(std::move(a));
    return static_cast<int>(acc.size() - 1);
  };
  std::vector<float> times(n), eyes(3 * n), quats(4 * n), yfov(n);
  Eigen::Quaterniond prev = Eigen::Quaterniond::Identity();
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0;
  const Eigen::Vector3d center = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm();
  for (size_t i = 0; i < n; ++i) {
    const Camera& c = cameras[i];
    times[i] = static_cast<float>(static_cast<double>(options.first_frame + i) / options.fps);
    const Eigen::Vector3d eye = c.eye();
    Eigen::Quaterniond q = gltf_rotation(c);
    if (i > 0 && prev.dot(q) < 0) q.coeffs() = -q.coeffs();  // slerp the short way
    prev = q;
    for (int j = 0; j < 3; ++j) eyes[3 * i + j] = static_cast<float>(eye[j]);
    quats[4 * i] = static_cast<float>(q.x()), quats[4 * i + 1] = static_cast<float>(q.y());
    quats[4 * i + 2] = static_cast<float>(q.z()), quats[4 * i + 3] = static_cast<float>(q.w());
    yfov[i] = static_cast<float>(2.0 * std::atan(0.5 * c.height / c.fy));
    const double d = (eye - center).norm();
    dmin = std::min(dmin, d - radius), dmax = std::max(dmax, d + radius);
  }
  // Clip planes that hold the whole model from every camera of the shot.
  const double zfar = dmax > 0 ? 2.0 * dmax : 1.0;
  const double znear = std::max(dmin > 0 ? 0.5 * dmin : 0.0, 1e-4 * zfar);

  const auto float_acc = [&](const std::vector<float>& v, const char* type, int comps) {
    return add_acc(
        {{"bufferView", b.add(v)}, {"componentType", kFloat}, {"count", v.size() / comps}, {"type", type}});
  };
  const int time_acc = float_acc(times, "SCALAR", 1);
  acc[time_acc]["min"] = {times.front()}, acc[time_acc]["max"] = {times.back()};
  const int eye_acc = float_acc(eyes, "VEC3", 3);
  const int quat_acc = float_acc(quats, "VEC4", 4);
  // Weights: n keys × n targets, zero but for key i's target i.
  const uint64_t count = static_cast<uint64_t>(n) * n;
  const auto [wtype, wsize] = index_type(count - 1);
  std::vector<uint32_t> one_at(n);
  for (size_t i = 0; i < n; ++i) one_at[i] = static_cast<uint32_t>(i * n + i);
  const std::vector<float> ones(n, 1.f);
  const int ones_view = b.add(ones);
  const int weight_acc =
      add_acc({{"componentType", kFloat},
               {"count", count},
               {"type", "SCALAR"},
               {"sparse",
                {{"count", n},
                 {"indices", {{"bufferView", b.add(pack_indices(one_at, wsize))}, {"componentType", wtype}}},
                 {"values", {{"bufferView", ones_view}}}}}});

  json samplers = json::array(), channels = json::array();
  const auto channel = [&](int output, json target) {
    samplers.push_back({{"input", time_acc}, {"output", output}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1}, {"target", std::move(target)}});
  };
  channel(eye_acc, {{"node", 1}, {"path", "translation"}});
  channel(quat_acc, {{"node", 1}, {"path", "rotation"}});
  channel(weight_acc, {{"node", 0}, {"path", "weights"}});
  bool fov_varies = false;
  for (float f : yfov) fov_varies = fov_varies || f != yfov[0];
  if (fov_varies)
    channel(float_acc(yfov, "SCALAR", 1),
            {{"path", "pointer"},
             {"extensions", {{"KHR_animation_pointer", {{"pointer", "/cameras/0/perspective/yfov"}}}}}});

  json weights = json::array(), names = json::array();
  for (size_t i = 0; i < n; ++i)
    weights.push_back(i == 0 ? 1.0 : 0.0),
        names.push_back("frame " + std::to_string(options.first_frame + i));
  json prims = json::array();
  for (const json& p : primitives) prims.push_back(p);
  std::string name;
  for (const TriMesh& m : rest)
    if (!m.name.empty()) name += (name.empty() ? "" : "+") + m.name;
  const Camera& c0 = cameras[0];
  json doc = {
      {"asset", {{"version", "2.0"}, {"generator", "Anamorph shot.glb"}}},
      {"scene", 0},
      {"scenes", {{{"name", "shot"}, {"nodes", {0, 1}}}}},
      {"nodes",
       {{{"name", "model"}, {"mesh", 0}},
        {{"name", "camera"},
         {"camera", 0},
         {"translation", vec(eyes.data(), 3)},
         {"rotation", vec(quats.data(), 4)}}}},
      {"meshes",
       {{{"name", name.empty() ? "model" : name},
         {"primitives", prims},
         {"weights", weights},
         {"extras", {{"targetNames", names}}}}}},
      {"materials", materials},
      {"cameras",
       {{{"name", "camera"},
         {"type", "perspective"},
         {"perspective",
          {{"yfov", yfov[0]},
           {"aspectRatio", static_cast<double>(c0.width) * c0.fy / (static_cast<double>(c0.height) * c0.fx)},
           {"znear", znear},
           {"zfar", zfar}}}}}},
      {"animations", {{{"name", "shot"}, {"samplers", samplers}, {"channels", channels}}}},
      {"accessors", acc},
  };
  if (fov_varies) doc["extensionsUsed"] = {"KHR_animation_pointer"};
  if (!images.empty()) {
    doc["images"] = images;
    doc["samplers"] = {{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 10497}, {"wrapT", 10497}}};
    json textures = json::array();
    for (size_t k = 0; k < images.size(); ++k) textures.push_back({{"sampler", 0}, {"source", k}});
    doc["textures"] = textures;
  }
  b.bytes.resize((b.bytes.size() + 3) & ~size_t{3}, '\0');
  doc["bufferViews"] = b.views;
  doc["buffers"] = {{{"byteLength", b.bytes.size()}}};

  std::string js = doc.dump();
  js.resize((js.size() + 3) & ~size_t{3}, ' ');
  const uint64_t total = 12 + 8 + js.size() + 8 + b.bytes.size();
  if (total > std::numeric_limits<uint32_t>::max())
    throw InputError(who() + "the shot needs " + std::to_string(total >> 20) +
                     " MiB, more than a GLB holds (4 GiB)");
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    const auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    out.write("glTF", 4);
    u32(2), u32(static_cast<uint32_t>(total));
    u32(static_cast<uint32_t>(js.size())), out.write("JSON", 4),
        out.write(js.data(), static_cast<std::streamsize>(js.size()));
    u32(static_cast<uint32_t>(b.bytes.size())), out.write("BIN\0", 4);
    out.write(b.bytes.data(), static_cast<std::streamsize>(b.bytes.size()));
    out.close();
    if (!out) throw IoError("cannot write " + quoted(path) + " (disk full?)");
  });
}

ShotGlbWriter::ShotGlbWriter(fs::path path, std::vector<TriMesh> rest, const ShotGlbOptions& options)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.path = std::move(path);
  check_rest(s.path, rest);
  if (!std::isfinite(options.fps) || options.fps <= 0)
    throw InputError(s.who() + "fps must be positive, got " + std::to_string(options.fps));
  if (!std::isfinite(options.normal_tolerance) || options.normal_tolerance < 0)
    throw InputError(s.who() + "the normal tolerance must be >= 0");
  s.rest = std::move(rest);
  for (TriMesh& m : s.rest)
    if (m.normals.rows() > 0) io_detail::make_unit_normals(m.normals, m.vertices, m);
  s.options = options;
  s.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  s.hi = -s.lo;
  s.add_materials();
  s.add_rest();
}

ShotGlbWriter::~ShotGlbWriter() = default;

void ShotGlbWriter::add_frame(const Camera& camera, const std::vector<TriMesh>& deformed) {
  std::vector<const ShotVertices*> pos, nrm;
  for (const TriMesh& m : deformed) pos.push_back(&m.vertices), nrm.push_back(&m.normals);
  state_->add_frame(camera, pos, nrm);
}

void ShotGlbWriter::add_frame(const ShotGlbFrame& frame) {
  std::vector<const ShotVertices*> pos, nrm;
  for (size_t k = 0; k < frame.positions.size(); ++k) {
    pos.push_back(&frame.positions[k]);
    nrm.push_back(k < frame.normals.size() ? &frame.normals[k] : nullptr);
  }
  state_->add_frame(frame.camera, pos, nrm);
}

size_t ShotGlbWriter::frame_count() const { return state_->cameras.size(); }

void ShotGlbWriter::finish() {
  State& s = *state_;
  if (s.finished) throw InputError(s.who() + "finish called twice");
  if (s.cameras.empty()) throw InputError(s.who() + "the shot has no frames");
  s.write();
}

void write_shot_glb(const fs::path& path, const std::vector<TriMesh>& rest,
                    const std::vector<ShotGlbFrame>& frames, const ShotGlbOptions& options) {
  ShotGlbWriter writer(path, rest, options);
  for (const ShotGlbFrame& f : frames) writer.add_frame(f);
  writer.finish();
}

}  // namespace anamorph
