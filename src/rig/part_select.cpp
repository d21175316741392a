// GrabCut selections seeded by a pick or a lasso, with the half-opacity depth as a cue (see
// anamorph/rig/part_select.h).
#include "anamorph/rig/part_select.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

SelectMode parse_select_mode(const std::string& text) {
  if (text == "connected") return SelectMode::kConnected;
  if (text == "grabcut") return SelectMode::kGrabCut;
  throw InputError("--select: expected connected or grabcut, got '" + text + "'");
}

PartSelection select_part(const Image& rgba, const std::vector<float>& depth, const Image& coverage,
                          const RegionRequest& req, const PartSelectOptions& opt,
                          const SilhouetteOptions& so) {
  const std::string& src = req.source;
  const int w = coverage.width, h = coverage.height;
  if (!req.pick && req.polygon.empty()) throw InputError(src + ": a selection needs a pick or a lasso");
  if (rgba.width != w || rgba.height != h || rgba.channels < 3 || coverage.channels != 1 ||
      depth.size() != static_cast<size_t>(w) * static_cast<size_t>(h))
    throw InputError(src + ": the render, its depth and the coverage mask of the selection differ in size");
  if (opt.iterations < 1 || !(opt.depth_threshold >= 0) || !(opt.seed_radius_px >= 0))
    throw InputError(src + ": bad selection options (iterations >= 1, thresholds >= 0)");
  Image cov;
  try {
    cov = silhouette_coverage(coverage, so);
  } catch (const InputError& e) {
    throw InputError(src + ": nothing to select: " + e.what());
  }
  auto covered = [&](int x, int y) { return cov.data[static_cast<size_t>(y) * w + x] != 0; };
  auto z_at = [&](int x, int y) { return depth[static_cast<size_t>(y) * w + x]; };
  // The lasso (validated as a region) and the seed depth.
  SilhouetteRegion lasso;
  std::vector<float> seed_z, all_z;
  int sx = 0, sy = 0;
  if (req.pick) {
    const Eigen::Vector2d p = *req.pick;
    if (!p.allFinite() || p.x() < 0 || p.y() < 0 || p.x() >= w || p.y() >= h)
      throw InputError(src + ": the picked point lies outside the " + std::to_string(w) + "x" +
                       std::to_string(h) + " image of the layer's view");
    sx = static_cast<int>(std::floor(p.x()));
    sy = static_cast<int>(std::floor(p.y()));
    if (!covered(sx, sy))
      throw InputError(src + ": the picked point is on the background (no part of the silhouette there)");
  } else {
    RegionRequest poly;
    poly.polygon = req.polygon;
    poly.source = src;
    lasso = resolve_region(poly, coverage, so);
  }
  const double r2 = opt.seed_radius_px * opt.seed_radius_px;
  auto in_seed = [&](int x, int y) {
    if (req.pick) {
      const double dx = x + 0.5 - req.pick->x(), dy = y + 0.5 - req.pick->y();
      return dx * dx + dy * dy <= std::max(r2, 0.5);
    }
    return region_contains(lasso, Eigen::Vector2d(x + 0.5, y + 0.5));
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float z = z_at(x, y);
      if (!covered(x, y) || !std::isfinite(z)) continue;
      all_z.push_back(z);
      if (in_seed(x, y)) seed_z.push_back(z);
    }
  if (seed_z.empty())
    throw InputError(src + ": no depth under the pick or inside the lasso (nothing seen there)");
  PartSelection out;
  out.seed_depth = percentile(seed_z, 0.5);
  out.depth_threshold = opt.depth_threshold > 0
                            ? opt.depth_threshold
                            : kDepthThresholdFraction * (percentile(all_z, 0.98) - percentile(all_z, 0.02));
  if (!(out.depth_threshold > 0)) out.depth_threshold = std::numeric_limits<double>::infinity();  // flat
  // For a pick, the probable foreground is what the seed reaches over depth-continuous steps (4-neighbours
  // no more than τ·kDepthStepFraction apart, all within τ of the seed): a depth discontinuity (the
  // statue's edge before the wall, its contour over the plinth) ends it; GrabCut then moves the border
  // by colour.
  std::vector<uint8_t> reach(static_cast<size_t>(w) * static_cast<size_t>(h), 0);
  if (req.pick) {
    const double step = kDepthStepFraction * out.depth_threshold;
    std::vector<std::pair<int, int>> stack;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (covered(x, y) && in_seed(x, y) && std::isfinite(z_at(x, y)) &&
            std::abs(z_at(x, y) - out.seed_depth) <= out.depth_threshold) {
          reach[static_cast<size_t>(y) * w + x] = 1;
          stack.emplace_back(x, y);
        }
    while (!stack.empty()) {
      const auto [x, y] = stack.back();
      stack.pop_back();
      const float z = z_at(x, y);
      const int nx[4] = {x + 1, x - 1, x, x}, ny[4] = {y, y, y + 1, y - 1};
      for (int k = 0; k < 4; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
        uint8_t& r = reach[static_cast<size_t>(ny[k]) * w + nx[k]];
        const float zn = z_at(nx[k], ny[k]);
        if (r || !covered(nx[k], ny[k]) || !std::isfinite(zn) || std::abs(zn - z) > step ||
            std::abs(zn - out.seed_depth) > out.depth_threshold)
          continue;
        r = 1;
        stack.emplace_back(nx[k], ny[k]);
      }
    }
  }
  // GrabCut's seeds.
  cv::Mat img(h, w, CV_8UC3), gc(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const uint8_t* px = rgba.pixel(x, y);
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(px[2], px[1], px[0]);
      const float z = z_at(x, y);
      uint8_t label;
      const bool border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
      if (!covered(x, y) || border || (!req.pick && !in_seed(x, y)))
        label = cv::GC_BGD;
      else if (req.pick && in_seed(x, y) && std::isfinite(z) &&
               std::abs(z - out.seed_depth) <= out.depth_threshold)
        label = cv::GC_FGD;
      else if (!std::isfinite(z) || std::abs(z - out.seed_depth) > out.depth_threshold ||
               (req.pick && !reach[static_cast<size_t>(y) * w + x]))
        label = cv::GC_PR_BGD;
      else
        label = cv::GC_PR_FGD;
      gc.at<uint8_t>(y, x) = label;
    }
  if (cv::countNonZero(gc == cv::GC_BGD) + cv::countNonZero(gc == cv::GC_PR_BGD) == 0 ||
      cv::countNonZero(gc == cv::GC_FGD) + cv::countNonZero(gc == cv::GC_PR_FGD) == 0)
    throw InputError(src + ": the selection has no foreground or no background to tell apart");
  cv::Mat bgd, fgd;
  cv::grabCut(img, gc, cv::Rect(), bgd, fgd, opt.iterations, cv::GC_INIT_WITH_MASK);
  cv::Mat fg = ((gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD)) & (cv::Mat(h, w, CV_8U, cov.data.data()) > 0);
  // Pixels off the seed's depth by more than τ stay out (GrabCut may take a few wall pixels beside the
  // part by colour).
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (const float z = z_at(x, y); !std::isfinite(z) || std::abs(z - out.seed_depth) > out.depth_threshold)
        fg.at<uint8_t>(y, x) = 0;
  // The component holding the pick (a lasso: the largest).
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(fg, labels, stats, centroids, 8, CV_32S);
  int keep = 0;
  if (req.pick) {
    keep = labels.at<int>(sy, sx);
    if (keep == 0)  // GrabCut let the pick go: the largest component meeting the seed disc
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if (const int l = labels.at<int>(y, x);
              l > 0 && in_seed(x, y) &&
              (keep == 0 || stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(keep, cv::CC_STAT_AREA)))
            keep = l;
  } else {
    for (int l = 1; l < n; ++l)
      if (keep == 0 || stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(keep, cv::CC_STAT_AREA)) keep = l;
  }
  if (keep == 0) throw InputError(src + ": empty selection: GrabCut kept no part there");
  out.mask = Image(w, h, 1);
  std::vector<float> part_z;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (labels.at<int>(y, x) == keep) {
        out.mask.data[static_cast<size_t>(y) * w + x] = 255;
        ++out.pixels;
        if (const float z = z_at(x, y); std::isfinite(z)) part_z.push_back(z);
      }
  if (part_z.empty()) throw InputError(src + ": the selected part has no depth");
  out.visible_span = Eigen::Vector2d(percentile(part_z, 0.01), percentile(part_z, 0.99));
  // The hidden back of the part: about as deep as the part is wide (its smaller screen extent, in
  // world units at its median depth).
  out.depth_range = out.visible_span;
  if (opt.focal_px > 0) {
    const cv::Rect box = cv::boundingRect(labels == keep);
    const double extent = std::min(box.width, box.height) * percentile(part_z, 0.5) / opt.focal_px;
    out.depth_range[1] = std::max(out.depth_range[1], out.depth_range[0] + extent);
  }
  const double margin = std::isfinite(out.depth_threshold) ? 0.25 * out.depth_threshold : 0.0;
  out.depth_range[0] = std::max(0.0, out.depth_range[0] - margin);
  out.depth_range[1] += margin;
  return out;
}

}  // namespace anamorph
