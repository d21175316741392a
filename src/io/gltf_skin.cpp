// Skinned, animated glTF 2.0 through tinygltf (Debian's libtinygltf-dev), which is compiled here.
// tinygltf parses the JSON, the GLB container, data URIs and external buffers; everything after
// that (accessor bounds, the node forest, skins, samplers, the repairs) is checked by the reader
// (SkinnedGltfReader, gltf_read.h), since tinygltf leaves most of it to the caller. See docs/design.md,
// "Skinned characters: data and files".
//
// [SECTION] Accessors: bounds-checked reads of any component type, normalised integers included
// [SECTION] Reading: skins → inverse binds and weights, meshes, materials; parsing with tinygltf
// (The node forest → skeleton and animations → clips are in gltf_anim.cpp; writing is in
// gltf_skin_write.cpp, without tinygltf.)
#include "gltf_skin.h"

// tinygltf is compiled here, from Debian's header, under a namespace of our own: libdraco (which
// assimp links) exports the symbols of an older, ABI-incompatible tinygltf of its own, and would
// interpose on Debian's libtinygltf.so (a crash freeing its strings); renamed, neither sees the other.
// Images are decoded by OpenCV (decode_image), so tinygltf's stb_image stays out.
#define tinygltf anamorph_tinygltf  // NOLINT(readability-identifier-naming): renames the namespace
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#include <tiny_gltf.h>
#undef tinygltf

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "gltf_detail.h"
#include "gltf_read.h"

namespace anamorph::io_detail {

namespace fs = std::filesystem;

// gltf_read.h names glTF's component types by their numbers; tinygltf agrees.
static_assert(kByte == TINYGLTF_COMPONENT_TYPE_BYTE && kUByte == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
              kShort == TINYGLTF_COMPONENT_TYPE_SHORT && kUShort == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
              kUInt == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT && kFloat == TINYGLTF_COMPONENT_TYPE_FLOAT);

namespace {

// ---------------------------------------------------------------------------------------------------
// [SECTION] Accessors
// ---------------------------------------------------------------------------------------------------

int component_bytes(int ctype) {
  switch (ctype) {
    case kByte:
    case kUByte:
      return 1;
    case kShort:
    case kUShort:
      return 2;
    case kUInt:
    case kFloat:
      return 4;
    default:
      return 0;
  }
}

int type_components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;  // MAT2/MAT3 have column padding for small types; nothing here uses them
  }
}

}  // namespace

double Access::get(size_t i, int c) const {
  const uint8_t* p = data + i * stride + static_cast<size_t>(c * component_bytes(ctype));
  switch (ctype) {
    case kFloat: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case kUInt: {
      uint32_t u;
      std::memcpy(&u, p, 4);
      return u;
    }
    case kUShort: {
      uint16_t u;
      std::memcpy(&u, p, 2);
      return normalized ? u / 65535.0 : u;
    }
    case kShort: {
      int16_t s;
      std::memcpy(&s, p, 2);
      return normalized ? std::max(s / 32767.0, -1.0) : s;
    }
    case kUByte:
      return normalized ? p[0] / 255.0 : p[0];
    case kByte: {
      const auto s = static_cast<int8_t>(p[0]);
      return normalized ? std::max(s / 127.0, -1.0) : s;
    }
    default:
      return 0.0;
  }
}

uint32_t Access::get_uint(size_t i, int c) const {
  const bool was = normalized;
  const_cast<Access*>(this)->normalized = false;
  const double v = get(i, c);
  const_cast<Access*>(this)->normalized = was;
  return static_cast<uint32_t>(v);
}

std::string name_or(const std::string& name, const char* kind, size_t index) {
  return name.empty() ? std::string(kind) + " " + std::to_string(index) : "'" + name + "'";
}

std::string skin_label(const std::string& name, size_t index) {
  return name.empty() ? "skin " + std::to_string(index) : "skin '" + name + "'";
}

// ---------------------------------------------------------------------------------------------------
// [SECTION] Reading
// ---------------------------------------------------------------------------------------------------

namespace {

// tinygltf's file access, restricted to regular files (a buffer URI naming /dev/zero or a FIFO must not
// hang the reader); nothing is written through it.
bool fs_exists(const std::string& file, void*) {
  std::error_code ec;
  return fs::is_regular_file(fs::path(file), ec);
}
std::string fs_expand(const std::string& file, void*) { return file; }
bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& file, void*) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::path(file), ec)) {
    if (err) *err += "'" + file + "' is not a regular file\n";
    return false;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    if (err) *err += "cannot open '" + file + "'\n";
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}
bool fs_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; }

// Images are kept as their encoded bytes; decode_image (OpenCV) decodes the ones a material uses.
bool keep_image_bytes(tg::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void*) {
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->as_is = true;
  return true;
}

}  // namespace

SkinnedGltf SkinnedGltfReader::read() {
  build_forest();
  build_skeleton();
  read_inverse_binds();
  for (int root : scene_roots()) visit_meshes(root);
  if (out_.meshes.empty()) fail("no triangles");
  read_animations();
  if (dropped_channels_ > 0)
    out_.warnings.push_back(std::to_string(dropped_channels_) +
                            " animation channel(s) dropped: they move morph-target weights or nodes that "
                            "are not joints");
  if (morph_primitives_ > 0)
    out_.warnings.push_back(std::to_string(morph_primitives_) +
                            " primitive(s) with morph targets: targets ignored");
  if (skipped_primitives_ > 0)
    out_.warnings.push_back(std::to_string(skipped_primitives_) +
                            " primitive(s) of points or lines skipped (not triangles)");
  return std::move(out_);
}

void SkinnedGltfReader::fail(const std::string& what) const {
  throw FormatError("cannot read mesh '" + file_ + "': " + what);
}

Access SkinnedGltfReader::access(int index, const std::string& what, std::initializer_list<int> types,
                                 std::initializer_list<int> ctypes) const {
  if (index < 0 || static_cast<size_t>(index) >= m_.accessors.size())
    fail(what + ": accessor " + std::to_string(index) + " does not exist");
  const tg::Accessor& a = m_.accessors[static_cast<size_t>(index)];
  const std::string where = what + " (accessor " + std::to_string(index) + ")";
  if (std::find(types.begin(), types.end(), a.type) == types.end())
    fail(where + ": wrong accessor type " + std::to_string(a.type));
  if (std::find(ctypes.begin(), ctypes.end(), a.componentType) == ctypes.end())
    fail(where + ": wrong component type " + std::to_string(a.componentType));
  if (a.sparse.isSparse) fail(where + ": sparse accessors are not supported");
  Access r;
  r.comps = type_components(a.type);
  r.ctype = a.componentType;
  r.normalized = a.normalized;
  r.count = a.count;
  const size_t elem = static_cast<size_t>(r.comps) * static_cast<size_t>(component_bytes(r.ctype));
  if (elem == 0) fail(where + ": unsupported accessor layout");
  if (r.count == 0) return r;
  if (a.bufferView < 0 || static_cast<size_t>(a.bufferView) >= m_.bufferViews.size())
    fail(where + ": no bufferView (" + std::to_string(a.bufferView) + ")");
  const tg::BufferView& bv = m_.bufferViews[static_cast<size_t>(a.bufferView)];
  if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= m_.buffers.size())
    fail(where + ": bufferView " + std::to_string(a.bufferView) + " names buffer " +
         std::to_string(bv.buffer) + ", which does not exist");
  const auto& data = m_.buffers[static_cast<size_t>(bv.buffer)].data;
  if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset)
    fail(where + ": bufferView " + std::to_string(a.bufferView) + " lies outside its buffer");
  r.stride = bv.byteStride != 0 ? bv.byteStride : elem;
  if (r.stride < elem)
    fail(where + ": byteStride " + std::to_string(bv.byteStride) + " is less than an element");
  const size_t len = bv.byteLength;
  if (a.byteOffset > len || elem > len - a.byteOffset ||
      (r.count - 1) > (len - a.byteOffset - elem) / r.stride)
    fail(where + ": " + std::to_string(r.count) + " elements do not fit in bufferView " +
         std::to_string(a.bufferView));
  r.data = data.data() + bv.byteOffset + a.byteOffset;
  return r;
}

void SkinnedGltfReader::read_inverse_binds() {
  Skeleton& sk = out_.character.skeleton;
  const size_t nj = sk.joints.size();
  sk.inverse_bind.assign(nj, Eigen::Matrix4d::Identity());
  std::vector<int> set_by(nj, -1);
  for (size_t s = 0; s < m_.skins.size(); ++s) {
    const tg::Skin& skin = m_.skins[s];
    const std::string sname = skin_label(skin.name, s);
    Access a;
    if (skin.inverseBindMatrices >= 0) {
      a = access(skin.inverseBindMatrices, sname + " inverseBindMatrices", {TINYGLTF_TYPE_MAT4}, {kFloat});
      if (a.count < skin.joints.size())
        fail(sname + ": " + std::to_string(a.count) + " inverse bind matrices for " +
             std::to_string(skin.joints.size()) + " joints");
    }
    for (size_t k = 0; k < skin.joints.size(); ++k) {
      const auto node = static_cast<size_t>(skin.joints[k]);
      const auto j = static_cast<size_t>(joint_of_node_[node]);
      Eigen::Matrix4d ib = Eigen::Matrix4d::Identity();
      if (a.count > 0)
        for (int e = 0; e < 16; ++e) ib(e % 4, e / 4) = a.get(k, e);
      const Eigen::Matrix3d lin = ib.topLeftCorner<3, 3>();
      const double size = lin.norm() / std::sqrt(3.0);
      if (!ib.allFinite() || !(std::abs(lin.determinant()) > 1e-12 * size * size * size))
        fail(sname + ": the inverse bind matrix of joint " + node_name(node) + " is singular or not finite");
      if (ib.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
        fail(sname + ": the inverse bind matrix of joint " + node_name(node) + " is not affine (last row)");
      if (set_by[j] >= 0) {
        const double scale = std::max(1.0, sk.inverse_bind[j].cwiseAbs().maxCoeff());
        if ((sk.inverse_bind[j] - ib).cwiseAbs().maxCoeff() > 1e-6 * scale)
          fail("skins " + std::to_string(set_by[j]) + " and " + std::to_string(s) + " give joint " +
               node_name(node) + " different inverse bind matrices (one skeleton per model)");
        continue;
      }
      sk.inverse_bind[j] = ib;
      set_by[j] = static_cast<int>(s);
    }
  }
  // Ancestors that no skin lists: bound where they rest (they carry no weights).
  for (size_t j = 0; j < nj; ++j)
    if (set_by[j] < 0) {
      const Eigen::Matrix4d& g = global_[node_of_joint_[j]];
      if (std::abs(g.topLeftCorner<3, 3>().determinant()) > 1e-300) sk.inverse_bind[j] = g.inverse();
    }
}

void SkinnedGltfReader::visit_meshes(int root) {
  std::vector<size_t> stack{static_cast<size_t>(root)};
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    const tg::Node& node = m_.nodes[i];
    if (node.mesh >= 0) {
      if (static_cast<size_t>(node.mesh) >= m_.meshes.size())
        fail(node_name(i) + ": mesh " + std::to_string(node.mesh) + " does not exist");
      if (node.skin >= 0 && static_cast<size_t>(node.skin) >= m_.skins.size())
        fail(node_name(i) + ": skin " + std::to_string(node.skin) + " does not exist");
      const tg::Mesh& mesh = m_.meshes[static_cast<size_t>(node.mesh)];
      for (size_t p = 0; p < mesh.primitives.size(); ++p) read_primitive(i, mesh, p);
    }
    const auto& ch = node.children;
    for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(static_cast<size_t>(*it));
  }
}

std::vector<uint32_t> SkinnedGltfReader::triangle_indices(const tg::Primitive& prim, size_t nv,
                                                          const std::string& what) const {
  std::vector<uint32_t> idx;
  if (prim.indices >= 0) {
    const Access a =
        access(prim.indices, what + " indices", {TINYGLTF_TYPE_SCALAR}, {kUByte, kUShort, kUInt});
    idx.resize(a.count);
    for (size_t k = 0; k < a.count; ++k) {
      idx[k] = a.get_uint(k, 0);
      if (idx[k] >= nv)
        fail(what + ": index " + std::to_string(k) + " refers to vertex " + std::to_string(idx[k]) + " of " +
             std::to_string(nv));
    }
  } else {
    idx.resize(nv);
    for (size_t k = 0; k < nv; ++k) idx[k] = static_cast<uint32_t>(k);
  }
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  std::vector<uint32_t> tri;
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    tri.assign(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(idx.size() / 3 * 3));
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t k = 0; k + 2 < idx.size(); ++k) {
      const bool even = k % 2 == 0;
      tri.insert(tri.end(), {idx[even ? k : k + 1], idx[even ? k + 1 : k], idx[k + 2]});
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
    for (size_t k = 1; k + 1 < idx.size(); ++k) tri.insert(tri.end(), {idx[0], idx[k], idx[k + 1]});
  }
  return tri;
}

// Per-vertex joints and weights of a skinned primitive, joints remapped to the skeleton; weights
// not summing to 1 (or negative, or not finite) are normalised and counted.
SkinWeights SkinnedGltfReader::read_skin(const tg::Primitive& prim, const tg::Skin& skin, size_t skin_index,
                                         size_t nv, const std::string& what) {
  SkinWeights w;
  w.joints = Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(static_cast<Eigen::Index>(nv), 8);
  w.weights =
      Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(static_cast<Eigen::Index>(nv), 8);
  double tolerance = 0.0;
  bool integer = false;
  for (int set = 0; set < 2; ++set) {
    const std::string js = "JOINTS_" + std::to_string(set), ws = "WEIGHTS_" + std::to_string(set);
    const auto ji = prim.attributes.find(js), wi = prim.attributes.find(ws);
    if (ji == prim.attributes.end() && wi == prim.attributes.end()) continue;
    if (ji == prim.attributes.end() || wi == prim.attributes.end())
      fail(what + ": " + (ji == prim.attributes.end() ? ws + " without " + js : js + " without " + ws));
    const Access ja = access(ji->second, what + " " + js, {TINYGLTF_TYPE_VEC4}, {kUByte, kUShort});
    Access wa = access(wi->second, what + " " + ws, {TINYGLTF_TYPE_VEC4}, {kFloat, kUByte, kUShort});
    if (ja.count != nv || wa.count != nv)
      fail(what + ": " + js + "/" + ws + " have " + std::to_string(ja.count) + "/" +
           std::to_string(wa.count) + " elements for " + std::to_string(nv) + " vertices");
    if (wa.ctype != kFloat) {
      wa.normalized = true;  // integer weights are normalised by definition
      integer = true;
      tolerance = std::max(tolerance, wa.ctype == kUByte ? 0.5 / 255 : 0.5 / 65535);
    } else {
      tolerance = std::max(tolerance, 1e-5);
    }
    for (size_t v = 0; v < nv; ++v)
      for (int c = 0; c < 4; ++c) {
        const uint32_t j = ja.get_uint(v, c);
        if (j >= skin.joints.size())
          fail(what + ": vertex " + std::to_string(v) + " has " + js + " index " + std::to_string(j) +
               ", out of range (" + skin_label(skin.name, skin_index) + " has " +
               std::to_string(skin.joints.size()) + " joints)");
        const Eigen::Index slot = Eigen::Index{set} * 4 + c;
        w.joints(static_cast<Eigen::Index>(v), slot) = joint_of_node_[static_cast<size_t>(skin.joints[j])];
        w.weights(static_cast<Eigen::Index>(v), slot) = static_cast<float>(wa.get(v, c));
      }
  }
  for (Eigen::Index v = 0; v < w.weights.rows(); ++v) {
    bool bad = false;
    double sum = 0.0;
    for (int k = 0; k < 8; ++k) {
      float& x = w.weights(v, k);
      if (!std::isfinite(x) || x < 0.f) {
        x = 0.f;
        bad = true;
      }
      sum += x;
    }
    if (!(sum > 0.0)) {
      w.weights(v, 0) = 1.f;
      for (int k = 1; k < 8; ++k) w.weights(v, k) = 0.f;
      ++out_.weights_normalised;
      continue;
    }
    bad = bad || std::abs(sum - 1.0) > tolerance;
    if (bad || integer)
      for (int k = 0; k < 8; ++k) w.weights(v, k) = static_cast<float>(w.weights(v, k) / sum);
    if (bad) ++out_.weights_normalised;
  }
  return w;
}

void SkinnedGltfReader::read_primitive(size_t node_index, const tg::Mesh& mesh, size_t p) {
  const tg::Node& node = m_.nodes[node_index];
  const tg::Primitive& prim = mesh.primitives[p];
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    ++skipped_primitives_;
    return;
  }
  if (!prim.targets.empty()) ++morph_primitives_;
  TriMesh t;
  t.name = !mesh.name.empty() ? mesh.name : node.name;
  const std::string what =
      "mesh " + name_or(t.name, "mesh", static_cast<size_t>(node.mesh)) + " primitive " + std::to_string(p);
  const auto pos = prim.attributes.find("POSITION");
  if (pos == prim.attributes.end()) fail(what + ": no POSITION");
  const Access pa = access(pos->second, what + " POSITION", {TINYGLTF_TYPE_VEC3}, {kFloat});
  const size_t nv = pa.count;
  const auto rows = static_cast<Eigen::Index>(nv);
  t.vertices.resize(rows, 3);
  for (size_t v = 0; v < nv; ++v)
    for (int c = 0; c < 3; ++c) {
      const double x = pa.get(v, c);
      if (!std::isfinite(x))
        fail(what + ": vertex " + std::to_string(v) + " is not finite (NaN or infinite coordinate)");
      t.vertices(static_cast<Eigen::Index>(v), c) = static_cast<float>(x);
    }
  const auto attribute = [&](const char* name, std::initializer_list<int> types,
                             std::initializer_list<int> ctypes) -> std::optional<Access> {
    const auto it = prim.attributes.find(name);
    if (it == prim.attributes.end()) return std::nullopt;
    Access a = access(it->second, what + " " + name, types, ctypes);
    if (a.count != nv)
      fail(what + ": " + name + " has " + std::to_string(a.count) + " elements for " + std::to_string(nv) +
           " vertices");
    if (a.ctype != kFloat) a.normalized = true;
    return a;
  };
  if (const auto na = attribute("NORMAL", {TINYGLTF_TYPE_VEC3}, {kFloat})) {
    t.normals.resize(rows, 3);
    for (size_t v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c)
        t.normals(static_cast<Eigen::Index>(v), c) = static_cast<float>(na->get(v, c));
  }
  if (const auto ua = attribute("TEXCOORD_0", {TINYGLTF_TYPE_VEC2}, {kFloat, kUByte, kUShort})) {
    t.uvs.resize(rows, 2);
    for (size_t v = 0; v < nv; ++v)
      t.uvs.row(static_cast<Eigen::Index>(v)) << static_cast<float>(ua->get(v, 0)),
          static_cast<float>(1.0 - ua->get(v, 1));
  }
  if (const auto ca =
          attribute("COLOR_0", {TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, {kFloat, kUByte, kUShort})) {
    t.colors.resize(rows, 4);
    for (size_t v = 0; v < nv; ++v) {
      const auto r = static_cast<Eigen::Index>(v);
      for (int c = 0; c < 3; ++c) t.colors(r, c) = linear_to_srgb(static_cast<float>(ca->get(v, c)));
      t.colors(r, 3) = ca->comps == 4 ? static_cast<float>(ca->get(v, 3)) : 1.f;
    }
  }
  const std::vector<uint32_t> tri = triangle_indices(prim, nv, what);
  if (tri.empty()) return;
  t.faces.resize(static_cast<Eigen::Index>(tri.size() / 3), 3);
  for (size_t f = 0; f < tri.size() / 3; ++f)
    for (int c = 0; c < 3; ++c)
      t.faces(static_cast<Eigen::Index>(f), c) = static_cast<int>(tri[f * 3 + static_cast<size_t>(c)]);
  read_material(prim, t, what);

  const bool skinned = node.skin >= 0 && prim.attributes.count("JOINTS_0") > 0;
  if (skinned) {
    // Bind space, as stored: glTF ignores a skinned mesh node's own transform.
    const auto s = static_cast<size_t>(node.skin);
    t.skin = read_skin(prim, m_.skins[s], s, nv, what);
  } else {
    place_rigid(node_index, t);
  }
  out_.meshes.push_back(std::move(t));
}

// An unskinned mesh is placed by its node's transform; under a joint it follows that joint rigidly
// (weight 1), its vertices carried to bind space: v' = IB_j⁻¹ · G_j⁻¹ · G_node · v.
void SkinnedGltfReader::place_rigid(size_t node_index, TriMesh& t) {
  int joint = -1;
  for (int a = static_cast<int>(node_index); a >= 0 && joint < 0; a = parent_[static_cast<size_t>(a)])
    joint = joint_of_node_[static_cast<size_t>(a)];
  Eigen::Matrix4d to = global_[node_index];
  if (joint >= 0) {
    const auto j = static_cast<size_t>(joint);
    to = (global_[node_of_joint_[j]] * out_.character.skeleton.inverse_bind[j]).inverse() * to;
    if (!to.allFinite()) fail(node_name(node_index) + ": its joint's rest transform is not invertible");
    t.skin.joints = Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor>::Constant(t.vertices.rows(), 8, 0);
    t.skin.joints.col(0).setConstant(joint);
    t.skin.weights = Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(t.vertices.rows(), 8);
    t.skin.weights.col(0).setOnes();
  }
  if (to == Eigen::Matrix4d::Identity()) return;
  const Eigen::Matrix3d lin = to.topLeftCorner<3, 3>();
  const Eigen::Vector3d off = to.topRightCorner<3, 1>();
  for (Eigen::Index v = 0; v < t.vertices.rows(); ++v)
    t.vertices.row(v) = (lin * t.vertices.row(v).transpose().cast<double>() + off).cast<float>().transpose();
  if (t.normals.rows() > 0) {
    const Eigen::Matrix3d nm = lin.inverse().transpose();
    for (Eigen::Index v = 0; v < t.normals.rows(); ++v) {
      const Eigen::Vector3d n = nm * t.normals.row(v).transpose().cast<double>();
      const double len = n.norm();
      t.normals.row(v) = (len > 0 && std::isfinite(len) ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero())
                             .cast<float>()
                             .transpose();
    }
  }
  if (lin.determinant() < 0) t.faces.col(1).swap(t.faces.col(2));  // mirrored: keep counter-clockwise
}

void SkinnedGltfReader::read_material(const tg::Primitive& prim, TriMesh& t, const std::string& what) {
  if (prim.material < 0) return;
  if (static_cast<size_t>(prim.material) >= m_.materials.size())
    fail(what + ": material " + std::to_string(prim.material) + " does not exist");
  const tg::PbrMetallicRoughness& pbr = m_.materials[static_cast<size_t>(prim.material)].pbrMetallicRoughness;
  if (pbr.baseColorFactor.size() == 4)
    for (int c = 0; c < 4; ++c) {
      const auto f = static_cast<float>(pbr.baseColorFactor[static_cast<size_t>(c)]);
      t.base_color_factor[c] = c < 3 ? linear_to_srgb(f) : f;
    }
  const int tex = pbr.baseColorTexture.index;
  if (tex < 0) return;
  if (static_cast<size_t>(tex) >= m_.textures.size())
    fail(what + ": texture " + std::to_string(tex) + " does not exist");
  const int src = m_.textures[static_cast<size_t>(tex)].source;
  if (src < 0 || static_cast<size_t>(src) >= m_.images.size())
    fail(what + ": texture " + std::to_string(tex) + " has no image");
  const tg::Image& img = m_.images[static_cast<size_t>(src)];
  const std::string iname = img.uri.empty() ? "image " + std::to_string(src) : "'" + img.uri + "'";
  if (img.image.empty()) fail(what + ": texture " + iname + " is missing or empty");
  t.base_color_texture = decode_image(img.image.data(), img.image.size(), file_ + " texture " + iname);
  t.base_color_path = img.uri.rfind("data:", 0) == 0 ? "" : img.uri;
}

namespace {

SkinnedGltf parse(const uint8_t* data, size_t size, bool binary, const fs::path& name,
                  const fs::path& base_dir) {
  tg::TinyGLTF loader;
  loader.SetImageLoader(&keep_image_bytes, nullptr);
  loader.SetFsCallbacks(tg::FsCallbacks{&fs_exists, &fs_expand, &fs_read, &fs_write, nullptr});
  tg::Model model;
  std::string err, warn;
  const std::string base = base_dir.string();
  if (size > static_cast<size_t>(std::numeric_limits<unsigned int>::max()))
    throw FormatError("cannot read mesh '" + name.string() + "': larger than 4 GiB");
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, data, static_cast<unsigned int>(size), base)
             : loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(data),
                                          static_cast<unsigned int>(size), base);
  if (!ok) {
    std::string why = err.empty() ? warn : err;
    while (!why.empty() && (why.back() == '\n' || why.back() == '\r')) why.pop_back();
    std::replace(why.begin(), why.end(), '\n', ';');
    throw FormatError("cannot read mesh '" + name.string() +
                      "': " + (why.empty() ? "tinygltf could not parse it" : why));
  }
  return SkinnedGltfReader(model, name.string()).read();
}

}  // namespace

bool gltf_has_skins(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::string json;
  char magic[4] = {};
  in.read(magic, 4);
  if (in.gcount() == 4 && std::memcmp(magic, "glTF", 4) == 0) {
    uint32_t header[4] = {};  // version, length, chunk length, chunk type
    in.read(reinterpret_cast<char*>(header), sizeof header);
    if (in.gcount() != sizeof header || header[3] != 0x4E4F534Au) return false;  // "JSON"
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec || header[2] > size) return false;
    json.resize(header[2]);
    in.read(json.data(), static_cast<std::streamsize>(json.size()));
  } else {
    in.seekg(0);
    json.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // "skins" must occur as a key holding a non-empty array; a plain scan decides most files without a parse.
  size_t at = json.find("\"skins\"");
  while (at != std::string::npos) {
    size_t k = json.find_first_not_of(" \t\r\n", at + 7);
    if (k != std::string::npos && json[k] == ':') {
      k = json.find_first_not_of(" \t\r\n", k + 1);
      if (k != std::string::npos && json[k] == '[') {
        k = json.find_first_not_of(" \t\r\n", k + 1);
        if (k != std::string::npos && json[k] != ']') return true;
      }
    }
    at = json.find("\"skins\"", at + 7);
  }
  return false;
}

SkinnedGltf read_skinned_gltf_memory(const uint8_t* data, size_t size, bool binary, const fs::path& name,
                                     const fs::path& base_dir) {
  return parse(data, size, binary, name, base_dir);
}

SkinnedGltf read_skinned_gltf(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read mesh '" + path.string() + "': cannot open it");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const bool binary = bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0;
  return parse(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), binary, path,
               path.parent_path());
}

}  // namespace anamorph::io_detail
