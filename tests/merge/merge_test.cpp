#include "stereoplanes/merge/merge.h"

#include <gtest/gtest.h>

#include "stereoplanes/synth/synth.h"

namespace stereoplanes::merge {
namespace {

// A small rendered room, and the ground-truth id of its floor.
synth::RenderedFrame SmallRoom() {
  synth::SynthOptions o;
  o.width = 200;
  o.height = 150;
  o.fx = 160;
  o.supersample = 2;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

int FloorId(const synth::RenderedFrame& f) {
  for (const auto& p : f.scene.planes) {
    if (p.name == "floor") return p.id;
  }
  return -1;
}

// The floor of a rendered room cut in two regions (as a shadow would cut it): both halves carry
// nearly the floor's plane; merging rejoins them into one group with one plane. A third region
// with no plane of its own adopts its neighbour's.
TEST(Merge, RejoinsAPlaneSplitInTwoAndFillsAPlanelessRegion) {
  const auto f = SmallRoom();
  const int floor = FloorId(f);
  cv::Mat1i labels(f.left.size(), 3);  // everything else
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) != floor) continue;
      labels(y, x) = x < 70 ? 0 : (x < 140 ? 1 : 2);
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = f.scene.FindPlane(floor)->disparity;
  std::vector<RegionHypothesis> hyp(4);
  auto points = [&](int x0, int x1, double bias) {
    std::vector<fit::DisparityPoint> pts;
    for (int x = x0; x < x1; x += 5) {
      for (int y = 110; y < 150; y += 5) {
        const double e = ((x + y) / 5) % 2 ? bias : -bias;  // matching noise of +-bias
        pts.push_back({double(x), double(y), gt.At(x, y) + e, 1});
      }
    }
    return pts;
  };
  hyp[0].plane = DisparityPlane{gt.a, gt.b, gt.c + 0.1};
  hyp[0].inliers = points(0, 70, 0.1);
  hyp[1].plane = DisparityPlane{gt.a, gt.b, gt.c - 0.1};
  hyp[1].inliers = points(70, 140, -0.1);
  // Region 2 has no plane; region 3 (the rest of the room) none either.
  const MergeResult r = MergePlanes(f.left, f.right, seg, hyp, f.scene.calibration, MergeOptions{},
                                    fit::FitOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  EXPECT_EQ(r.group_of_region[0], r.group_of_region[1]);
  EXPECT_EQ(r.group_of_region[2], r.group_of_region[0]) << "region 2 adopts the floor plane";
  const DisparityPlane& p = r.group_plane[r.group_of_region[0]];
  EXPECT_NEAR(p.At(100, 140), gt.At(100, 140), 0.05);
  EXPECT_EQ(r.group_of_region[3], -1) << "the floor plane does not explain the walls";
}

// A given (fixed) ground plane survives a merge with a near-identical neighbour, even when the
// neighbour has the lower label and so becomes the group's root.
TEST(Merge, FixedGroundPlaneIsKeptExactly) {
  const auto f = SmallRoom();
  const int floor = FloorId(f);
  cv::Mat1i labels(f.left.size(), 2);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) == floor) labels(y, x) = x < 100 ? 0 : 1;
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = f.scene.FindPlane(floor)->disparity;
  std::vector<RegionHypothesis> hyp(3);
  hyp[0].plane = DisparityPlane{gt.a, gt.b, gt.c + 0.05};
  hyp[1].plane = gt;
  hyp[1].fixed = true;
  const MergeResult r = MergePlanes(f.left, f.right, seg, hyp, f.scene.calibration, MergeOptions{},
                                    fit::FitOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  ASSERT_EQ(r.group_of_region[0], r.group_of_region[1]);
  const DisparityPlane& p = r.group_plane[r.group_of_region[1]];
  EXPECT_EQ(p.c, gt.c);
  EXPECT_TRUE(r.group_fixed[r.group_of_region[1]]);
}

}  // namespace
}  // namespace stereoplanes::merge
