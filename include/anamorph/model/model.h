// A model as the pipeline sees it: Gaussian splats, triangle meshes, or both in one scene.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "anamorph/model/mesh.h"
#include "anamorph/model/skeleton.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

struct Bounds {
  Eigen::Vector3f min = Eigen::Vector3f::Constant(0.f);
  Eigen::Vector3f max = Eigen::Vector3f::Constant(0.f);
  bool valid = false;
  Eigen::Vector3f center() const { return 0.5f * (min + max); }
  float radius() const { return 0.5f * (max - min).norm(); }  // half the diagonal
  void extend(const Eigen::Vector3f& p);
};

struct Model {
  SplatCloud splats;
  std::vector<TriMesh> meshes;
  std::string source_path;  // file it was loaded from, "" for generated models
  Character character;      // skeleton and clips of skinned meshes (empty for a still model)

  bool has_splats() const { return !splats.empty(); }
  bool has_meshes() const;
  bool empty() const { return !has_splats() && !has_meshes(); }
  Bounds bounds() const;  // over splat centres and mesh vertices
};

}  // namespace anamorph
