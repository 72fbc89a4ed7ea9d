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

// A region split in two (its right half relabelled 4, a new label) updated in place equals the
// segmentation built afresh: statistics, border flags and adjacency.
TEST(Segmentation, AnUpdateAfterASplitEqualsARebuild) {
  cv::Mat1i labels(40, 60, 0);
  labels(cv::Rect(20, 0, 40, 25)) = 1;
  labels(cv::Rect(0, 25, 60, 15)) = 2;
  labels(cv::Rect(25, 5, 20, 15)) = 3;  // inside region 1
  cv::Mat3b image(40, 60);
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 60; ++x) image(y, x) = cv::Vec3b(x * 4, y * 6, (x * y) % 256);
  }
  Segmentation seg = BuildSegmentation(labels, image);
  cv::Mat1i split = labels.clone();
  for (int y = 0; y < 40; ++y) {
    for (int x = 40; x < 60; ++x) {
      if (split(y, x) == 1) split(y, x) = 4;
    }
  }
  UpdateSegmentation(seg, split, {1, 4}, cv::Rect(20, 0, 40, 25), image);
  const Segmentation fresh = BuildSegmentation(split, image);
  ASSERT_EQ(seg.regions.size(), fresh.regions.size());
  for (std::size_t l = 0; l < fresh.regions.size(); ++l) {
    const RegionStats &a = seg.regions[l], &b = fresh.regions[l];
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.area_px, b.area_px) << l;
    EXPECT_EQ(a.bbox, b.bbox) << l;
    EXPECT_NEAR((a.centroid_px - b.centroid_px).norm(), 0, 1e-9) << l;
    EXPECT_NEAR((a.mean_color - b.mean_color).norm(), 0, 1e-9) << l;
    EXPECT_EQ(a.touches_border, b.touches_border) << l;
  }
  ASSERT_EQ(seg.adjacency.size(), fresh.adjacency.size());
  for (std::size_t k = 0; k < fresh.adjacency.size(); ++k) {
    EXPECT_EQ(seg.adjacency[k].a, fresh.adjacency[k].a);
    EXPECT_EQ(seg.adjacency[k].b, fresh.adjacency[k].b);
    EXPECT_EQ(seg.adjacency[k].shared_boundary_px, fresh.adjacency[k].shared_boundary_px) << k;
  }
  EXPECT_EQ(cv::countNonZero(seg.labels != fresh.labels), 0);
}

TEST(Segmentation, RejectsBadLabelsAndSizes) {
  cv::Mat1i labels(3, 3, -2);
  EXPECT_THROW(BuildSegmentation(labels, cv::Mat()), Error);
  cv::Mat1i ok(3, 3, 0);
  EXPECT_THROW(BuildSegmentation(ok, cv::Mat3b(4, 4)), Error);
}

}  // namespace
}  // namespace stereoplanes
