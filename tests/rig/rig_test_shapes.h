// Coverage masks drawn with OpenCV for the rig tests and benchmarks (filled ellipses, rings, several
// components, specks, a blobby bear). Test-only helper; header-only on purpose (two small users).
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "anamorph/core/image.h"

namespace anamorph::test {

inline Image to_image(const cv::Mat& m) {
  Image img(m.cols, m.rows, 1);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) *img.pixel(x, y) = m.at<uint8_t>(y, x);
  return img;
}

inline void ellipse(cv::Mat& m, double cx, double cy, double ax, double ay, double angle_deg,
                    int value = 255) {
  cv::ellipse(m,
              cv::RotatedRect({static_cast<float>(cx), static_cast<float>(cy)},
                              {static_cast<float>(2 * ax), static_cast<float>(2 * ay)},
                              static_cast<float>(angle_deg)),
              cv::Scalar(value), cv::FILLED, cv::LINE_8);
}

inline Image ellipse_mask(int w = 400, int h = 400) {
  cv::Mat m(h, w, CV_8U, cv::Scalar(0));
  ellipse(m, w * 0.5, h * 0.5, w * 0.3, h * 0.2, 20);
  return to_image(m);
}

// A disc of radius 120 with a hole of radius 50, both centred at (200, 200).
inline Image ring_mask() {
  cv::Mat m(400, 400, CV_8U, cv::Scalar(0));
  cv::circle(m, {200, 200}, 120, cv::Scalar(255), cv::FILLED);
  cv::circle(m, {200, 200}, 50, cv::Scalar(0), cv::FILLED);
  return to_image(m);
}

// Two discs (centres (110, 200) and (290, 200), radius 70) and three 2×2 specks near (200, 60).
inline Image two_blobs_with_specks() {
  cv::Mat m(400, 400, CV_8U, cv::Scalar(0));
  cv::circle(m, {110, 200}, 70, cv::Scalar(255), cv::FILLED);
  cv::circle(m, {290, 200}, 70, cv::Scalar(255), cv::FILLED);
  for (int k = 0; k < 3; ++k) cv::rectangle(m, cv::Rect(180 + 15 * k, 60, 2, 2), cv::Scalar(255), cv::FILLED);
  return to_image(m);
}

// A character-like silhouette: head, ears, body, arms, legs (ellipses), about 400×400.
inline Image bear_mask(int w = 400, int h = 400) {
  cv::Mat m(h, w, CV_8U, cv::Scalar(0));
  const double s = w / 400.0;
  ellipse(m, 200 * s, 110 * s, 62 * s, 56 * s, 0);  // head
  ellipse(m, 150 * s, 62 * s, 22 * s, 22 * s, 0);   // ears
  ellipse(m, 250 * s, 62 * s, 22 * s, 22 * s, 0);
  ellipse(m, 200 * s, 235 * s, 80 * s, 95 * s, 0);    // body
  ellipse(m, 110 * s, 215 * s, 55 * s, 20 * s, -35);  // arms
  ellipse(m, 290 * s, 215 * s, 55 * s, 20 * s, 35);
  ellipse(m, 160 * s, 330 * s, 30 * s, 50 * s, 10);  // legs
  ellipse(m, 240 * s, 330 * s, 30 * s, 50 * s, -10);
  return to_image(m);
}

}  // namespace anamorph::test
