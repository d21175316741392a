// Skin weights of Gaussian splats bound to a skeleton (docs/design.md §28): kept in the cloud as extra
// per-splat properties, skin_joint_k (int) and skin_weight_k (float) for k = 0 … K−1 (K ≤ 8), so that
// filtering, sorting and the PLY reader and writer carry them with the splats unchanged.
#pragma once

#include "anamorph/model/skeleton.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph {

// Whether the cloud carries skin weights (a skin_joint_0 and a skin_weight_0 property).
bool has_splat_skin(const SplatCloud& cloud);
// The cloud's skin weights as SkinWeights (#splats × 8, unused influences joint 0 and weight 0); empty
// when the cloud has none. InputError for a skin_joint_k without its skin_weight_k (or the other way),
// a property of another type than int / float, indices not contiguous from 0, more than 8 influences.
SkinWeights splat_skin_weights(const SplatCloud& cloud);
// Replaces the cloud's skin properties by `skin` (rows = #splats), writing only as many influences as
// some splat uses (at least one). An empty `skin` removes them. InputError for a row count that differs.
void set_splat_skin_weights(SplatCloud& cloud, const SkinWeights& skin);

}  // namespace anamorph
