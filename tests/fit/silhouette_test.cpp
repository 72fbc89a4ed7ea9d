#include "stereoplanes/fit/silhouette.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::fit {
namespace {

// A box front (region 0, the rectangle [300, 380] x [200, 300]) in front of a flat background
// (region 1, disparity 35), on the bench's 640x480 rig.
constexpr int kX0 = 300, kX1 = 380, kY0 = 200, kY1 = 300;
const DisparityPlane kFront{0.05, -0.1, 60};  // 55 at the top left, 49 at the bottom right
const DisparityPlane kBackground{0, 0, 35};

struct Scene {
  cv::Mat1i labels;
  cv::Mat3b left, right;
  std::vector<DisparityPoint> points;  // the front's matches
  std::size_t right_edge_begin = 0;    // points from here on lie along its right edge
};

// The pair: a random texture per row in the right image, and the left image sampling it where
// each pixel's surface puts it: the front's pixels under `front`, the others under the background.
void Render(const DisparityPlane& front, Scene& s) {
  const StereoCalibration c = testing::VgaCalibration();
  s.labels = cv::Mat1i(c.height, c.width, 1);
  s.labels(cv::Rect(kX0, kY0, kX1 - kX0 + 1, kY1 - kY0 + 1)).setTo(0);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> grey(20, 235);
  cv::Mat1b texture(c.height, c.width);
  for (auto& v : texture) v = static_cast<uchar>(grey(rng));
  s.right = cv::Mat3b(c.height, c.width);
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) s.right(y, x) = cv::Vec3b::all(texture(y, x));
  }
  s.left = cv::Mat3b(c.height, c.width);
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      const double u = x - (s.labels(y, x) == 0 ? front : kBackground).At(x, y);
      const int u0 = std::clamp(static_cast<int>(std::floor(u)), 0, c.width - 2);
      const double t = std::clamp(u - u0, 0.0, 1.0);
      const double v = (1 - t) * texture(y, u0) + t * texture(y, u0 + 1);
      s.left(y, x) = cv::Vec3b::all(static_cast<uchar>(std::lround(v)));
    }
  }
}

// The scene rendered with the front's plane, and points along the front's four edges at its
// disparity, but for those along its right edge: `right_edge_offset(y)` behind it, as when the
// right image shows a side face's far edge there.
template <typename Offset>
Scene MakeScene(const Offset& right_edge_offset) {
  Scene s;
  Render(kFront, s);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> noise(-0.1, 0.1);
  auto add = [&](int x, int y, double d, double w) {
    s.points.push_back({static_cast<double>(x), static_cast<double>(y), d + noise(rng), w});
  };
  for (int y = kY0; y <= kY1; y += 3) add(kX0, y, kFront.At(kX0, y), 5);      // left edge
  for (int x = kX0 + 4; x < kX1; x += 4) add(x, kY0, kFront.At(x, kY0), 5);   // top edge
  for (int x = kX0 + 4; x < kX1; x += 4) add(x, kY1, kFront.At(x, kY1), 50);  // bottom edge
  s.right_edge_begin = s.points.size();
  for (int y = kY0 + 3; y < kY1; y += 3) {
    add(kX1, y, kFront.At(kX1, y) - right_edge_offset(y), 50);
  }
  return s;
}

SilhouetteRefit Refit(const Scene& s, const DisparityPlane& plane,
                      const DisparityPlane& background = kBackground,
                      const SilhouetteOptions& o = {}) {
  const std::vector<std::optional<DisparityPlane>> planes{plane, background};
  return RefitWithoutPointsPastRightSilhouette(s.points, s.points.size(), 0, plane, s.labels,
                                               cv::Rect(kX0, kY0, kX1 - kX0 + 1, kY1 - kY0 + 1),
                                               planes, s.left, s.right, testing::VgaCalibration(),
                                               FitOptions{}, 1, o);
}

// Off by 2 px at the top of the right edge to 6 px at its bottom: the side face widens downwards.
double SideFace(int y) { return 2 + 0.04 * (y - kY0); }

TEST(Silhouette, TheFrontsPlaneReplacesTheOneThroughTheSideFacesEdge) {
  const Scene s = MakeScene(SideFace);
  const PlaneFit all = FitDisparityPlane(s.points, FitOptions{}, 1);
  ASSERT_TRUE(all.success);
  ASSERT_GT(std::abs(all.plane.At(kX1, kY1) - kFront.At(kX1, kY1)), 2.0)
      << "the test needs the fit through the right edge";
  const SilhouetteRefit r = Refit(s, all.plane);
  ASSERT_TRUE(r.applied);
  for (const cv::Point p :
       {cv::Point(kX0, kY0), cv::Point(kX1, kY0), cv::Point(kX0, kY1), cv::Point(kX1, kY1)}) {
    EXPECT_NEAR(r.plane.At(p.x, p.y), kFront.At(p.x, p.y), 0.1) << p;
  }
  ASSERT_EQ(r.keep.size(), s.points.size());
  for (std::size_t k = 0; k < s.points.size(); ++k) {
    EXPECT_EQ(r.keep[k], k < s.right_edge_begin) << k;
  }
}

TEST(Silhouette, ARightEdgeOnTheFrontsPlaneIsKept) {
  const Scene s = MakeScene([](int) { return 0.0; });
  const PlaneFit all = FitDisparityPlane(s.points, FitOptions{}, 1);
  ASSERT_TRUE(all.success);
  const SilhouetteRefit r = Refit(s, all.plane);
  EXPECT_FALSE(r.applied);
  for (bool k : r.keep) EXPECT_TRUE(k);
}

// A neighbour no farther than the front cannot stand behind a side face: the edge is the
// neighbour's business (KeepPointsNotOwnedByOccluders), not this rule's.
TEST(Silhouette, NothingIsPastASilhouetteWithoutABackgroundBehindIt) {
  const Scene s = MakeScene(SideFace);
  const PlaneFit all = FitDisparityPlane(s.points, FitOptions{}, 1);
  ASSERT_TRUE(all.success);
  EXPECT_FALSE(Refit(s, all.plane, DisparityPlane{0.05, -0.1, 60.5}).applied);
}

// The other points must pin the plane: the left edge and the first few points of the top edge
// leave it free to turn about the left edge, within the noise.
TEST(Silhouette, OtherPointsThatPinThePlanePoorlyDoNotReplaceIt) {
  Scene s = MakeScene(SideFace);
  std::vector<DisparityPoint> kept, others;
  for (std::size_t k = 0; k < s.points.size(); ++k) {
    const DisparityPoint& q = s.points[k];
    const bool pinned = q.x_px == kX0 || (q.y_px == kY0 && q.x_px <= kX0 + 12);
    if (pinned || k >= s.right_edge_begin) kept.push_back(q);
    if (pinned) others.push_back(q);
  }
  s.points = kept;
  const PlaneFit alone = FitDisparityPlane(others, FitOptions{}, 1);
  ASSERT_TRUE(alone.success);
  ASSERT_GT(NormalSigmaDeg(others, alone.plane, testing::VgaCalibration()), 1.0)
      << "the test needs a poorly pinned plane";
  const PlaneFit all = FitDisparityPlane(s.points, FitOptions{}, 1);
  ASSERT_TRUE(all.success);
  EXPECT_FALSE(Refit(s, all.plane).applied);
  SilhouetteOptions any_spread;  // (the points' spread is the first guard, the normal's the next)
  any_spread.min_others_spread_px = 0;
  EXPECT_FALSE(Refit(s, all.plane, kBackground, any_spread).applied);
  SilhouetteOptions loose = any_spread;
  loose.max_normal_sigma_deg = 90;
  EXPECT_TRUE(Refit(s, all.plane, kBackground, loose).applied) << "the test needs the bound";
}

// When the region's plane already explains the other points, it stays, though the others' own
// plane explains the pixels better: the two readings agree away from the silhouette.
TEST(Silhouette, APlaneThatExplainsTheOtherPointsStays) {
  const Scene s = MakeScene(SideFace);
  const DisparityPlane near_front{kFront.a, kFront.b, kFront.c + 0.3};
  EXPECT_FALSE(Refit(s, near_front).applied);
  SilhouetteOptions any_gain;
  any_gain.min_gain_share = 0;
  EXPECT_TRUE(Refit(s, near_front, kBackground, any_gain).applied) << "the test needs the gain";
}

// A wall (the region, at disparity 40) whose points include the edges of something standing in
// front of it: two lines of confident points on a nearer plane inside the region. The pixels are
// rendered under that nearer plane, so they cannot refuse it; the wall's own edges, behind it,
// can: a region's matches lie on its plane or in front of it, never behind.
TEST(Silhouette, APlaneThatLeavesTheRegionsOwnEdgesBehindItIsRefused) {
  const DisparityPlane wall{0, 0, 40};
  const DisparityPlane in_front{-0.02, 0.05, 44};  // 2-9 px nearer over the region
  Scene s;
  Render(in_front, s);
  auto add = [&](int x, int y, const DisparityPlane& p, double w) {
    s.points.push_back({static_cast<double>(x), static_cast<double>(y), p.At(x, y), w});
  };
  for (int y = kY0; y <= kY1; y += 3) add(kX0, y, wall, 5);                 // the wall's left edge
  for (int x = kX0 + 4; x < kX1; x += 4) add(x, kY0, wall, 5);              // and its top edge
  for (int y = kY0 + 10; y <= kY1 - 10; y += 3) add(340, y, in_front, 50);  // the occluder's
  for (int x = kX0 + 10; x <= kX1 - 10; x += 3) add(x, 280, in_front, 50);  // edges
  s.right_edge_begin = s.points.size();
  for (int y = kY0 + 3; y < kY1; y += 3) add(kX1, y, wall, 5);  // the wall's right edge
  const SilhouetteRefit r = Refit(s, wall);
  EXPECT_FALSE(r.applied);
  SilhouetteOptions any_order;
  any_order.max_behind_share = 1;
  const SilhouetteRefit taken = Refit(s, wall, kBackground, any_order);
  ASSERT_TRUE(taken.applied) << "the test needs the occluder's plane to pass the other guards";
  EXPECT_NEAR(taken.plane.At(kX1, kY1), in_front.At(kX1, kY1), 0.1);
}

// The pixels have the last word: rendered under the plane through the side face's edge, the pair
// backs the region's plane, and the others' plane, though it passes every geometric test (as in
// the first test), is not taken.
TEST(Silhouette, APlaneThePixelsRefuseIsNotTaken) {
  Scene s = MakeScene(SideFace);
  const PlaneFit all = FitDisparityPlane(s.points, FitOptions{}, 1);
  ASSERT_TRUE(all.success);
  ASSERT_TRUE(Refit(s, all.plane).applied) << "the test needs the geometry to pass";
  Render(all.plane, s);
  EXPECT_FALSE(Refit(s, all.plane).applied);
}

TEST(Silhouette, DisabledKeepsEverything) {
  const Scene s = MakeScene(SideFace);
  const PlaneFit all = FitDisparityPlane(s.points, FitOptions{}, 1);
  SilhouetteOptions o;
  o.enabled = false;
  const SilhouetteRefit r = Refit(s, all.plane, kBackground, o);
  EXPECT_FALSE(r.applied);
  EXPECT_EQ(r.plane.c, all.plane.c);
}

TEST(Silhouette, OptionsAreChecked) {
  SilhouetteOptions o;
  EXPECT_NO_THROW(o.Check());
  o.radius_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.behind_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_normal_sigma_deg = std::nan("");
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_gain_share = 1.5;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_others = 3;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_behind_share = -0.1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes::fit
