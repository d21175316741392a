// Silhouette extraction: from a coverage mask of the model seen from a view to the simplified outline
// polygons (outer boundaries and holes) that the rig mesh is built on.
//
// Pixel conventions are those of anamorph/core/camera.h: pixel (i, j) covers [i, i+1) × [j, j+1) and
// its centre is (i + 0.5, j + 0.5); x right, y down, all coordinates in px.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "anamorph/core/image.h"

namespace anamorph {

struct SilhouetteOptions {
  int threshold = 32;                   // a pixel is covered when its mask value is > threshold (0..254)
  int dilation_px = 3;                  // radius of the (elliptic) dilation, px; 0 disables it
  double simplify_epsilon_px = 1.0;     // Douglas–Peucker tolerance, px (> 0)
  double min_component_area_px = 20.0;  // covered components with fewer pixels are dropped (specks)
  double min_hole_area_px = 20.0;       // holes with fewer pixels (after dilation) are filled
};

// One closed polygon, vertices in order, the closing edge implied (last → first).
struct Outline {
  Eigen::MatrixX2d points;  // #P × 2, px
  bool hole = false;        // true for the boundary of a hole inside a component
};

// The part of the view a rig is restricted to (anamorph/rig/region.h): closed polygons in px, a point
// being inside by even–odd crossing over all of them. Empty: the whole view. The rig is meshed on the
// silhouette inside the region only, and the region's border is a fixed (identity) boundary of its map.
struct SilhouetteRegion {
  std::string kind;               // how it was given: "polygon", "mask" or "pick" ("" when empty)
  std::vector<Outline> outlines;  // its border (hole flags as traced; containment is even–odd)
  Eigen::Vector2d pick = Eigen::Vector2d::Zero();  // kind "pick": the pixel picked, px
  bool empty() const { return outlines.empty(); }
};

struct Silhouette {
  int width = 0, height = 0;                // size of the mask it was extracted from, px
  std::vector<Outline> outlines;            // outer boundaries and holes of every kept component
  std::vector<Eigen::Vector2d> hole_seeds;  // one point strictly inside each hole (kept unmeshed)
  SilhouetteRegion region;                  // the region the rig is cut to (empty: the whole view)
  int dropped_specks = 0;  // covered components smaller than min_component_area_px left out (not saved)
};

// Threshold → drop specks → dilate → fill small holes → contours (outer + holes, OpenCV RETR_CCOMP) →
// Douglas–Peucker. `mask` has 1 channel (a 3/4-channel image uses its last channel as coverage).
// Throws InputError for an empty image, a mask with nothing covered (or only specks), a mask that
// covers the whole image, a degenerate outline (fewer than 3 vertices or no area after simplification:
// increase dilation_px), or options out of range.
Silhouette extract_silhouette(const Image& mask, const SilhouetteOptions& options = {});

// The covered pixels as extract_silhouette sees them before tracing (thresholded, specks dropped,
// dilated, small holes filled): 1 channel, 0 or 255. Same errors as extract_silhouette.
Image silhouette_coverage(const Image& mask, const SilhouetteOptions& options = {});

// True when point p lies inside the silhouette (inside an outer boundary and not inside one of the holes),
// by even–odd crossing over all outlines.
bool silhouette_contains(const Silhouette& silhouette, const Eigen::Vector2d& p);

}  // namespace anamorph
