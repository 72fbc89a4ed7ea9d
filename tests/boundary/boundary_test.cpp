#include "stereoplanes/boundary/boundary.h"

#include <gtest/gtest.h>

namespace stereoplanes::boundary {
namespace {

// A 40x30 rectangle (region 1) inside a 100x80 background (region 0).
Segmentation Rectangle() {
  cv::Mat1i labels(80, 100, 0);
  labels(cv::Rect(30, 20, 40, 30)).setTo(1);
  return BuildSegmentation(labels, cv::Mat());
}

TEST(Boundary, JointsAtCornersAndSamplesOnlyAlongVerticalEdges) {
  const Segmentation seg = Rectangle();
  const Boundaries b = ExtractBoundaries(seg, BoundaryOptions{});
  std::vector<cv::Point> joints, samples;
  for (int i = b.first_point[1]; i < b.first_point[2]; ++i) {
    const InterestPoint& p = b.points[i];
    EXPECT_EQ(seg.labels(p.px.y, p.px.x), 1);  // on the region
    (p.joint ? joints : samples).push_back(p.px);
  }
  ASSERT_EQ(joints.size(), 4u);
  for (const cv::Point& c : joints) {
    EXPECT_TRUE(c.x == 30 || c.x == 69) << c;
    EXPECT_TRUE(c.y == 20 || c.y == 49) << c;
  }
  ASSERT_FALSE(samples.empty());
  for (const cv::Point& s : samples)
    EXPECT_TRUE(s.x == 30 || s.x == 69) << "sampled off a vertical edge: " << s;
  // 29 px vertical edges, every 3 px: 8 inner samples each.
  EXPECT_EQ(samples.size(), 16u);
}

TEST(Boundary, PointsOnTheImageBorderAreFlagged) {
  const Segmentation seg = Rectangle();
  const Boundaries b = ExtractBoundaries(seg, BoundaryOptions{});
  int border = 0;
  for (int i = b.first_point[0]; i < b.first_point[1]; ++i) {
    const InterestPoint& p = b.points[i];
    const bool near = p.px.x < 3 || p.px.y < 3 || p.px.x >= 97 || p.px.y >= 77;
    EXPECT_EQ(p.on_border, near);
    border += p.on_border;
  }
  EXPECT_GT(border, 0);  // the background's outline is the image frame
}

// The background holds the rectangle as a hole: the hole's outline is an edge of the background
// too (a table around an object standing on it) and gets its points, on the background's pixels
// next to the rectangle, joints at its corners and samples along its vertical sides only.
TEST(Boundary, TheOutlineOfAHoleGetsPoints) {
  const Segmentation seg = Rectangle();
  const Boundaries b = ExtractBoundaries(seg, BoundaryOptions{});
  int joints = 0, samples = 0;
  for (int i = b.first_point[0]; i < b.first_point[1]; ++i) {
    const InterestPoint& p = b.points[i];
    EXPECT_EQ(seg.labels(p.px.y, p.px.x), 0);
    if (p.on_border) continue;  // the image frame
    // Next to the rectangle (x 30..69, y 20..49): one pixel outside it.
    EXPECT_TRUE(p.px.x >= 29 && p.px.x <= 70 && p.px.y >= 19 && p.px.y <= 50) << p.px;
    EXPECT_TRUE(p.px.x == 29 || p.px.x == 70 || p.px.y == 19 || p.px.y == 50) << p.px;
    if (p.joint) {
      ++joints;
      EXPECT_TRUE((p.px.x <= 30 || p.px.x >= 69) && (p.px.y <= 20 || p.px.y >= 49)) << p.px;
    } else {
      ++samples;
      EXPECT_TRUE(p.px.x == 29 || p.px.x == 70) << "sampled off a vertical side: " << p.px;
    }
  }
  EXPECT_GE(joints, 4);
  EXPECT_GE(samples, 16);
  // A hole outline shorter than min_hole_perimeter_px gets none: the frame's points alone.
  BoundaryOptions outer_only;
  outer_only.min_hole_perimeter_px = 1000;
  const Boundaries o = ExtractBoundaries(seg, outer_only);
  for (int i = o.first_point[0]; i < o.first_point[1]; ++i) EXPECT_TRUE(o.points[i].on_border);
  EXPECT_EQ(o.first_point[2] - o.first_point[1], b.first_point[2] - b.first_point[1]);
}

}  // namespace
}  // namespace stereoplanes::boundary
