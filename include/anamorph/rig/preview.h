// GL-free previews of a rig (OpenCV): the mesh and handles drawn over an image, and an image warped
// by the rig's map φ (what the CLI's `warp --preview` writes).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "anamorph/core/image.h"
#include "anamorph/rig/rig.h"

namespace anamorph {

// Returns an RGBA copy of `base` (1, 3 or 4 channels, the rig's image size; an empty base gives a
// white canvas) with the rig triangles' edges, the handles at rest (red dots) and, when `deformed`,
// the deformed mesh instead and an arrow from each handle's rest position to its moved position
// T_j(c_j) (its world transform, handle_poses); bones (violet segments, a ring at the tip), cages
// (teal polygons through their corners, deformed when `deformed`) and cuts (black on white, at rest)
// are drawn too; a rig cut to a region also gets the region's border (orange, and a cross at a picked
// point). Throws InputError when base has another size than the rig's image.
// `caption`, when given, is written at the bottom left (what the silhouette left out, for example).
Image draw_rig_overlay(const Image& base, const Rig& rig, bool deformed, const std::string& caption = "");

struct WarpImageOptions {
  std::array<uint8_t, 4> fill = {255, 255, 255, 255};  // where no deformed triangle lands (RGBA)
};

// Warps `src` (the render the rig was built on: 1, 3 or 4 channels, the rig's image size) by φ by
// inverse mapping: every deformed triangle (skirt first, then the rig's) is rasterised, each pixel
// centre is mapped back to the rest position by barycentrics and src is sampled bilinearly there.
// Where triangles fold over, the last drawn wins. Output has src's channel count.
Image warp_image(const Image& src, const Rig& rig, const WarpImageOptions& options = {});

}  // namespace anamorph
