// The skinned-glTF reader's nodes and animations (SkinnedGltfReader, gltf_read.h): node transforms
// (a matrix or TRS), the node forest with its rest transforms, the scene's roots, the skeleton (every
// skin's joints and their ancestors, parents first) and animations → clips (channels on joints;
// LINEAR, STEP and CUBICSPLINE samplers). Skins, meshes and the parse itself are in gltf_skin.cpp.

// tinygltf's declarations only, with the macros gltf_skin.cpp compiles it with (the class layouts
// must agree): see there for the renamed namespace.
#define tinygltf anamorph_tinygltf  // NOLINT(readability-identifier-naming): renames the namespace
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#include <tiny_gltf.h>
#undef tinygltf

#include <Eigen/Geometry>
#include <cmath>

#include "gltf_read.h"

namespace anamorph::io_detail {

std::string SkinnedGltfReader::node_name(size_t n) const { return name_or(m_.nodes[n].name, "node", n); }

Eigen::Matrix4d SkinnedGltfReader::local_matrix(size_t n) const {
  const tg::Node& node = m_.nodes[n];
  Eigen::Matrix4d mat = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int k = 0; k < 16; ++k) mat(k % 4, k / 4) = node.matrix[static_cast<size_t>(k)];
  } else {
    const Joint j = trs_of(n);
    mat.topLeftCorner<3, 3>() = j.rotation.toRotationMatrix() * j.scale.asDiagonal();
    mat.topRightCorner<3, 1>() = j.translation;
  }
  if (!mat.allFinite()) fail(node_name(n) + ": transform is not finite");
  return mat;
}

// A node's rest TRS: as stored, or decomposed from its matrix (glTF requires it decomposable).
Joint SkinnedGltfReader::trs_of(size_t n) const {
  const tg::Node& node = m_.nodes[n];
  Joint j;
  if (node.matrix.size() == 16) {
    Eigen::Matrix4d mat;
    for (int k = 0; k < 16; ++k) mat(k % 4, k / 4) = node.matrix[static_cast<size_t>(k)];
    j.translation = mat.topRightCorner<3, 1>();
    Eigen::Matrix3d a = mat.topLeftCorner<3, 3>();
    for (int c = 0; c < 3; ++c) j.scale[c] = a.col(c).norm();
    if (a.determinant() < 0) j.scale[0] = -j.scale[0];
    for (int c = 0; c < 3; ++c)
      if (j.scale[c] != 0.0) a.col(c) /= j.scale[c];
    j.rotation = j.scale.cwiseAbs().minCoeff() > 0.0 ? Eigen::Quaterniond(a).normalized()
                                                     : Eigen::Quaterniond::Identity();
  } else {
    if (node.translation.size() == 3)
      j.translation = {node.translation[0], node.translation[1], node.translation[2]};
    if (node.rotation.size() == 4)
      j.rotation = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    if (node.scale.size() == 3) j.scale = {node.scale[0], node.scale[1], node.scale[2]};
  }
  if (!j.translation.allFinite() || !j.rotation.coeffs().allFinite() || !j.scale.allFinite())
    fail(node_name(n) + ": transform is not finite");
  if (j.rotation.coeffs().norm() < 1e-12) fail(node_name(n) + ": rotation is the zero quaternion");
  return j;
}

// Parents, a parents-first order of every node, and rest model-space transforms.
void SkinnedGltfReader::build_forest() {
  const size_t n = m_.nodes.size();
  parent_.assign(n, -1);
  for (size_t i = 0; i < n; ++i)
    for (int c : m_.nodes[i].children) {
      if (c < 0 || static_cast<size_t>(c) >= n)
        fail(node_name(i) + ": child " + std::to_string(c) + " does not exist");
      if (parent_[static_cast<size_t>(c)] != -1 || static_cast<size_t>(c) == i)
        fail(node_name(static_cast<size_t>(c)) + " has more than one parent (the nodes must form a forest)");
      parent_[static_cast<size_t>(c)] = static_cast<int>(i);
    }
  std::vector<size_t> stack;
  for (size_t i = n; i-- > 0;)
    if (parent_[i] < 0) stack.push_back(i);
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    order_.push_back(i);
    const auto& ch = m_.nodes[i].children;
    for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(static_cast<size_t>(*it));
  }
  if (order_.size() != n) fail("the node hierarchy has a cycle");
  global_.assign(n, Eigen::Matrix4d::Identity());
  for (size_t i : order_) {
    const Eigen::Matrix4d local = local_matrix(i);
    global_[i] = parent_[i] < 0 ? local : Eigen::Matrix4d(global_[static_cast<size_t>(parent_[i])] * local);
  }
}

std::vector<int> SkinnedGltfReader::scene_roots() const {
  if (m_.scenes.empty()) {
    std::vector<int> roots;
    for (size_t i = 0; i < parent_.size(); ++i)
      if (parent_[i] < 0) roots.push_back(static_cast<int>(i));
    return roots;
  }
  const size_t s = m_.defaultScene >= 0 && static_cast<size_t>(m_.defaultScene) < m_.scenes.size()
                       ? static_cast<size_t>(m_.defaultScene)
                       : 0;
  for (int r : m_.scenes[s].nodes)
    if (r < 0 || static_cast<size_t>(r) >= m_.nodes.size())
      fail("scene " + std::to_string(s) + ": node " + std::to_string(r) + " does not exist");
  return m_.scenes[s].nodes;
}

// The skeleton: every skin's joints and their ancestors, parents first.
void SkinnedGltfReader::build_skeleton() {
  const size_t n = m_.nodes.size();
  std::vector<char> in(n, 0);
  for (size_t s = 0; s < m_.skins.size(); ++s) {
    const tg::Skin& skin = m_.skins[s];
    if (skin.joints.empty()) fail(skin_label(skin.name, s) + " has no joints");
    std::vector<char> seen(n, 0);
    for (int j : skin.joints) {
      if (j < 0 || static_cast<size_t>(j) >= n)
        fail(skin_label(skin.name, s) + ": joint node " + std::to_string(j) + " does not exist");
      if (seen[static_cast<size_t>(j)]++)
        fail(skin_label(skin.name, s) + " lists " + node_name(static_cast<size_t>(j)) + " twice");
      for (int a = j; a >= 0 && !in[static_cast<size_t>(a)]; a = parent_[static_cast<size_t>(a)])
        in[static_cast<size_t>(a)] = 1;
    }
  }
  joint_of_node_.assign(n, -1);
  Skeleton& sk = out_.character.skeleton;
  for (size_t i : order_) {
    if (!in[i]) continue;
    joint_of_node_[i] = static_cast<int>(sk.joints.size());
    node_of_joint_.push_back(i);
    Joint j = trs_of(i);
    j.name = m_.nodes[i].name.empty() ? "node" + std::to_string(i) : m_.nodes[i].name;
    j.parent = parent_[i] < 0 ? -1 : joint_of_node_[static_cast<size_t>(parent_[i])];
    sk.joints.push_back(std::move(j));
  }
}

void SkinnedGltfReader::read_animations() {
  for (size_t ai = 0; ai < m_.animations.size(); ++ai) {
    const tg::Animation& anim = m_.animations[ai];
    Clip clip;
    clip.name = anim.name.empty() ? "animation" + std::to_string(ai) : anim.name;
    for (size_t ci = 0; ci < anim.channels.size(); ++ci) {
      const tg::AnimationChannel& ch = anim.channels[ci];
      const std::string what = "animation '" + clip.name + "' channel " + std::to_string(ci);
      if (ch.target_node < 0 || static_cast<size_t>(ch.target_node) >= m_.nodes.size())
        fail(what + ": target node " + std::to_string(ch.target_node) + " does not exist");
      if (ch.sampler < 0 || static_cast<size_t>(ch.sampler) >= anim.samplers.size())
        fail(what + ": sampler " + std::to_string(ch.sampler) + " does not exist");
      ClipChannel c;
      if (ch.target_path == "translation")
        c.path = ClipPath::kTranslation;
      else if (ch.target_path == "rotation")
        c.path = ClipPath::kRotation;
      else if (ch.target_path == "scale")
        c.path = ClipPath::kScale;
      else {
        ++dropped_channels_;
        continue;
      }
      c.joint = joint_of_node_[static_cast<size_t>(ch.target_node)];
      if (c.joint < 0) {
        ++dropped_channels_;
        continue;
      }
      const tg::AnimationSampler& smp = anim.samplers[static_cast<size_t>(ch.sampler)];
      const std::string sw =
          what + " (" + node_name(static_cast<size_t>(ch.target_node)) + " " + ch.target_path + ")";
      if (smp.interpolation == "LINEAR" || smp.interpolation.empty())
        c.interpolation = ClipInterpolation::kLinear;
      else if (smp.interpolation == "STEP")
        c.interpolation = ClipInterpolation::kStep;
      else if (smp.interpolation == "CUBICSPLINE")
        c.interpolation = ClipInterpolation::kCubicSpline;
      else
        fail(sw + ": unknown interpolation '" + smp.interpolation + "'");
      const Access in = access(smp.input, sw + " input", {TINYGLTF_TYPE_SCALAR}, {kFloat});
      if (in.count == 0) fail(sw + ": no keyframes");
      c.times.resize(in.count);
      for (size_t k = 0; k < in.count; ++k) {
        c.times[k] = in.get(k, 0);
        if (!std::isfinite(c.times[k])) fail(sw + ": keyframe time " + std::to_string(k) + " is not finite");
        if (k > 0 && !(c.times[k] > c.times[k - 1]))
          fail(sw + ": keyframe times are not increasing (key " + std::to_string(k) + " at " +
               std::to_string(c.times[k]) + " s after " + std::to_string(c.times[k - 1]) + " s)");
      }
      const int comps = c.components();
      Access out = c.path == ClipPath::kRotation
                       ? access(smp.output, sw + " output", {TINYGLTF_TYPE_VEC4},
                                {kFloat, kByte, kUByte, kShort, kUShort})
                       : access(smp.output, sw + " output", {TINYGLTF_TYPE_VEC3}, {kFloat});
      if (out.ctype != kFloat) out.normalized = true;
      const size_t per = c.interpolation == ClipInterpolation::kCubicSpline ? 3 : 1;
      if (out.count != in.count * per)
        fail(sw + ": " + std::to_string(out.count) + " output values for " + std::to_string(in.count) +
             " keyframes");
      c.values.resize(out.count * static_cast<size_t>(comps));
      for (size_t k = 0; k < out.count; ++k)
        for (int e = 0; e < comps; ++e) {
          const double x = out.get(k, e);
          if (!std::isfinite(x)) fail(sw + ": output value " + std::to_string(k) + " is not finite");
          c.values[k * static_cast<size_t>(comps) + static_cast<size_t>(e)] = x;
        }
      clip.channels.push_back(std::move(c));
    }
    out_.character.clips.push_back(std::move(clip));
  }
}

}  // namespace anamorph::io_detail
