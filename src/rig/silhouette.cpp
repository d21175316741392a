// Silhouette extraction with OpenCV (see anamorph/rig/silhouette.h).
#include "anamorph/rig/silhouette.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

std::string fmt_pt(double x, double y) { return "(" + std::to_string(x) + ", " + std::to_string(y) + ")"; }

// Removes 8-connected components of `bin` (0/255) with fewer than min_area pixels.
int drop_specks(cv::Mat& bin, double min_area) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> keep(n, 0);
  int dropped = 0;
  for (int l = 1; l < n; ++l) {
    keep[l] = stats.at<int>(l, cv::CC_STAT_AREA) >= min_area ? 255 : 0;
    dropped += keep[l] == 0;
  }
  for (int y = 0; y < bin.rows; ++y) {
    const int* lab = labels.ptr<int>(y);
    uint8_t* b = bin.ptr<uint8_t>(y);
    for (int x = 0; x < bin.cols; ++x) b[x] = lab[x] > 0 ? keep[lab[x]] : 0;
  }
  return dropped;
}

// Threshold → drop specks → dilate → fill small holes; the seeds of the holes kept go to `seeds`.
cv::Mat coverage(const Image& mask, const SilhouetteOptions& o, std::vector<Eigen::Vector2d>& seeds,
                 int* specks = nullptr) {
  if (mask.empty() || mask.channels < 1 ||
      mask.data.size() != static_cast<size_t>(mask.width) * mask.height * mask.channels)
    throw InputError("extract_silhouette: empty or inconsistent mask image (" + std::to_string(mask.width) +
                     "x" + std::to_string(mask.height) + "x" + std::to_string(mask.channels) + ")");
  if (o.threshold < 0 || o.threshold > 254)
    throw InputError("extract_silhouette: threshold " + std::to_string(o.threshold) + " outside [0, 254]");
  if (o.dilation_px < 0 || o.dilation_px > 100)
    throw InputError("extract_silhouette: dilation_px " + std::to_string(o.dilation_px) +
                     " outside [0, 100]");
  if (!(o.simplify_epsilon_px > 0.0) || !std::isfinite(o.simplify_epsilon_px))
    throw InputError("extract_silhouette: simplify_epsilon_px must be > 0, got " +
                     std::to_string(o.simplify_epsilon_px));
  if (!(o.min_component_area_px >= 0.0) || !(o.min_hole_area_px >= 0.0))
    throw InputError("extract_silhouette: min_component_area_px and min_hole_area_px must be >= 0");

  const int w = mask.width, h = mask.height, c = mask.channels;
  cv::Mat bin(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) bin.at<uint8_t>(y, x) = mask.pixel(x, y)[c - 1] > o.threshold ? 255 : 0;
  if (cv::countNonZero(bin) == 0)
    throw InputError("extract_silhouette: the mask covers nothing (no value > threshold " +
                     std::to_string(o.threshold) + ")");
  const int dropped = drop_specks(bin, o.min_component_area_px);
  if (specks) *specks = dropped;
  if (cv::countNonZero(bin) == 0)
    throw InputError("extract_silhouette: every covered component is a speck smaller than " +
                     std::to_string(o.min_component_area_px) + " px");
  if (o.dilation_px > 0) {
    const int k = 2 * o.dilation_px + 1;
    cv::dilate(bin, bin, cv::getStructuringElement(cv::MORPH_ELLIPSE, {k, k}));
  }
  if (cv::countNonZero(bin) == w * h)
    throw InputError("extract_silhouette: the mask covers the whole " + std::to_string(w) + "x" +
                     std::to_string(h) + " image after dilation; the model does not fit in the view");

  // Holes: 4-connected background components that do not touch the border. Small or thin ones are
  // filled (a seed must lie safely inside the simplified hole polygon: deeper than epsilon + 1 px).
  cv::Mat bg;
  cv::bitwise_not(bin, bg);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bg, labels, stats, centroids, 4, CV_32S);
  cv::Mat dist;
  cv::Mat bg_padded;  // pad with background so the distance is to foreground only
  cv::copyMakeBorder(bg, bg_padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::distanceTransform(bg_padded, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  std::vector<float> depth(n, 0.0f);
  std::vector<cv::Point> deepest(n, {-1, -1});
  std::vector<bool> touches(n, false);
  for (int y = 0; y < h; ++y) {
    const int* lab = labels.ptr<int>(y);
    for (int x = 0; x < w; ++x) {
      const int l = lab[x];
      if (l == 0) continue;
      if (x == 0 || y == 0 || x == w - 1 || y == h - 1) touches[l] = true;
      const float d = dist.at<float>(y + 1, x + 1);
      if (d > depth[l]) {
        depth[l] = d;
        deepest[l] = {x, y};
      }
    }
  }
  std::vector<bool> fill(n, false);
  for (int l = 1; l < n; ++l) {
    if (touches[l]) continue;
    if (stats.at<int>(l, cv::CC_STAT_AREA) < o.min_hole_area_px || depth[l] <= o.simplify_epsilon_px + 1.0)
      fill[l] = true;
    else
      seeds.emplace_back(deepest[l].x + 0.5, deepest[l].y + 0.5);
  }
  for (int y = 0; y < h; ++y) {
    const int* lab = labels.ptr<int>(y);
    for (int x = 0; x < w; ++x)
      if (lab[x] > 0 && fill[lab[x]]) bin.at<uint8_t>(y, x) = 255;
  }

  return bin;
}

}  // namespace

Image silhouette_coverage(const Image& mask, const SilhouetteOptions& o) {
  std::vector<Eigen::Vector2d> seeds;
  const cv::Mat bin = coverage(mask, o, seeds);
  Image out(bin.cols, bin.rows, 1);
  for (int y = 0; y < bin.rows; ++y) std::copy_n(bin.ptr<uint8_t>(y), bin.cols, out.pixel(0, y));
  return out;
}

Silhouette extract_silhouette(const Image& mask, const SilhouetteOptions& o) {
  Silhouette s;
  s.width = mask.width;
  s.height = mask.height;
  const cv::Mat bin = coverage(mask, o, s.hole_seeds, &s.dropped_specks);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(bin.clone(), contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  for (size_t i = 0; i < contours.size(); ++i) {
    const bool hole = hierarchy[i][3] >= 0;
    std::vector<cv::Point> simple;
    cv::approxPolyDP(contours[i], simple, o.simplify_epsilon_px, true);
    if (simple.size() < 3 || std::abs(cv::contourArea(simple)) < 0.5) {
      // A hole keeps its raw outline (its seed must stay enclosed); an outer boundary is an error.
      if (hole) {
        simple = contours[i];
      } else {
        const cv::Point p = contours[i].front();
        throw InputError("extract_silhouette: the outline of the component at pixel " + fmt_pt(p.x, p.y) +
                         " is degenerate (" + std::to_string(contours[i].size()) +
                         " contour points, no area after simplification); increase dilation_px");
      }
    }
    Outline out;
    out.hole = hole;
    out.points.resize(static_cast<Eigen::Index>(simple.size()), 2);
    for (size_t k = 0; k < simple.size(); ++k) {
      out.points(static_cast<Eigen::Index>(k), 0) = simple[k].x + 0.5;
      out.points(static_cast<Eigen::Index>(k), 1) = simple[k].y + 0.5;
    }
    s.outlines.push_back(std::move(out));
  }
  if (s.outlines.empty()) throw InputError("extract_silhouette: no outline found in the mask");
  return s;
}

bool silhouette_contains(const Silhouette& s, const Eigen::Vector2d& p) {
  bool inside = false;
  for (const Outline& o : s.outlines) {
    const Eigen::Index m = o.points.rows();
    for (Eigen::Index i = 0, j = m - 1; i < m; j = i++) {
      const double xi = o.points(i, 0), yi = o.points(i, 1), xj = o.points(j, 0), yj = o.points(j, 1);
      if ((yi > p.y()) != (yj > p.y()) && p.x() < (xj - xi) * (p.y() - yi) / (yj - yi) + xi) inside = !inside;
    }
  }
  return inside;
}

}  // namespace anamorph
