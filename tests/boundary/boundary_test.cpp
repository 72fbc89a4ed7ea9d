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

}  // namespace
}  // namespace stereoplanes::boundary
