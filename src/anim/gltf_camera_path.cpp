// glTF 2.0 camera animation: the animated camera node of a .gltf / .glb, sampled once per frame.
// Parsed with nlohmann-json and the GLB container read by hand (only nodes, cameras, animations,
// accessors and buffers matter here); the skins reader of a later module may replace this with
// tinygltf. Conventions (glTF 2.0 spec): Y-up, metres; a camera looks down its node's local −Z with +Y
// up; rotations are unit quaternions (x, y, z, w); sampler times in seconds.
#include "gltf_camera_path.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/core/error.h"

namespace anamorph::anim_detail {

using nlohmann::json;

namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

uint32_t u32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

struct Gltf {
  std::string file;
  json doc;
  std::vector<std::string> buffers;

  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError("camera path '" + file + "' (glTF): " + what);
  }
};

std::string base64_decode(const std::string& in, const Gltf& g) {
  auto val = [](char ch) -> int {
    if (ch >= 'A' && ch <= 'Z') return ch - 'A';
    if (ch >= 'a' && ch <= 'z') return ch - 'a' + 26;
    if (ch >= '0' && ch <= '9') return ch - '0' + 52;
    if (ch == '+') return 62;
    if (ch == '/') return 63;
    return -1;
  };
  std::string out;
  int acc = 0, bits = 0;
  for (char ch : in) {
    if (ch == '=') break;
    const int v = val(ch);
    if (v < 0) g.fail("bad base64 data in a buffer URI");
    acc = (acc << 6) | v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

Gltf load(const std::string& bytes, const std::filesystem::path& file) {
  Gltf g;
  g.file = file.string();
  std::string bin;
  bool has_bin = false;
  std::string text = bytes;
  if (bytes.size() >= 4 && u32(bytes, 0) == kGlbMagic) {
    if (bytes.size() < 20) g.fail("truncated GLB header");
    const uint32_t length = u32(bytes, 8);
    if (length > bytes.size()) g.fail("GLB length " + std::to_string(length) + " exceeds the file");
    size_t at = 12;
    text.clear();
    while (at + 8 <= length) {
      const uint32_t n = u32(bytes, at), type = u32(bytes, at + 4);
      if (n > length - at - 8) g.fail("GLB chunk runs past the end of the file");
      if (type == kChunkJson && text.empty()) text = bytes.substr(at + 8, n);
      if (type == kChunkBin && !has_bin) bin = bytes.substr(at + 8, n), has_bin = true;
      at += 8 + ((n + 3u) & ~3u);
    }
    if (text.empty()) g.fail("GLB without a JSON chunk");
  }
  try {
    g.doc = json::parse(text);
  } catch (const json::exception& e) {
    g.fail(std::string("not JSON (") + e.what() + ")");
  }
  if (!g.doc.is_object()) g.fail("not a glTF document");
  for (const json& b : g.doc.value("buffers", json::array())) {
    if (!b.is_object()) g.fail("a buffer is not an object");
    if (!b.contains("uri")) {
      if (!has_bin) g.fail("a buffer has no URI and there is no GLB binary chunk");
      g.buffers.push_back(bin);
      continue;
    }
    const std::string uri = b["uri"].get<std::string>();
    if (uri.rfind("data:", 0) == 0) {
      const size_t comma = uri.find(',');
      if (comma == std::string::npos || uri.substr(0, comma).find(";base64") == std::string::npos)
        g.fail("a data: URI that is not base64");
      g.buffers.push_back(base64_decode(uri.substr(comma + 1), g));
    } else {
      const std::filesystem::path p = file.parent_path() / uri;
      std::ifstream in(p, std::ios::binary);
      if (!in) g.fail("cannot open buffer '" + p.string() + "'");
      std::ostringstream ss;
      ss << in.rdbuf();
      g.buffers.push_back(ss.str());
    }
  }
  return g;
}

// An accessor's values as floats, `count` × components (normalized integers mapped as the spec says).
std::vector<float> read_accessor(const Gltf& g, size_t index, int* components) {
  const json& accessors = g.doc.value("accessors", json::array());
  if (index >= accessors.size()) g.fail("accessor " + std::to_string(index) + " does not exist");
  const json& a = accessors[index];
  const std::string where = "accessor " + std::to_string(index);
  if (a.contains("sparse")) g.fail(where + ": sparse accessors are not supported");
  static const std::map<std::string, int> kComponents = {
      {"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4}, {"MAT4", 16}};
  const auto type = kComponents.find(a.value("type", std::string()));
  if (type == kComponents.end()) g.fail(where + ": unsupported type");
  const int nc = type->second;
  *components = nc;
  const int ct = a.value("componentType", 0);
  const int size = ct == 5126 ? 4 : (ct == 5120 || ct == 5121) ? 1 : (ct == 5122 || ct == 5123) ? 2 : 0;
  if (size == 0) g.fail(where + ": unsupported component type " + std::to_string(ct));
  const size_t count = a.value("count", size_t{0});
  if (!a.contains("bufferView")) return std::vector<float>(count * nc, 0.0f);
  const json& views = g.doc.value("bufferViews", json::array());
  const size_t vi = a["bufferView"].get<size_t>();
  if (vi >= views.size()) g.fail(where + ": bufferView does not exist");
  const json& v = views[vi];
  const size_t bi = v.value("buffer", size_t{0});
  if (bi >= g.buffers.size()) g.fail(where + ": buffer does not exist");
  const std::string& buf = g.buffers[bi];
  const size_t stride = v.value("byteStride", size_t{0}) ? v["byteStride"].get<size_t>() : size_t(nc) * size;
  const size_t start = v.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0});
  const size_t view_end = v.value("byteOffset", size_t{0}) + v.value("byteLength", size_t{0});
  if (count > 0 && (view_end > buf.size() || start + (count - 1) * stride + size_t(nc) * size > view_end))
    g.fail(where + ": runs past its buffer view");
  std::vector<float> out(count * nc);
  for (size_t i = 0; i < count; ++i) {
    for (int c = 0; c < nc; ++c) {
      const char* p = buf.data() + start + i * stride + static_cast<size_t>(c) * size;
      float f = 0;
      if (ct == 5126)
        std::memcpy(&f, p, 4);
      else if (ct == 5120)
        f = std::max(static_cast<float>(*reinterpret_cast<const int8_t*>(p)) / 127.0f, -1.0f);
      else if (ct == 5121)
        f = static_cast<float>(*reinterpret_cast<const uint8_t*>(p)) / 255.0f;
      else if (ct == 5122) {
        int16_t s;
        std::memcpy(&s, p, 2);
        f = std::max(static_cast<float>(s) / 32767.0f, -1.0f);
      } else {
        uint16_t s;
        std::memcpy(&s, p, 2);
        f = static_cast<float>(s) / 65535.0f;
      }
      out[i * nc + c] = f;
    }
  }
  return out;
}

struct Sampler {
  std::vector<float> times, values;
  int components = 0;
  std::string interpolation = "LINEAR";
};

struct NodeChannels {
  const Sampler* translation = nullptr;
  const Sampler* rotation = nullptr;
  const Sampler* scale = nullptr;
};

// The sampler's value at time t (components values; rotations slerped where LINEAR).
Eigen::VectorXd sample(const Sampler& s, double t, bool rotation) {
  const int nc = s.components;
  const size_t n = s.times.size();
  const bool cubic = s.interpolation == "CUBICSPLINE";
  auto value = [&](size_t k) {
    Eigen::VectorXd v(nc);
    const size_t base = cubic ? (3 * k + 1) * nc : k * nc;
    for (int c = 0; c < nc; ++c) v(c) = s.values[base + c];
    return v;
  };
  if (t <= s.times[0] || n == 1) return value(0);
  if (t >= s.times[n - 1]) return value(n - 1);
  const size_t k =
      static_cast<size_t>(std::upper_bound(s.times.begin(), s.times.end(), static_cast<float>(t)) -
                          s.times.begin()) -
      1;
  const double t0 = s.times[k], t1 = s.times[k + 1], h = t1 - t0;
  const double u = h > 0 ? std::clamp((t - t0) / h, 0.0, 1.0) : 0.0;
  if (s.interpolation == "STEP") return value(k);
  if (cubic) {
    Eigen::VectorXd p0 = value(k), p1 = value(k + 1), m0(nc), m1(nc);
    for (int c = 0; c < nc; ++c) {
      m0(c) = h * s.values[(3 * k + 2) * nc + c];    // out-tangent of k
      m1(c) = h * s.values[(3 * (k + 1)) * nc + c];  // in-tangent of k + 1
    }
    const double u2 = u * u, u3 = u2 * u;
    Eigen::VectorXd r =
        (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1;
    if (rotation) r.normalize();
    return r;
  }
  if (rotation) {
    const Eigen::VectorXd a = value(k), b = value(k + 1);
    const Eigen::Quaterniond qa(a(3), a(0), a(1), a(2)), qb(b(3), b(0), b(1), b(2));
    const Eigen::Quaterniond q = qa.normalized().slerp(u, qb.normalized());
    Eigen::VectorXd r(4);
    r << q.x(), q.y(), q.z(), q.w();
    return r;
  }
  return (1 - u) * value(k) + u * value(k + 1);
}

Eigen::Vector3d vec3_of(const json& j, const Eigen::Vector3d& fallback) {
  if (!j.is_array() || j.size() != 3) return fallback;
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

// The node's local transform at time t.
Eigen::Matrix4d local_matrix(const json& node, const NodeChannels* ch, double t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.contains("matrix") && (!ch || (!ch->translation && !ch->rotation && !ch->scale))) {
    const json& a = node["matrix"];
    for (int i = 0; i < 16 && i < static_cast<int>(a.size()); ++i)
      m(i % 4, i / 4) = a[i].get<double>();  // column-major
    return m;
  }
  Eigen::Vector3d tr = vec3_of(node.value("translation", json()), Eigen::Vector3d::Zero());
  Eigen::Vector3d sc = vec3_of(node.value("scale", json()), Eigen::Vector3d::Ones());
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (node.contains("rotation") && node["rotation"].is_array() && node["rotation"].size() == 4) {
    const json& r = node["rotation"];
    q = Eigen::Quaterniond(r[3].get<double>(), r[0].get<double>(), r[1].get<double>(), r[2].get<double>());
  }
  if (ch && ch->translation) tr = sample(*ch->translation, t, false).head<3>();
  if (ch && ch->scale) sc = sample(*ch->scale, t, false).head<3>();
  if (ch && ch->rotation) {
    const Eigen::VectorXd r = sample(*ch->rotation, t, true);
    q = Eigen::Quaterniond(r(3), r(0), r(1), r(2));
  }
  m.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix() * sc.asDiagonal();
  m.topRightCorner<3, 1>() = tr;
  return m;
}

}  // namespace

bool looks_like_gltf(const std::string& bytes) {
  if (bytes.size() >= 4 && u32(bytes, 0) == kGlbMagic) return true;
  const size_t first = bytes.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || bytes[first] != '{' || bytes.find("\"asset\"") == std::string::npos)
    return false;
  try {
    const json j = json::parse(bytes);
    return j.is_object() && j.contains("asset") && !j.contains("keys") && !j.contains("camera_path");
  } catch (const json::exception&) {
    return false;
  }
}

CameraPath read_gltf_camera_path(const std::string& bytes, const std::filesystem::path& file, double fps,
                                 const Turn& turn) {
  if (!(fps > 0) || !std::isfinite(fps)) throw InputError("glTF camera path: fps must be positive");
  Gltf g = load(bytes, file);
  try {
    const json& nodes = g.doc.value("nodes", json::array());
    const json& cameras = g.doc.value("cameras", json::array());
    std::vector<int> parent(nodes.size(), -1);
    for (size_t i = 0; i < nodes.size(); ++i)
      for (const json& c : nodes[i].value("children", json::array())) {
        const size_t ci = c.get<size_t>();
        if (ci >= nodes.size() || parent[ci] != -1 || ci == i)
          g.fail("node " + std::to_string(i) + ": bad children");
        parent[ci] = static_cast<int>(i);
      }
    auto chain_of = [&](size_t n) {
      std::vector<size_t> chain;  // camera node first, root last
      for (int at = static_cast<int>(n); at >= 0; at = parent[static_cast<size_t>(at)]) {
        chain.push_back(static_cast<size_t>(at));
        if (chain.size() > nodes.size()) g.fail("the node hierarchy has a cycle");
      }
      return chain;
    };
    // Samplers of every animation, by (animation, node).
    std::vector<std::vector<Sampler>> samplers;
    std::vector<std::map<size_t, NodeChannels>> channels;
    const json& anims = g.doc.value("animations", json::array());
    for (size_t ai = 0; ai < anims.size(); ++ai) {
      const json& a = anims[ai];
      samplers.emplace_back();
      channels.emplace_back();
      for (const json& s : a.value("samplers", json::array())) {
        Sampler sm;
        int nc = 0;
        sm.times = read_accessor(g, s.at("input").get<size_t>(), &nc);
        if (nc != 1) g.fail("animation " + std::to_string(ai) + ": sampler input is not scalar");
        sm.values = read_accessor(g, s.at("output").get<size_t>(), &sm.components);
        sm.interpolation = s.value("interpolation", std::string("LINEAR"));
        if (sm.interpolation != "LINEAR" && sm.interpolation != "STEP" && sm.interpolation != "CUBICSPLINE")
          g.fail("animation " + std::to_string(ai) + ": unknown interpolation " + sm.interpolation);
        const size_t per = sm.interpolation == "CUBICSPLINE" ? 3 : 1;
        if (sm.times.empty() || sm.values.size() < sm.times.size() * per * static_cast<size_t>(sm.components))
          g.fail("animation " + std::to_string(ai) + ": a sampler has no keys or too few values");
        for (size_t k = 0; k < sm.times.size(); ++k)
          if (!std::isfinite(sm.times[k]) || (k > 0 && !(sm.times[k] > sm.times[k - 1])))
            g.fail("animation " + std::to_string(ai) + ": key " + std::to_string(k) +
                   ": times must increase");
        samplers.back().push_back(std::move(sm));
      }
    }
    for (size_t ai = 0; ai < anims.size(); ++ai)
      for (const json& c : anims[ai].value("channels", json::array())) {
        const size_t si = c.at("sampler").get<size_t>();
        if (si >= samplers[ai].size())
          g.fail("animation " + std::to_string(ai) + ": channel sampler does not exist");
        const json& target = c.at("target");
        if (!target.contains("node")) continue;
        const size_t node = target["node"].get<size_t>();
        const std::string p = target.value("path", std::string());
        const Sampler* s = &samplers[ai][si];
        NodeChannels& nc = channels[ai][node];
        if (p == "translation" && s->components == 3) nc.translation = s;
        if (p == "rotation" && s->components == 4) nc.rotation = s;
        if (p == "scale" && s->components == 3) nc.scale = s;
      }
    // The camera: the first perspective camera node an animation moves, else the first one (a still).
    std::optional<size_t> cam_node;
    std::optional<size_t> anim;
    for (size_t n = 0; n < nodes.size() && !anim; ++n) {
      if (!nodes[n].contains("camera")) continue;
      const size_t ci = nodes[n]["camera"].get<size_t>();
      if (ci >= cameras.size() || cameras[ci].value("type", std::string()) != "perspective") continue;
      if (!cam_node) cam_node = n;
      for (size_t ai = 0; ai < channels.size() && !anim; ++ai)
        for (size_t at : chain_of(n))
          if (channels[ai].count(at)) {
            cam_node = n, anim = ai;
            break;
          }
    }
    if (!cam_node) g.fail("no perspective camera node");
    const json& camera = cameras[nodes[*cam_node]["camera"].get<size_t>()];
    const double yfov = camera.at("perspective").at("yfov").get<double>();
    const std::vector<size_t> chain = chain_of(*cam_node);
    double end = 0;
    if (anim)
      for (size_t at : chain)
        if (channels[*anim].count(at)) {
          const NodeChannels& nc = channels[*anim].at(at);
          for (const Sampler* s : {nc.translation, nc.rotation, nc.scale})
            if (s) end = std::max(end, static_cast<double>(s->times.back()));
        }
    CameraPath path;
    path.fps = fps;
    path.interpolation = PathInterpolation::kLinear;
    const int frames = static_cast<int>(std::floor(end * fps + 1e-9)) + 1;
    if (frames > 10'000'000) g.fail("the animation is too long");
    for (int f = 0; f < frames; ++f) {
      const double t = f / fps;
      Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
      for (size_t at : chain) {
        const NodeChannels* ch = anim && channels[*anim].count(at) ? &channels[*anim].at(at) : nullptr;
        world = local_matrix(nodes[at], ch, t) * world;
      }
      if (!world.allFinite()) g.fail("frame " + std::to_string(f) + ": the camera's transform is not finite");
      Eigen::Matrix3d r = world.topLeftCorner<3, 3>();
      for (int c = 0; c < 3; ++c) {
        const double n = r.col(c).norm();
        if (!(n > 1e-12)) g.fail("frame " + std::to_string(f) + ": the camera's transform is singular");
        r.col(c) /= n;  // a camera node's scale does not change its view
      }
      const double det = r.determinant();
      const double ortho = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (std::abs(det - 1) > 1e-3 || ortho > 1e-3)
        g.fail("frame " + std::to_string(f) + ": the camera's transform is not rigid (det " +
               std::to_string(det) + ")");
      // glTF camera axes (x right, y up, looking down −z) → OpenCV (x right, y down, z forward).
      const Eigen::Matrix3d c2w_cv = r * Eigen::Vector3d(1, -1, -1).asDiagonal();
      CameraKey key;
      key.t = t;
      key.pose.eye = turn.point(world.topRightCorner<3, 1>());
      key.pose.rotation = turn.rotation(c2w_cv.transpose());
      key.pose.fov_y = yfov;
      path.keys.push_back(std::move(key));
    }
    path.frames = frames;
    return path;
  } catch (const json::exception& e) {
    g.fail(std::string("malformed (") + e.what() + ")");
  }
}

}  // namespace anamorph::anim_detail
