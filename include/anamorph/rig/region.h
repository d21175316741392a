// A layer's region: the part of its view a rig is restricted to, given as a polygon (a lasso), a mask
// image of the view's size, or "the part under this pixel" (the silhouette component that contains
// it). The rig is meshed on the silhouette inside the region only, and the region's border is an
// implicit fixed boundary of the rig's map: the weights of the moving handles vanish on it and the
// map is the identity outside the region (anamorph/rig/rig.h, anamorph/rig/rig_warp.h).
//
// Pixel conventions are those of anamorph/rig/silhouette.h (pixel (i, j) covers [i, i+1) × [j, j+1)).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/core/image.h"
#include "anamorph/rig/silhouette.h"
#include "anamorph/rig/triangulate.h"

namespace anamorph {

// What the user asked for; at most one of polygon, mask and pick is set.
struct RegionRequest {
  std::vector<Eigen::Vector2d> polygon;  // a lasso, px (closing edge implied)
  Image mask;                            // the region's pixels (see region_from_mask), the view's size
  std::optional<Eigen::Vector2d> pick;   // a pixel position, px
  std::string source;                    // names it in error messages (a file, "--pick 10,20")
  // A selected part (select_part in anamorph/rig/part_select.h, 1 channel, the view's size): when set,
  // the region is this part with the pick's band (kind "pick" with a pick, else "mask") instead of the
  // connected component under the pick or the polygon itself.
  Image part;
  bool empty() const { return polygon.empty() && mask.empty() && !pick; }
};

// Pick: the region is the picked component's neighbourhood of this many px, cut where it meets the
// neighbourhood of another component (halfway between the two), so that the band around the part
// still moves with it (continuously to the identity at the region's border) and no other part does.
constexpr double kPickBandPx = 8.0;

// Parses a polygon file: {"polygon": [[x, y], …]} in px of a width × height view. Throws FormatError
// naming `what` for malformed JSON, a missing or wrong-typed "polygon", unknown keys or non-finite
// values; geometric problems are left to resolve_region (they need the view's size too, and are
// InputErrors).
std::vector<Eigen::Vector2d> parse_region_polygon(const std::string& text,
                                                  const std::string& what = "region");

// Resolves a request against the view's coverage mask (1 channel, what build_rig is given) into the
// region's border polygons. Throws InputError naming request.source for: a polygon with fewer than 3
// distinct vertices or no area (an empty region), a vertex outside the width × height image, a
// self-intersecting polygon; a mask of another size than the view or with no pixel set; a pick
// outside the image or on the background (no silhouette pixel there after the threshold, the speck
// removal and the dilation of `silhouette`).
SilhouetteRegion resolve_region(const RegionRequest& request, const Image& coverage_mask,
                                const SilhouetteOptions& silhouette = {});

// Region pixels of a mask image: value ≥ 128 (1 channel: the value; 3: the mean of R, G, B; 4: alpha).
bool region_mask_pixel(const Image& mask, int x, int y);

// True when p is inside the region (even–odd over its outlines); true everywhere for an empty region.
bool region_contains(const SilhouetteRegion& region, const Eigen::Vector2d& p);

// Distance from p to the region's border, px (infinity for an empty region).
double region_border_distance(const SilhouetteRegion& region, const Eigen::Vector2d& p);

// Mesh vertices on the region's border (within kRegionBorderTolerancePx of it): the fixed boundary of
// the map (their weights of every moving handle are 0). Empty for an empty region.
constexpr double kRegionBorderTolerancePx = 1e-6;
std::vector<int> region_border_vertices(const RigMesh& mesh, const SilhouetteRegion& region);

}  // namespace anamorph
