// SubPixelStep against rows drawn with exact box-filter coverage of a step at a known position.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/subpixel_edge.h"

namespace {

using stereoplanes::SubPixelStep;

// A 1-row BGR image: `out` colour left of x = edge, `in` colour right of it (dir = +1), each
// pixel the coverage-weighted mix (pixel k covers [k - 0.5, k + 0.5]).
cv::Mat3b Row(double edge, cv::Vec3d out, cv::Vec3d in, int width = 40) {
  cv::Mat3b img(1, width);
  for (int k = 0; k < width; ++k) {
    const double inside = std::clamp(k + 0.5 - edge, 0.0, 1.0);
    const cv::Vec3d v = out * (1 - inside) + in * inside;
    img(0, k) = cv::Vec3b(cv::saturate_cast<uchar>(v[0]), cv::saturate_cast<uchar>(v[1]),
                          cv::saturate_cast<uchar>(v[2]));
  }
  return img;
}

TEST(SubPixelStep, FindsTheEdgeToAFractionOfAPixel) {
  for (double edge : {15.5, 15.73, 16.0, 16.21, 16.94}) {
    const cv::Mat3b img = Row(edge, {40, 40, 200}, {200, 80, 40});
    const int first = static_cast<int>(std::ceil(edge));  // the first pixel mostly inside
    // 8-bit rounding of the mixed pixel limits the precision to about 1/256 of the step.
    EXPECT_NEAR(SubPixelStep(img, 0, first, +1, 12), edge, 0.01) << edge;
    // The same edge seen from the other side (the inside to the left).
    cv::Mat3b flipped;
    cv::flip(img, flipped, 1);
    const double mirrored = 39 - edge;
    EXPECT_NEAR(SubPixelStep(flipped, 0, static_cast<int>(std::floor(mirrored)), -1, 12), mirrored,
                0.01)
        << edge;
  }
  // The window tolerates a first pixel two off.
  const cv::Mat3b img = Row(20.3, {30, 30, 30}, {220, 220, 220});
  EXPECT_NEAR(SubPixelStep(img, 0, 22, +1, 12), 20.3, 0.01);
  EXPECT_NEAR(SubPixelStep(img, 0, 19, +1, 12), 20.3, 0.01);
  cv::Mat1b grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  EXPECT_NEAR(SubPixelStep(grey, 0, 21, +1, 12), 20.3, 0.01);
}

TEST(SubPixelStep, RefusesWhatIsNotACleanStep) {
  const cv::Mat3b img = Row(20.3, {100, 100, 100}, {108, 108, 108});
  EXPECT_TRUE(std::isnan(SubPixelStep(img, 0, 21, +1, 20)));  // too little contrast
  cv::Mat3b textured = Row(20.3, {30, 30, 30}, {220, 220, 220});
  textured(0, 24) = cv::Vec3b(120, 120, 120);  // the inside is not uniform
  EXPECT_TRUE(std::isnan(SubPixelStep(textured, 0, 21, +1, 12)));
  EXPECT_TRUE(std::isnan(SubPixelStep(img, 0, 3, +1, 1)));   // the window leaves the image
  EXPECT_TRUE(std::isnan(SubPixelStep(img, 1, 21, +1, 1)));  // no such row
}

}  // namespace
