#include "stereoplanes/core/segmentation.h"

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"

namespace stereoplanes {
namespace {

// 6x4 label image:
//   0 0 0 1 1 1
//   0 0 0 1 1 1
//   2 2 2 2 1 1
//   2 2 2 2 -1 -1
TEST(Segmentation, StatsAndAdjacencyMatchAHandCount) {
  cv::Mat1i labels = (cv::Mat1i(4, 6) << 0, 0, 0, 1, 1, 1,  //
                      0, 0, 0, 1, 1, 1,                     //
                      2, 2, 2, 2, 1, 1,                     //
                      2, 2, 2, 2, -1, -1);
  cv::Mat3b image(4, 6, cv::Vec3b(10, 20, 30));
  image(0, 0) = cv::Vec3b(70, 20, 30);
  const Segmentation seg = BuildSegmentation(labels, image);
  ASSERT_EQ(seg.regions.size(), 3u);
  EXPECT_EQ(seg.regions[0].area_px, 6);
  EXPECT_EQ(seg.regions[1].area_px, 8);
  EXPECT_EQ(seg.regions[2].area_px, 8);
  EXPECT_EQ(seg.regions[0].bbox, cv::Rect(0, 0, 3, 2));
  EXPECT_DOUBLE_EQ(seg.regions[0].centroid_px.x(), 1.0);
  EXPECT_DOUBLE_EQ(seg.regions[0].centroid_px.y(), 0.5);
  EXPECT_DOUBLE_EQ(seg.regions[0].mean_color[0], 20.0);  // (70 + 5 * 10) / 6
  EXPECT_TRUE(seg.regions[2].touches_border);
  // 0-1: two vertical pairs; 0-2: three; 1-2: (3,2)-(4,2) one horizontal + (3,1)-(3,2) one.
  ASSERT_EQ(seg.adjacency.size(), 3u);
  EXPECT_EQ(seg.adjacency[0].a, 0);
  EXPECT_EQ(seg.adjacency[0].b, 1);
  EXPECT_EQ(seg.adjacency[0].shared_boundary_px, 2);
  EXPECT_EQ(seg.adjacency[1].b, 2);
  EXPECT_EQ(seg.adjacency[1].shared_boundary_px, 3);
  EXPECT_EQ(seg.adjacency[2].a, 1);
  EXPECT_EQ(seg.adjacency[2].shared_boundary_px, 2);
  EXPECT_EQ(seg.Neighbours(1), (std::vector<int>{0, 2}));
}

TEST(Segmentation, RejectsBadLabelsAndSizes) {
  cv::Mat1i labels(3, 3, -2);
  EXPECT_THROW(BuildSegmentation(labels, cv::Mat()), Error);
  cv::Mat1i ok(3, 3, 0);
  EXPECT_THROW(BuildSegmentation(ok, cv::Mat3b(4, 4)), Error);
}

}  // namespace
}  // namespace stereoplanes
