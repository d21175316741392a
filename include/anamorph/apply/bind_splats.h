// Binding a Gaussian splat cloud to a skinned mesh's skeleton (docs/design.md §28): each splat takes the
// skin weights of the nearest point of the mesh's surface (in bind space) — the barycentric blend of
// that triangle's three vertex weight rows, renormalised, the largest max_influences kept — and the
// result is a model of the splats, the skeleton and its clips that poses like the mesh (CharacterField:
// μ' = M μ + t, Σ' = M Σ Mᵀ, SH rotated by M's polar rotation, M the splat's blended transform).
#pragma once

#include <cstddef>
#include <string>

#include "anamorph/model/model.h"
#include "anamorph/model/skeleton.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

struct SplatBindOptions {
  int max_influences = 8;  // 1 … 8
  double max_distance =
      -1.;                 // farthest a splat may be from the surface; < 0: 5 % of the mesh's bounds diagonal
  bool keep_mesh = false;  // the result keeps the rigged mesh(es) besides the splats
};

struct SplatBindReport {
  size_t splats = 0, triangles = 0;
  double limit = 0.;            // the max_distance applied
  double median_distance = 0.;  // from a splat's centre to its nearest surface point
  double max_distance = 0.;
  size_t farthest = 0;  // that splat's index
  size_t beyond = 0;    // splats farther than `limit` (they still take the nearest weights)
};

// The nearest surface point's weights per splat (#splats × 8, rows summing to 1). InputError when `rigged`
// has no skeleton or no skinned mesh with triangles, for max_influences out of range, or when more than
// half the splats lie farther than the limit (the cloud is not on this mesh: the message gives the
// median distance and the limit).
SkinWeights splat_weights_from_mesh(const SplatCloud& cloud, const Model& rigged,
                                    const SplatBindOptions& options, SplatBindReport* report = nullptr);

// The bound model: the cloud with its skin weights (model/splat_skin.h), rigged.character, and the
// rigged meshes when options.keep_mesh. Throws what splat_weights_from_mesh throws.
Model bind_splats_to_skeleton(const SplatCloud& cloud, const Model& rigged,
                              const SplatBindOptions& options = {}, SplatBindReport* report = nullptr);

}  // namespace anamorph
