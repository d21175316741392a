// Rig previews with OpenCV (see anamorph/rig/preview.h).
#include "anamorph/rig/preview.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/rig/rig_warp.h"

namespace anamorph {
namespace {

constexpr int kShift = 4;  // sub-pixel bits for OpenCV drawing

cv::Point to_cv(const Eigen::Vector2d& p) {  // pixel centres are at +0.5 in our convention
  return {static_cast<int>(std::lround((p.x() - 0.5) * (1 << kShift))),
          static_cast<int>(std::lround((p.y() - 0.5) * (1 << kShift)))};
}

void check_size(const Image& img, const Rig& rig, const char* fn) {
  if (img.width != rig.camera.width || img.height != rig.camera.height)
    throw InputError(std::string(fn) + ": image is " + std::to_string(img.width) + "x" +
                     std::to_string(img.height) + " but the rig is " + std::to_string(rig.camera.width) +
                     "x" + std::to_string(rig.camera.height));
  if (img.channels != 1 && img.channels != 3 && img.channels != 4)
    throw InputError(std::string(fn) + ": image has " + std::to_string(img.channels) +
                     " channels (1, 3 or 4)");
  if (img.data.size() != static_cast<size_t>(img.width) * img.height * img.channels)
    throw InputError(std::string(fn) + ": image data size does not match its dimensions");
}

}  // namespace

Image draw_rig_overlay(const Image& base, const Rig& rig, bool deformed, const std::string& caption) {
  const int w = rig.camera.width, h = rig.camera.height;
  Image out(w, h, 4, 255);
  if (!base.empty()) {
    check_size(base, rig, "draw_rig_overlay");
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const uint8_t* s = base.pixel(x, y);
        uint8_t* d = out.pixel(x, y);
        if (base.channels == 1) {
          d[0] = d[1] = d[2] = s[0];
        } else {
          d[0] = s[0], d[1] = s[1], d[2] = s[2];
          if (base.channels == 4) d[3] = s[3];
        }
      }
  }
  cv::Mat m(h, w, CV_8UC4, out.data.data());
  const Eigen::MatrixX2d X = deformed ? deformed_vertices(rig) : rig.mesh.vertices;
  const cv::Scalar edge(40, 90, 220, 255), handle(230, 30, 30, 255), moved(20, 170, 40, 255);
  // Edges at half opacity so the image stays readable under a dense mesh.
  cv::Mat edges = m.clone();
  for (Eigen::Index f = 0; f < rig.mesh.triangles.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = rig.mesh.triangles(f, k), b = rig.mesh.triangles(f, (k + 1) % 3);
      cv::line(edges, to_cv(X.row(a)), to_cv(X.row(b)), edge, 1, cv::LINE_AA, kShift);
    }
  cv::addWeighted(edges, 0.5, m, 0.5, 0.0, m);
  // The region's border in orange (fixed, so drawn at rest): outside it the map is the identity.
  const cv::Scalar region(255, 140, 0, 255);
  for (const Outline& o : rig.silhouette.region.outlines) {
    std::vector<cv::Point> pts;
    for (Eigen::Index i = 0; i < o.points.rows(); ++i) pts.push_back(to_cv(o.points.row(i).transpose()));
    cv::polylines(m, pts, true, region, 2, cv::LINE_AA, kShift);
  }
  if (rig.silhouette.region.kind == "pick")
    cv::drawMarker(m,
                   cv::Point(static_cast<int>(std::lround(rig.silhouette.region.pick.x() - 0.5)),
                             static_cast<int>(std::lround(rig.silhouette.region.pick.y() - 0.5))),
                   region, cv::MARKER_CROSS, 12, 2, cv::LINE_AA);
  // Bones (a thick violet segment with a dot at its first point), cages (teal polygons) and cuts
  // (a dashed-looking black-on-white polyline, at rest), each where the handles put them.
  const std::vector<HandlePose> poses = handle_poses(rig);
  auto posed = [&](int j, const Eigen::Vector2d& x) {
    return deformed ? poses[static_cast<size_t>(j)](x) : x;
  };
  const cv::Scalar bone_color(150, 40, 200, 255), cage_color(0, 150, 150, 255);
  for (const RigCut& cut : rig.cuts) {
    std::vector<cv::Point> pts;
    for (const Eigen::Vector2d& p : cut.points) pts.push_back(to_cv(p));
    cv::polylines(m, pts, false, cv::Scalar(255, 255, 255, 255), 4, cv::LINE_AA, kShift);
    cv::polylines(m, pts, false, cv::Scalar(0, 0, 0, 255), 2, cv::LINE_AA, kShift);
  }
  for (const RigCage& cage : rig.cages) {
    std::vector<cv::Point> pts;
    for (size_t k = 0; k < cage.corners.size(); ++k)
      pts.push_back(to_cv(posed(cage.handles[k], cage.corners[k])));
    cv::polylines(m, pts, true, cage_color, 2, cv::LINE_AA, kShift);
  }
  for (const RigBone& bone : rig.bones) {
    const Eigen::Vector2d a = posed(bone.handle, bone.from), b = posed(bone.handle, bone.to);
    cv::line(m, to_cv(a), to_cv(b), bone_color, 3, cv::LINE_AA, kShift);
    cv::circle(m, to_cv(b), 4 << kShift, bone_color, 1, cv::LINE_AA, kShift);
  }
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const RigHandle& hd = rig.handles[j];
    cv::circle(m, to_cv(hd.rest), 3 << kShift, handle, cv::FILLED, cv::LINE_AA, kShift);
    if (deformed) {
      const Eigen::Vector2d to = poses[j](hd.rest);
      cv::arrowedLine(m, to_cv(hd.rest), to_cv(to), moved, 1, cv::LINE_AA, kShift, 0.2);
      cv::circle(m, to_cv(to), 3 << kShift, moved, cv::FILLED, cv::LINE_AA, kShift);
    }
  }
  if (!caption.empty()) {  // bottom left, dark on a light box
    int baseline = 0;
    double scale = 0.4;
    cv::Size ts = cv::getTextSize(caption, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
    if (ts.width > w - 8) {  // shrink to fit the image's width
      scale *= static_cast<double>(w - 8) / ts.width;
      ts = cv::getTextSize(caption, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
    }
    const cv::Point org(4, h - 4 - baseline);
    cv::rectangle(m, org + cv::Point(-2, baseline + 2), org + cv::Point(ts.width + 2, -ts.height - 2),
                  cv::Scalar(255, 255, 255, 255), cv::FILLED);
    cv::putText(m, caption, org, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0, 255), 1, cv::LINE_AA);
  }
  return out;
}

Image warp_image(const Image& src, const Rig& rig, const WarpImageOptions& options) {
  check_size(src, rig, "warp_image");
  const int w = src.width, h = src.height, c = src.channels;
  Image out(w, h, c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* d = out.pixel(x, y);
      if (c == 1)
        d[0] = options.fill[3];
      else
        for (int k = 0; k < c; ++k) d[k] = options.fill[static_cast<size_t>(k)];
    }
  const RigWarp warp(rig);
  const Eigen::MatrixX3i& T = warp.all_triangles();
  const Eigen::MatrixX2d& P = warp.rest_points();
  const Eigen::MatrixX2d& D = warp.deformed_points();
  const int nr = warp.num_rig_triangles();
  auto sample = [&](double x, double y, uint8_t* dst) {  // bilinear, pixel centres at +0.5, clamped
    const double fx = std::clamp(x - 0.5, 0.0, w - 1.0), fy = std::clamp(y - 0.5, 0.0, h - 1.0);
    const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
    const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
    const double ax = fx - x0, ay = fy - y0;
    for (int k = 0; k < c; ++k) {
      const double v = (1 - ay) * ((1 - ax) * src.pixel(x0, y0)[k] + ax * src.pixel(x1, y0)[k]) +
                       ay * ((1 - ax) * src.pixel(x0, y1)[k] + ax * src.pixel(x1, y1)[k]);
      dst[k] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  };
  // Skirt triangles first (background), then the rig's (the model is on top).
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::Index b = pass == 0 ? nr : 0, e = pass == 0 ? T.rows() : nr;
    for (Eigen::Index t = b; t < e; ++t) {
      const Eigen::Vector2d q0 = D.row(T(t, 0)), q1 = D.row(T(t, 1)), q2 = D.row(T(t, 2));
      const Eigen::Vector2d e1 = q1 - q0, e2 = q2 - q0;
      const double det = e1.x() * e2.y() - e1.y() * e2.x();
      if (std::abs(det) < 1e-12) continue;
      const int xa = std::max(0, static_cast<int>(std::floor(std::min({q0.x(), q1.x(), q2.x()}) - 0.5)));
      const int xb = std::min(w - 1, static_cast<int>(std::ceil(std::max({q0.x(), q1.x(), q2.x()}) - 0.5)));
      const int ya = std::max(0, static_cast<int>(std::floor(std::min({q0.y(), q1.y(), q2.y()}) - 0.5)));
      const int yb = std::min(h - 1, static_cast<int>(std::ceil(std::max({q0.y(), q1.y(), q2.y()}) - 0.5)));
      const Eigen::Vector2d p0 = P.row(T(t, 0)), p1 = P.row(T(t, 1)), p2 = P.row(T(t, 2));
      for (int y = ya; y <= yb; ++y)
        for (int x = xa; x <= xb; ++x) {
          const double dx = x + 0.5 - q0.x(), dy = y + 0.5 - q0.y();
          const double l1 = (e2.y() * dx - e2.x() * dy) / det, l2 = (-e1.y() * dx + e1.x() * dy) / det;
          if (l1 < -1e-9 || l2 < -1e-9 || l1 + l2 > 1 + 1e-9) continue;
          const Eigen::Vector2d r = p0 + l1 * (p1 - p0) + l2 * (p2 - p0);
          sample(r.x(), r.y(), out.pixel(x, y));
        }
    }
  }
  return out;
}

}  // namespace anamorph
