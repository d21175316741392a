// Internal to anamorph::io: the skinned-glTF reader, shared by gltf_skin.cpp (tinygltf compiled there,
// accessors, skins, meshes, materials, the parse) and gltf_anim.cpp (the node forest → the skeleton,
// animations → clips). tinygltf's types are only declared here; both .cpp files include tiny_gltf.h
// under the renamed namespace anamorph_tinygltf (gltf_skin.cpp says why).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "anamorph/model/mesh.h"
#include "anamorph/model/skeleton.h"
#include "gltf_skin.h"

namespace anamorph_tinygltf {
class Model;
struct Mesh;
struct Primitive;
struct Skin;
}  // namespace anamorph_tinygltf

namespace anamorph::io_detail {

namespace tg = ::anamorph_tinygltf;

// glTF's accessor component types (componentType; TINYGLTF_COMPONENT_TYPE_*).
inline constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kUInt = 5125, kFloat = 5126;

struct Access {
  const uint8_t* data = nullptr;
  size_t stride = 0, count = 0;
  int comps = 0, ctype = 0;
  bool normalized = false;

  double get(size_t i, int c) const;
  uint32_t get_uint(size_t i, int c) const;
};

// "'name'", or "kind index" for an unnamed item.
std::string name_or(const std::string& name, const char* kind, size_t index);
std::string skin_label(const std::string& name, size_t index);

// Reads one parsed file into a SkinnedGltf; fail() throws FormatError naming the file.
class SkinnedGltfReader {
 public:
  SkinnedGltfReader(const tg::Model& model, std::string file) : m_(model), file_(std::move(file)) {}

  SkinnedGltf read();

 private:
  // gltf_skin.cpp
  [[noreturn]] void fail(const std::string& what) const;
  Access access(int index, const std::string& what, std::initializer_list<int> types,
                std::initializer_list<int> ctypes) const;
  void read_inverse_binds();
  void visit_meshes(int root);
  std::vector<uint32_t> triangle_indices(const tg::Primitive& prim, size_t nv, const std::string& what) const;
  SkinWeights read_skin(const tg::Primitive& prim, const tg::Skin& skin, size_t skin_index, size_t nv,
                        const std::string& what);
  void read_primitive(size_t node_index, const tg::Mesh& mesh, size_t p);
  void place_rigid(size_t node_index, TriMesh& t);
  void read_material(const tg::Primitive& prim, TriMesh& t, const std::string& what);
  // gltf_anim.cpp
  std::string node_name(size_t n) const;
  Eigen::Matrix4d local_matrix(size_t n) const;
  Joint trs_of(size_t n) const;
  void build_forest();
  std::vector<int> scene_roots() const;
  void build_skeleton();
  void read_animations();

  const tg::Model& m_;
  std::string file_;
  SkinnedGltf out_;
  std::vector<int> parent_;
  std::vector<size_t> order_;
  std::vector<Eigen::Matrix4d> global_;
  std::vector<int> joint_of_node_;
  std::vector<size_t> node_of_joint_;
  size_t dropped_channels_ = 0, morph_primitives_ = 0, skipped_primitives_ = 0;
};

}  // namespace anamorph::io_detail
