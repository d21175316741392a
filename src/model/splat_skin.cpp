// Skin weights of bound splats as extra per-splat properties (see anamorph/model/splat_skin.h).
#include "anamorph/model/splat_skin.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

constexpr int kMaxInfluences = 8;
const std::string kJointPrefix = "skin_joint_";
const std::string kWeightPrefix = "skin_weight_";

// k for a name "<prefix>k" (k a decimal 0..99), −1 otherwise.
int influence_index(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  const std::string digits = name.substr(prefix.size());
  if (digits.size() > 2 ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return -1;
  return std::stoi(digits);
}

bool is_skin_property(const ExtraProperty& e) {
  return influence_index(e.name, kJointPrefix) >= 0 || influence_index(e.name, kWeightPrefix) >= 0;
}

}  // namespace

bool has_splat_skin(const SplatCloud& cloud) {
  bool joint = false, weight = false;
  for (const ExtraProperty& e : cloud.extras) {
    joint = joint || e.name == kJointPrefix + "0";
    weight = weight || e.name == kWeightPrefix + "0";
  }
  return joint && weight;
}

SkinWeights splat_skin_weights(const SplatCloud& cloud) {
  const ExtraProperty* joints[kMaxInfluences] = {};
  const ExtraProperty* weights[kMaxInfluences] = {};
  int count = 0;
  for (const ExtraProperty& e : cloud.extras) {
    const int j = influence_index(e.name, kJointPrefix), w = influence_index(e.name, kWeightPrefix);
    const int k = std::max(j, w);
    if (k < 0) continue;
    if (k >= kMaxInfluences)
      throw InputError("splat skin: property '" + e.name + "': at most 8 influences (skin_joint_0 … 7)");
    if (j >= 0 && e.type != "int")
      throw InputError("splat skin: property '" + e.name + "' has type " + e.type + ", expected int");
    if (w >= 0 && e.type != "float")
      throw InputError("splat skin: property '" + e.name + "' has type " + e.type + ", expected float");
    if (e.bytes.size() != 4 * cloud.size())
      throw InputError("splat skin: property '" + e.name + "' holds " + std::to_string(e.bytes.size() / 4) +
                       " values for " + std::to_string(cloud.size()) + " splats");
    (j >= 0 ? joints : weights)[k] = &e;
    count = std::max(count, k + 1);
  }
  SkinWeights skin;
  if (count == 0) return skin;
  for (int k = 0; k < count; ++k)
    if (!joints[k] || !weights[k])
      throw InputError("splat skin: " + (joints[k] ? kWeightPrefix : kJointPrefix) + std::to_string(k) +
                       " is missing (influences must be numbered 0 … " + std::to_string(count - 1) +
                       ", each with a joint and a weight)");
  const auto n = static_cast<Eigen::Index>(cloud.size());
  skin.joints.setZero(n, kMaxInfluences);
  skin.weights.setZero(n, kMaxInfluences);
  for (int k = 0; k < count; ++k)
    for (Eigen::Index i = 0; i < n; ++i) {
      std::memcpy(&skin.joints(i, k), joints[k]->bytes.data() + 4 * i, 4);
      std::memcpy(&skin.weights(i, k), weights[k]->bytes.data() + 4 * i, 4);
    }
  return skin;
}

void set_splat_skin_weights(SplatCloud& cloud, const SkinWeights& skin) {
  cloud.extras.erase(std::remove_if(cloud.extras.begin(), cloud.extras.end(), is_skin_property),
                     cloud.extras.end());
  if (skin.empty()) return;
  const auto n = static_cast<Eigen::Index>(cloud.size());
  if (skin.joints.rows() != n || skin.weights.rows() != n)
    throw InputError("splat skin: weights for " + std::to_string(skin.joints.rows()) +
                     " splats, the cloud has " + std::to_string(n));
  int count = 1;
  for (Eigen::Index i = 0; i < n; ++i)
    for (int k = kMaxInfluences - 1; k >= count; --k)
      if (skin.weights(i, k) != 0.f) {
        count = k + 1;
        break;
      }
  for (int k = 0; k < count; ++k) {
    ExtraProperty j{kJointPrefix + std::to_string(k), "int", std::vector<uint8_t>(4 * cloud.size())};
    ExtraProperty w{kWeightPrefix + std::to_string(k), "float", std::vector<uint8_t>(4 * cloud.size())};
    for (Eigen::Index i = 0; i < n; ++i) {
      std::memcpy(j.bytes.data() + 4 * i, &skin.joints(i, k), 4);
      std::memcpy(w.bytes.data() + 4 * i, &skin.weights(i, k), 4);
    }
    cloud.extras.push_back(std::move(j));
    cloud.extras.push_back(std::move(w));
  }
}

}  // namespace anamorph
