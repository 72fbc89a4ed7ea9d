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

// A 1-row BGR image whose outside (left of x = edge) is shaded: its colour changes by `ramp` grey
// levels per pixel (a floor's shading towards the camera), the inside uniform.
cv::Mat3b ShadedRow(double edge, cv::Vec3d out_at_edge, double ramp, cv::Vec3d in, int width = 40) {
  cv::Mat3b img(1, width);
  for (int k = 0; k < width; ++k) {
    const double inside = std::clamp(k + 0.5 - edge, 0.0, 1.0);
    const cv::Vec3d out = out_at_edge + cv::Vec3d::all(ramp * (k - edge));
    const cv::Vec3d v = out * (1 - inside) + in * inside;
    img(0, k) = cv::Vec3b(cv::saturate_cast<uchar>(v[0]), cv::saturate_cast<uchar>(v[1]),
                          cv::saturate_cast<uchar>(v[2]));
  }
  return img;
}

TEST(SubPixelStep, AShadedSideIsModelledAsARamp) {
  using stereoplanes::StepSides;
  for (double edge : {15.5, 15.8, 16.3}) {
    // The outside brightens by 1.5 grey levels per pixel away from the edge (as the floor below
    // a box of the bench's rooms), the step is about 45 grey levels per channel.
    const cv::Mat3b img = ShadedRow(edge, {100, 130, 165}, -1.5, {55, 90, 115});
    const int first = static_cast<int>(std::ceil(edge));
    const double uniform = SubPixelStep(img, 0, first, +1, 12, StepSides::kUniform);
    const double shaded = SubPixelStep(img, 0, first, +1, 12, StepSides::kShaded);
    ASSERT_TRUE(std::isfinite(uniform) && std::isfinite(shaded)) << edge;
    // One colour read 4-5 px from the edge puts the shading into the coverage: the edge found
    // ~0.15 px into the outside. The ramp model finds it to a few hundredths (8-bit rounding).
    EXPECT_GT(std::abs(uniform - edge), 0.1) << edge;
    EXPECT_NEAR(shaded, edge, 0.05) << edge;
  }
  // Uniform sides: the same edge either way.
  const cv::Mat3b flat = Row(20.3, {30, 30, 30}, {220, 220, 220});
  EXPECT_NEAR(SubPixelStep(flat, 0, 21, +1, 12, StepSides::kShaded), 20.3, 0.01);
  // A textured outside is refused by both models, and the shaded one needs 7 px outside.
  cv::Mat3b textured = Row(20.3, {30, 30, 30}, {220, 220, 220});
  textured(0, 15) = cv::Vec3b(90, 90, 90);
  textured(0, 16) = cv::Vec3b(0, 0, 0);
  EXPECT_TRUE(std::isnan(SubPixelStep(textured, 0, 21, +1, 12, StepSides::kShaded)));
  const cv::Mat3b near_side = Row(6.3, {30, 30, 30}, {220, 220, 220});
  EXPECT_NEAR(SubPixelStep(near_side, 0, 6, +1, 12, StepSides::kUniform), 6.3, 0.01);
  EXPECT_TRUE(std::isnan(SubPixelStep(near_side, 0, 6, +1, 12, StepSides::kShaded)));
  EXPECT_NEAR(SubPixelStep(near_side, 0, 7, +1, 12, StepSides::kShaded), 6.3, 0.01);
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
