#include "stereoplanes/fit/fit.h"

#include <random>

#include <gtest/gtest.h>

namespace stereoplanes::fit {
namespace {

std::vector<DisparityPoint> PlaneWithOutliers(double outlier_share, std::uint32_t seed) {
  const DisparityPlane truth{0.05, -0.12, 40.0};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, 640), uy(0, 480), ud(0, 100), noise(-0.2, 0.2);
  std::vector<DisparityPoint> pts;
  for (int i = 0; i < 200; ++i) {
    const double x = ux(rng), y = uy(rng);
    const bool outlier = i < outlier_share * 200;
    pts.push_back({x, y, outlier ? ud(rng) : truth.At(x, y) + noise(rng), 1.0});
  }
  return pts;
}

TEST(Fit, RansacIgnoresFortyPercentOutliers) {
  const auto pts = PlaneWithOutliers(0.4, 3);
  const PlaneFit f = FitDisparityPlane(pts, FitOptions{});
  ASSERT_TRUE(f.success);
  EXPECT_NEAR(f.plane.a, 0.05, 0.002);
  EXPECT_NEAR(f.plane.b, -0.12, 0.002);
  EXPECT_NEAR(f.plane.At(320, 240), 0.05 * 320 - 0.12 * 240 + 40, 0.05);
  int true_inliers = 0;
  for (int i = 80; i < 200; ++i) true_inliers += f.is_inlier[i];
  EXPECT_GE(true_inliers, 118);
  EXPECT_LT(f.rms_px, 0.15);
}

TEST(Fit, TicketsFavourConfidentMatchesAndAreCapped) {
  EXPECT_NEAR(Tickets(0.5, 50), std::exp(2.0), 1e-12);
  EXPECT_EQ(Tickets(0.01, 50), 50);
  EXPECT_GT(Tickets(0.3, 50), Tickets(0.9, 50));
  // Heavily weighted points win over a larger unweighted crowd.
  auto pts = PlaneWithOutliers(0.0, 4);
  for (int i = 0; i < 100; ++i) pts[i].weight = 20;                             // plane A, weighted
  for (int i = 100; i < 200; ++i) pts[i].disparity_px += 5, pts[i].weight = 1;  // plane B
  pts.resize(200);
  const PlaneFit f = FitDisparityPlane(pts, FitOptions{});
  ASSERT_TRUE(f.success);
  EXPECT_NEAR(f.plane.c, 40.0, 0.1);
}

TEST(Fit, SameSeedSamePlaneAndTooFewPointsFail) {
  const auto pts = PlaneWithOutliers(0.3, 9);
  const PlaneFit a = FitDisparityPlane(pts, FitOptions{}, 7),
                 b = FitDisparityPlane(pts, FitOptions{}, 7);
  EXPECT_EQ(a.plane.a, b.plane.a);
  EXPECT_EQ(a.plane.c, b.plane.c);
  const std::vector<DisparityPoint> two = {{0, 0, 1, 1}, {1, 1, 2, 1}};
  EXPECT_FALSE(FitDisparityPlane(two, FitOptions{}).success);
}

}  // namespace
}  // namespace stereoplanes::fit
