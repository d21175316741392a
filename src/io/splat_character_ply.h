// Internal to anamorph::io: the skeleton and clips of splats bound to it (model/splat_skin.h), kept in a
// splat PLY as three extra elements after the splats (docs/formats.md, "Bound splats"): anamorph_joint
// (name, parent, rest TRS, inverse bind), anamorph_clip (name) and anamorph_channel (clip, joint, path,
// interpolation, times, values). Numbers as doubles, so a file read and written again is bit-exact.
#pragma once

#include <filesystem>

#include "anamorph/model/skeleton.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph::io_detail {

// Moves the character's elements out of `cloud` into `character` (left empty when the cloud has none).
// FormatError naming the file for elements of another layout, a parent after its child, a joint or clip
// index out of range, keys not strictly increasing, a value count that does not fit.
void take_character_elements(SplatCloud& cloud, Character& character, const std::filesystem::path& path);
// Appends the character's elements to `cloud` (after removing any it had).
void put_character_elements(SplatCloud& cloud, const Character& character);

}  // namespace anamorph::io_detail
