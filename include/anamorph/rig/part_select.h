// Selections that separate parts (docs/design.md "Selections that separate parts"): a pick point or a
// lasso segmented with OpenCV's GrabCut on the layer's render, with its per-pixel half-opacity depth
// (anamorph/render/surface_pick.h) as a cue, so that a statue on a plinth in front of a wall is
// selected alone although the four make one connected silhouette. The selected part becomes the layer's
// region (RegionRequest::part) and its depth span the layer's depth range.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "anamorph/core/image.h"
#include "anamorph/rig/region.h"

namespace anamorph {

// How a pick or a lasso becomes a region: the connected silhouette inside it, or a GrabCut segment.
enum class SelectMode { kConnected, kGrabCut };
SelectMode parse_select_mode(const std::string& text);  // "connected" | "grabcut"; InputError otherwise

struct PartSelectOptions {
  double seed_radius_px = 5.0;  // a pick's disc of definite foreground, px
  // Covered pixels whose depth differs from the seed's by more than this are probable background
  // (world units); 0: automatic, kDepthThresholdFraction of the covered pixels' depth spread (2nd to
  // 98th percentile).
  double depth_threshold = 0.0;
  int iterations = 5;  // GrabCut iterations (≥ 1)
  // The layer camera's focal length, px: the depth range's far end is pushed back to its near end plus
  // the part's smaller screen extent in world units (0: the visible span only).
  double focal_px = 0.0;
};
constexpr double kDepthThresholdFraction = 0.1;
// A pick's probable foreground: the pixels its seed reaches over steps between 4-neighbours of at most
// this fraction of the threshold in depth (a depth discontinuity ends it); the rest is probable background.
constexpr double kDepthStepFraction = 0.1;

struct PartSelection {
  Image mask;                  // 1 channel, width × height, 255 on the selected part (inside the coverage)
  size_t pixels = 0;           // its pixel count
  double seed_depth = 0;       // the pick's depth (median over the seed disc) or the lasso's median depth
  double depth_threshold = 0;  // the threshold used (world units)
  Eigen::Vector2d visible_span = Eigen::Vector2d::Zero();  // 1st..99th percentile of its pixels' depths
  // The layer's depth range for the part: the visible span, its far end pushed back to near + the
  // part's smaller screen extent in world units (the hidden back of a part about as deep as it is
  // wide; with options.focal_px), both ends widened by a quarter of the threshold.
  Eigen::Vector2d depth_range = Eigen::Vector2d::Zero();
};

// rgba: the layer's render (3 or 4 channels); depth: width·height camera depths (NaN: background);
// coverage: the layer's coverage mask (1 channel, what the rig is built on; covered = > the
// silhouette threshold). The request holds a pick or a polygon (in px). A pick: a disc around it is
// definite foreground, the image border and the uncovered pixels background, the covered pixels
// the seed reaches without a depth discontinuity probable foreground, the others probable background
// (as are those whose depth is off the seed's by more than the threshold). A polygon: outside is background,
// inside probable foreground (probable background by the depth rule against the median depth inside). The
// part is GrabCut's foreground, less the pixels off the seed's depth by more than the threshold: its
// component that holds the pick (for a lasso: the largest). Throws InputError
// naming request.source for sizes that do not match, a pick on the background or with no depth, an empty
// selection.
PartSelection select_part(const Image& rgba, const std::vector<float>& depth, const Image& coverage,
                          const RegionRequest& request, const PartSelectOptions& options = {},
                          const SilhouetteOptions& silhouette = {});

}  // namespace anamorph
