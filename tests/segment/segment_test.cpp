#include "stereoplanes/segment/segment.h"

#include <map>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::segment {
namespace {

synth::RenderedFrame Room(synth::TextureMode t) {
  synth::SynthOptions o;
  o.width = 240;
  o.height = 180;
  o.fx = 190;
  o.texture = t;
  o.supersample = 2;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

// Share of the pixels of regions larger than min_px that fall on their region's majority
// ground-truth plane: 1 = no region straddles two planes.
double Purity(const Segmentation& seg, const cv::Mat1i& gt, int min_px) {
  std::vector<std::map<int, int>> hist(seg.regions.size());
  for (int i = 0; i < static_cast<int>(gt.total()); ++i) ++hist[seg.labels(i)][gt(i)];
  long inside = 0, total = 0;
  for (std::size_t r = 0; r < hist.size(); ++r) {
    if (seg.regions[r].area_px < min_px) continue;
    int best = 0;
    for (const auto& [id, c] : hist[r]) best = std::max(best, c);
    inside += best;
    total += seg.regions[r].area_px;
  }
  return total ? static_cast<double>(inside) / static_cast<double>(total) : 0.0;
}

TEST(Segment, GraphRegionsDoNotStraddleTexturelessPlanes) {
  const auto f = Room(synth::TextureMode::kNone);
  const Segmentation seg = SegmentImage(f.left, SegmentOptions{});
  EXPECT_GT(seg.regions.size(), 5u);
  // Measured 0.966: a few regions leak across edges of equal colour and shading.
  EXPECT_GT(Purity(seg, f.scene.plane_labels, 200), 0.95);
  // Deterministic and dense labels.
  const Segmentation again = SegmentImage(f.left, SegmentOptions{});
  EXPECT_EQ(cv::countNonZero(seg.labels != again.labels), 0);
  for (const auto& r : seg.regions) EXPECT_GE(r.area_px, SegmentOptions{}.min_region_px);
}

TEST(Segment, MeanShiftRegionsDoNotStraddleTexturelessPlanes) {
  const auto f = Room(synth::TextureMode::kNone);
  SegmentOptions o;
  o.method = SegmentMethod::kMeanShift;
  const Segmentation seg = SegmentImage(f.left, o);
  // Measured 0.84: mean-shift merges more across weak edges than the graph method.
  EXPECT_GT(Purity(seg, f.scene.plane_labels, 200), 0.8);
}

TEST(Segment, RefusesBadImagesAndOptions) {
  EXPECT_THROW(SegmentImage(cv::Mat(), SegmentOptions{}), Error);
  EXPECT_THROW(SegmentImage(cv::Mat1f(10, 10), SegmentOptions{}), Error);
  SegmentOptions o;
  o.graph_k = -1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes::segment
