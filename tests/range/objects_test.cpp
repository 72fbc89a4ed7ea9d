// Object segmentation (seed 002, steps 1-5) and pairing on drawn scenes with known answers.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/range/correspond.h"
#include "stereoplanes/range/objects.h"

namespace {

using namespace stereoplanes;
using namespace stereoplanes::range;

cv::Mat3b Background() { return cv::Mat3b(240, 320, cv::Vec3b(170, 180, 190)); }

void Box(cv::Mat3b& img, cv::Rect r, cv::Vec3b c) { img(r).setTo(c); }

// The centre of a filled rectangle in pixel-centre coordinates.
Eigen::Vector2d Centre(cv::Rect r) {
  return {r.x + 0.5 * (r.width - 1), r.y + 0.5 * (r.height - 1)};
}

const ImageObject* Near(const ObjectSegmentation& s, Eigen::Vector2d c) {
  for (const ImageObject& o : s.objects) {
    if ((o.centroid - c).norm() < 3) return &o;
  }
  return nullptr;
}

TEST(Objects, FindsSeparateObjectsWithTheirCentroidsAndAreas) {
  cv::Mat3b img = Background();
  const cv::Rect a(40, 60, 60, 80), b(100, 70, 50, 60), c(220, 100, 40, 40);
  Box(img, a, {40, 40, 200});  // red and blue touching, about equally bright
  Box(img, b, {200, 80, 40});
  Box(img, c, {60, 180, 60});
  const ObjectSegmentation s = SegmentObjects(img, {});
  ASSERT_EQ(s.objects.size(), 3u);
  for (cv::Rect r : {a, b, c}) {
    const ImageObject* o = Near(s, Centre(r));
    ASSERT_NE(o, nullptr) << r;
    EXPECT_NEAR(o->centroid.x(), Centre(r).x(), 0.75);
    EXPECT_NEAR(o->centroid.y(), Centre(r).y(), 0.75);
    EXPECT_NEAR(static_cast<double>(o->area_px), r.area(), 0.08 * r.area());
    EXPECT_EQ(o->border, 0u);
    EXPECT_GT(o->centroid_x_spread, 0);
  }
  // Labels are dense and agree with the objects.
  for (const ImageObject& o : s.objects) {
    EXPECT_EQ(cv::countNonZero(s.labels == o.label), o.area_px);
  }
}

TEST(Objects, GreyEdgesMissEqualBrightnessColourEdges) {
  cv::Mat3b img = Background();
  Box(img, {40, 60, 60, 80}, {40, 40, 200});
  Box(img, {100, 60, 50, 80}, {200, 80, 40});
  ObjectSegmentOptions o;
  o.colour_edges = false;  // the paper's grey-only edges fuse the two boxes
  EXPECT_EQ(SegmentObjects(img, o).objects.size(), 1u);
  EXPECT_EQ(SegmentObjects(img, {}).objects.size(), 2u);
}

TEST(Objects, KeepsObjectsCutByTheBorderAndFlagsThem) {
  cv::Mat3b img = Background();
  Box(img, {0, 80, 50, 60}, {60, 180, 60});
  const ObjectSegmentation s = SegmentObjects(img, {});
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.objects[0].border, static_cast<unsigned>(kBorderLeft));
  ObjectSegmentOptions o;
  o.keep_border_objects = false;
  EXPECT_TRUE(SegmentObjects(img, o).objects.empty());
}

TEST(Objects, ALabelInsideAnObjectIsPartOfIt) {
  cv::Mat3b img = Background();
  Box(img, {80, 60, 100, 100}, {40, 120, 200});
  Box(img, {110, 90, 30, 20}, {250, 250, 250});  // a white label on the box
  const ObjectSegmentation s = SegmentObjects(img, {});
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_NEAR(static_cast<double>(s.objects[0].area_px), 100 * 100, 800);
}

TEST(Objects, DropsSmallBlobsAndHandlesGreyAndBlankImages) {
  cv::Mat3b img = Background();
  Box(img, {50, 50, 6, 6}, {0, 0, 0});
  EXPECT_TRUE(SegmentObjects(img, {}).objects.empty());
  cv::Mat1b grey(120, 160, uchar{200});
  grey(cv::Rect(40, 30, 40, 40)).setTo(40);
  ASSERT_EQ(SegmentObjects(grey, {}).objects.size(), 1u);
  EXPECT_TRUE(SegmentObjects(cv::Mat1b(50, 50, uchar{0}), {}).objects.empty());
}

TEST(Objects, BadInputAndOptions) {
  EXPECT_THROW(
      try { SegmentObjects(cv::Mat(), {}); } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
        throw;
      },
      Error);
  EXPECT_THROW(SegmentObjects(cv::Mat1w(10, 10), {}), Error);
  ObjectSegmentOptions o;
  o.canny_high = 10;  // below canny_low
  try {
    o.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("canny_high"), std::string::npos);
  }
}

// A rectified pair drawn by shifting each object by its disparity.
struct DrawnPair {
  cv::Mat3b left = Background(), right = Background();
  void Add(cv::Rect r, int disparity, cv::Vec3b c) {
    Box(left, r, c);
    Box(right, r - cv::Point(disparity, 0), c);
  }
};

TEST(Correspond, PairsEachObjectWithItsShiftedSelf) {
  DrawnPair p;
  p.Add({150, 40, 50, 40}, 30, {40, 40, 200});
  p.Add({200, 120, 40, 60}, 60, {200, 80, 40});
  p.Add({120, 195, 60, 30}, 12, {60, 180, 60});
  const ObjectSegmentation l = SegmentObjects(p.left, {}), r = SegmentObjects(p.right, {});
  ASSERT_EQ(l.objects.size(), 3u);
  ASSERT_EQ(r.objects.size(), 3u);
  const ObjectCorrespondence c = MatchObjects(l, r, {});
  ASSERT_EQ(c.pairs.size(), 3u);
  EXPECT_TRUE(c.unmatched_left.empty());
  for (const ObjectPair& pair : c.pairs) {
    const double d = l.objects[pair.left].centroid.x() - r.objects[pair.right].centroid.x();
    const double y = l.objects[pair.left].centroid.y();
    const int expected = y < 100 ? 30 : y < 190 ? 60 : 12;
    EXPECT_NEAR(d, expected, 0.5);
    EXPECT_GT(pair.score, 0.5);
  }
}

TEST(Correspond, ReportsAnObjectSeenInOneViewOnly) {
  DrawnPair p;
  p.Add({150, 40, 50, 40}, 30, {40, 40, 200});
  Box(p.left, {200, 140, 40, 40}, {60, 180, 60});  // hidden in the right view
  const ObjectSegmentation l = SegmentObjects(p.left, {}), r = SegmentObjects(p.right, {});
  const ObjectCorrespondence c = MatchObjects(l, r, {});
  ASSERT_EQ(c.pairs.size(), 1u);
  ASSERT_EQ(c.unmatched_left.size(), 1u);
  EXPECT_NEAR(l.objects[c.unmatched_left[0]].centroid.y(), 159.5, 1);
}

TEST(Correspond, RefusesPairsOffTheEpipolarBandOrOutsideTheRange) {
  cv::Mat3b l = Background(), r = Background();
  Box(l, {150, 40, 50, 40}, {40, 40, 200});
  Box(r, {120, 60, 50, 40}, {40, 40, 200});  // 20 rows lower
  const ObjectSegmentation sl = SegmentObjects(l, {}), sr = SegmentObjects(r, {});
  EXPECT_TRUE(MatchObjects(sl, sr, {}).pairs.empty());
  cv::Mat3b r2 = Background();
  Box(r2, {100, 40, 50, 40}, {40, 40, 200});  // disparity 50
  const ObjectSegmentation s2 = SegmentObjects(r2, {});
  CorrespondOptions o;
  o.max_disparity_px = 40;
  EXPECT_TRUE(MatchObjects(sl, s2, o).pairs.empty());
  o.max_disparity_px = 64;
  EXPECT_EQ(MatchObjects(sl, s2, o).pairs.size(), 1u);
}

}  // namespace
