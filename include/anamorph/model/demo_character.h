// The rigged demo character, made in code (no download): the demo bunny (model/demo_model.h) as one
// skinned mesh with a seven-joint skeleton — root (between the feet), body, head, ear_l, ear_r, arm_l,
// arm_r ("l"/"r" the bunny's own: its left is +X) — and one clip, "turn_and_wave": in 4 s the bunny
// turns once around its vertical axis (root, LINEAR), waves its right arm (arm_r, CUBICSPLINE) and
// flicks its ears (ear_l/ear_r, LINEAR).
//
// Weights: each part follows its joint (body parts → body, face → head, ears, arms) blended with the
// joint's parent by distance to the two bone segments (w ∝ 1/(d + 0.02)⁴), normalised (at most two
// influences per vertex, summing to 1 exactly in float). Rest pose = bind pose: every joint at its
// place, unrotated; inverse binds the inverse rest transforms.
#pragma once

#include "anamorph/model/demo_model.h"
#include "anamorph/model/model.h"

namespace anamorph {

// The frame and size of make_demo_mesh (Y up, facing +Z, 2 units tall). DemoOptions::mesh_resolution
// applies; throws InputError for options out of range.
Model make_demo_character(const DemoOptions& options = {});

}  // namespace anamorph
