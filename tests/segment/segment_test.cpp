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
  // The boundary refinement leaves no region below that size either (without its limit: one of
  // 41 pixels here).
  SegmentOptions refine;
  refine.boundary_refine_passes = 1;
  for (const auto& r : SegmentImage(f.left, refine).regions) {
    EXPECT_GE(r.area_px, refine.min_region_px);
  }
}

TEST(Segment, MeanShiftRegionsDoNotStraddleTexturelessPlanes) {
  const auto f = Room(synth::TextureMode::kNone);
  SegmentOptions o;
  o.method = SegmentMethod::kMeanShift;
  const Segmentation seg = SegmentImage(f.left, o);
  // Measured 0.84: mean-shift merges more across weak edges than the graph method.
  EXPECT_GT(Purity(seg, f.scene.plane_labels, 200), 0.8);
}

// Two flat colours meeting at an anti-aliased vertical edge: the blended columns are an edge
// strip, not a region; the two surfaces must meet at the edge itself.
TEST(Segment, EdgeStripsAreDissolvedIntoTheSurfacesThatMeetThere) {
  cv::Mat3b img(80, 120);
  const cv::Vec3f a(200, 160, 160), b(60, 90, 130);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      // Coverage of colour b: 0 left of the edge, 0.3 and 0.8 in the two blended columns.
      const float t = x < 60 ? 0.f : x == 60 ? 0.3f : x == 61 ? 0.8f : 1.f;
      const cv::Vec3f c = (1 - t) * a + t * b;
      img(y, x) =
          cv::Vec3b(static_cast<uchar>(c[0]), static_cast<uchar>(c[1]), static_cast<uchar>(c[2]));
    }
  }
  SegmentOptions o;
  o.smooth_sigma = 0;
  o.min_region_px = 20;
  o.max_strip_thickness_px = 0;
  const Segmentation raw = SegmentImage(img, o);
  ASSERT_GT(raw.regions.size(), 2u);  // without the option the blend is a region of its own
  o.max_strip_thickness_px = SegmentOptions{}.max_strip_thickness_px;
  const Segmentation seg = SegmentImage(img, o);
  ASSERT_EQ(seg.regions.size(), 2u);
  for (int y = 0; y < img.rows; ++y) {
    EXPECT_EQ(seg.labels(y, 60), seg.labels(y, 0)) << y;  // 30 % b: nearer to a
    EXPECT_EQ(seg.labels(y, 61), seg.labels(y, 119)) << y;
  }
  // With the default smoothing too: still two regions.
  EXPECT_EQ(SegmentImage(img, SegmentOptions{}).regions.size(), 2u);
}

// The merge limit saturates: a scale beyond any integer (every edge may join) is one region, not
// an overflow.
TEST(Segment, AScaleBeyondAnyWeightMakesOneRegion) {
  const auto f = Room(synth::TextureMode::kMixed);
  SegmentOptions o;
  o.graph_k = 1e15;
  EXPECT_EQ(SegmentImage(f.left, o).regions.size(), 1u);
}

// The default room without texture, layout 1, at full size: the graph segmentation joins the
// near box's outermost column (x = 301, row 230) to the floor's region, through the mixed pixels
// of its bottom-left corner. A boundary refinement pass gives it back to the box (and leaves the
// mixed column x = 300 where it was). Over the whole image it leaves fewer pixels on a surface
// other than their region's.
TEST(Segment, ABoundaryColumnJoinedAcrossAnEdgeGoesBackToItsSurface) {
  synth::SynthOptions so;
  so.texture = synth::TextureMode::kNone;
  const auto f = synth::RenderFrame(synth::MakeScene(so), 0);
  SegmentOptions o;
  const Segmentation before = SegmentImage(f.left, o);
  o.boundary_refine_passes = 1;
  const Segmentation after = SegmentImage(f.left, o);
  EXPECT_NE(before.labels(230, 301), before.labels(230, 305));
  EXPECT_EQ(after.labels(230, 301), after.labels(230, 305));
  EXPECT_NE(after.labels(230, 300), after.labels(230, 305));
  const cv::Mat1i& gt = f.scene.plane_labels;
  EXPECT_GT(Purity(after, gt, 1), Purity(before, gt, 1));
  // Deterministic.
  EXPECT_EQ(cv::countNonZero(SegmentImage(f.left, o).labels != after.labels), 0);
}

TEST(Segment, RefusesBadImagesAndOptions) {
  EXPECT_THROW(SegmentImage(cv::Mat(), SegmentOptions{}), Error);
  EXPECT_THROW(SegmentImage(cv::Mat1f(10, 10), SegmentOptions{}), Error);
  SegmentOptions o;
  o.graph_k = -1;
  EXPECT_THROW(o.Check(), Error);
  o = SegmentOptions{};
  o.max_strip_thickness_px = -1;
  EXPECT_THROW(o.Check(), Error);
  o = SegmentOptions{};
  o.boundary_refine_passes = 6;
  EXPECT_THROW(o.Check(), Error);
  o = SegmentOptions{};
  o.boundary_refine_min_difference = -1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes::segment
