// A layer's region (see anamorph/rig/region.h): polygon files, masks and picks resolved to border
// polygons, and the geometric queries the triangulation and the weights need.
#include "anamorph/rig/region.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "anamorph/core/error.h"

namespace anamorph {
namespace {

using json = nlohmann::json;  // NOLINT(readability-identifier-naming): nlohmann's own spelling

std::string fmt(const Eigen::Vector2d& p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%g, %g)", p.x(), p.y());
  return buf;
}

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

bool on_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

// Closed segments ab and cd share a point.
bool segments_meet(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d) {
  const double d1 = cross(c, d, a), d2 = cross(c, d, b), d3 = cross(a, b, c), d4 = cross(a, b, d);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  return (d1 == 0 && on_segment(c, d, a)) || (d2 == 0 && on_segment(c, d, b)) ||
         (d3 == 0 && on_segment(a, b, c)) || (d4 == 0 && on_segment(a, b, d));
}

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

SilhouetteRegion polygon_region(const RegionRequest& req, int w, int h) {
  const std::string& src = req.source;
  std::vector<Eigen::Vector2d> pts;
  for (size_t i = 0; i < req.polygon.size(); ++i) {
    const Eigen::Vector2d& p = req.polygon[i];
    if (!p.allFinite()) throw InputError(src + ": polygon vertex " + std::to_string(i) + " is not finite");
    if (p.x() < 0 || p.y() < 0 || p.x() > w || p.y() > h)
      throw InputError(src + ": polygon vertex " + std::to_string(i) + " " + fmt(p) + " lies outside the " +
                       std::to_string(w) + "x" + std::to_string(h) + " image of the layer's view");
    if (pts.empty() || p != pts.back()) pts.push_back(p);
  }
  while (pts.size() > 1 && pts.front() == pts.back()) pts.pop_back();
  if (pts.size() < 3)
    throw InputError(src + ": empty region: the polygon has " + std::to_string(pts.size()) +
                     " distinct vertices (at least 3 are needed)");
  const size_t n = pts.size();
  double spread = 0;  // all vertices on one line: no area at all
  for (size_t k = 2; k < n; ++k) spread = std::max(spread, std::abs(cross(pts[0], pts[1], pts[k])));
  if (spread < 1e-9) throw InputError(src + ": empty region: the polygon's vertices lie on one line");
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d &a = pts[i], &b = pts[(i + 1) % n];
    // The next edge turning straight back over this one.
    const Eigen::Vector2d& c = pts[(i + 2) % n];
    if (cross(a, b, c) == 0 && (b - a).dot(c - b) < 0)
      throw InputError(src + ": the polygon intersects itself (edge " + std::to_string(i) + " " + fmt(a) +
                       "-" + fmt(b) + " doubles back along the next one)");
    for (size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the closing edge
      if (segments_meet(a, b, pts[j], pts[(j + 1) % n]))
        throw InputError(src + ": the polygon intersects itself: edge " + std::to_string(i) + " " + fmt(a) +
                         "-" + fmt(b) + " meets edge " + std::to_string(j) + " " + fmt(pts[j]) + "-" +
                         fmt(pts[(j + 1) % n]));
    }
  }
  // After the crossing test: a bow tie's signed areas cancel, but it is reported as crossing.
  double area2 = 0;
  for (size_t i = 0; i < n; ++i) area2 += cross(Eigen::Vector2d::Zero(), pts[i], pts[(i + 1) % n]);
  if (std::abs(area2) < 1.0) throw InputError(src + ": empty region: the polygon encloses no area");
  SilhouetteRegion r;
  r.kind = "polygon";
  Outline o;
  o.points.resize(static_cast<Eigen::Index>(n), 2);
  for (size_t i = 0; i < n; ++i) o.points.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  r.outlines.push_back(std::move(o));
  return r;
}

// Border polygons of a 0/255 raster: its contours (outer and holes) through the boundary pixels'
// centres, simplified by Douglas–Peucker (1 px).
std::vector<Outline> raster_outlines(const cv::Mat& bin) {
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(bin, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  std::vector<Outline> out;
  for (size_t i = 0; i < contours.size(); ++i) {
    std::vector<cv::Point> simple;
    cv::approxPolyDP(contours[i], simple, 1.0, true);
    if (simple.size() < 3 || std::abs(cv::contourArea(simple)) < 0.5) continue;
    Outline o;
    o.hole = hierarchy[i][3] >= 0;
    o.points.resize(static_cast<Eigen::Index>(simple.size()), 2);
    for (size_t k = 0; k < simple.size(); ++k)
      o.points.row(static_cast<Eigen::Index>(k)) << simple[k].x + 0.5, simple[k].y + 0.5;
    out.push_back(std::move(o));
  }
  return out;
}

SilhouetteRegion mask_region(const RegionRequest& req, int w, int h) {
  const Image& m = req.mask;
  if (m.width != w || m.height != h)
    throw InputError(req.source + ": the region mask is " + std::to_string(m.width) + "x" +
                     std::to_string(m.height) + " but the layer's view is " + std::to_string(w) + "x" +
                     std::to_string(h));
  cv::Mat bin(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) bin.at<uint8_t>(y, x) = region_mask_pixel(m, x, y) ? 255 : 0;
  if (cv::countNonZero(bin) == 0)
    throw InputError(req.source + ": empty region: no pixel of the mask is set (value >= 128)");
  SilhouetteRegion r;
  r.kind = "mask";
  r.outlines = raster_outlines(bin);
  if (r.outlines.empty())
    throw InputError(req.source +
                     ": empty region: the mask's set pixels enclose no area (thin lines or dots)");
  return r;
}

SilhouetteRegion pick_region(const RegionRequest& req, const Image& coverage_mask,
                             const SilhouetteOptions& so) {
  const int w = coverage_mask.width, h = coverage_mask.height;
  const Eigen::Vector2d p = req.pick ? *req.pick : Eigen::Vector2d::Zero();
  if (req.pick && (!p.allFinite() || p.x() < 0 || p.y() < 0 || p.x() >= w || p.y() >= h))
    throw InputError(req.source + ": the picked point " + fmt(p) + " lies outside the " + std::to_string(w) +
                     "x" + std::to_string(h) + " image of the layer's view");
  Image cov;
  try {
    cov = silhouette_coverage(coverage_mask, so);
  } catch (const InputError& e) {
    throw InputError(req.source + ": nothing to pick: " + e.what());
  }
  cv::Mat bin(h, w, CV_8U, cov.data.data());
  cv::Mat mine, others;
  if (!req.part.empty()) {  // a selected part: it, against the rest of the silhouette
    if (req.part.width != w || req.part.height != h || req.part.channels != 1)
      throw InputError(req.source + ": the selected part's mask does not match the layer's view");
    cv::Mat part(h, w, CV_8U, const_cast<uint8_t*>(req.part.data.data()));
    mine = (part > 0) & (bin > 0);
    if (cv::countNonZero(mine) == 0)
      throw InputError(req.source + ": the selected part covers none of the layer's silhouette");
    others = (bin > 0) & ~mine;
  } else {
    cv::Mat labels;
    cv::connectedComponents(bin, labels, 8, CV_32S);
    const int px = static_cast<int>(std::floor(p.x())), py = static_cast<int>(std::floor(p.y()));
    const int picked = labels.at<int>(py, px);
    if (picked == 0)
      throw InputError(
          req.source + ": the picked point " + fmt(p) +
          " is on the background (no part of the silhouette there, after the threshold, the depth range"
          " and the speck removal)");
    // Distances to the picked component and to all the others; the region is the picked one's side.
    mine = labels == picked;
    others = (labels > 0) & (labels != picked);
  }
  cv::Mat not_mine, not_others, d_mine, d_others;
  cv::bitwise_not(mine, not_mine);
  cv::bitwise_not(others, not_others);
  cv::distanceTransform(not_mine, d_mine, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  if (cv::countNonZero(others) > 0)
    cv::distanceTransform(not_others, d_others, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  else
    d_others = cv::Mat(h, w, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat region(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float a = d_mine.at<float>(y, x), b = d_others.at<float>(y, x);
      region.at<uint8_t>(y, x) = (a <= kPickBandPx && a < b) ? 255 : 0;
    }
  SilhouetteRegion r;
  r.kind = req.pick ? "pick" : "mask";
  r.pick = p;
  r.outlines = raster_outlines(region);
  if (r.outlines.empty()) throw InputError(req.source + ": the part at " + fmt(p) + " is too small to rig");
  return r;
}

}  // namespace

std::vector<Eigen::Vector2d> parse_region_polygon(const std::string& text, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw FormatError(what + ": malformed JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("polygon"))
    throw FormatError(what + ": expected an object {\"polygon\": [[x, y], ...]}");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "polygon") throw FormatError(what + ": unknown key '" + it.key() + "'");
  const json& poly = j["polygon"];
  if (!poly.is_array()) throw FormatError(what + ": \"polygon\" must be an array of [x, y] pairs");
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i < poly.size(); ++i) {
    const json& v = poly[i];
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
      throw FormatError(what + ": polygon vertex " + std::to_string(i) + " must be [x, y] (two numbers)");
    const Eigen::Vector2d p(v[0].get<double>(), v[1].get<double>());
    if (!p.allFinite()) throw FormatError(what + ": polygon vertex " + std::to_string(i) + " is not finite");
    out.push_back(p);
  }
  return out;
}

bool region_mask_pixel(const Image& m, int x, int y) {
  const uint8_t* px = m.pixel(x, y);
  if (m.channels == 4) return px[3] >= 128;
  if (m.channels == 3) return (static_cast<int>(px[0]) + px[1] + px[2]) >= 3 * 128;
  return px[0] >= 128;
}

SilhouetteRegion resolve_region(const RegionRequest& req, const Image& coverage_mask,
                                const SilhouetteOptions& so) {
  const int given = (req.polygon.empty() ? 0 : 1) + (req.mask.empty() ? 0 : 1) + (req.pick ? 1 : 0);
  if (given == 0) return {};
  if (given > 1) throw InputError(req.source + ": give one of a polygon, a mask and a pick, not several");
  if (coverage_mask.empty()) throw InputError(req.source + ": no view to resolve the region in");
  if (!req.part.empty() && req.mask.empty()) return pick_region(req, coverage_mask, so);
  if (!req.polygon.empty()) return polygon_region(req, coverage_mask.width, coverage_mask.height);
  if (!req.mask.empty()) return mask_region(req, coverage_mask.width, coverage_mask.height);
  return pick_region(req, coverage_mask, so);
}

bool region_contains(const SilhouetteRegion& r, const Eigen::Vector2d& p) {
  if (r.empty()) return true;
  bool inside = false;
  for (const Outline& o : r.outlines) {
    const Eigen::Index m = o.points.rows();
    for (Eigen::Index i = 0, j = m - 1; i < m; j = i++) {
      const double xi = o.points(i, 0), yi = o.points(i, 1), xj = o.points(j, 0), yj = o.points(j, 1);
      if ((yi > p.y()) != (yj > p.y()) && p.x() < (xj - xi) * (p.y() - yi) / (yj - yi) + xi) inside = !inside;
    }
  }
  return inside;
}

double region_border_distance(const SilhouetteRegion& r, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Outline& o : r.outlines) {
    const Eigen::Index m = o.points.rows();
    for (Eigen::Index i = 0; i < m; ++i)
      best = std::min(
          best, segment_distance(p, o.points.row(i).transpose(), o.points.row((i + 1) % m).transpose()));
  }
  return best;
}

std::vector<int> region_border_vertices(const RigMesh& mesh, const SilhouetteRegion& r) {
  std::vector<int> out;
  if (r.empty()) return out;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    if (region_border_distance(r, mesh.vertices.row(v).transpose()) <= kRegionBorderTolerancePx)
      out.push_back(static_cast<int>(v));
  return out;
}

}  // namespace anamorph
