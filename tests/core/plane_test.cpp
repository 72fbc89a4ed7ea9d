#include "stereoplanes/core/plane.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

namespace stereoplanes {
namespace {

StereoCalibration Calib() {
  StereoCalibration c;
  c.fx = 520;
  c.fy = 515;
  c.cx = 318.5;
  c.cy = 241.25;
  c.baseline_m = 0.12;
  c.doffs_px = 3.5;
  return c;
}

Plane RandomPlane(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), d(0.3, 8);
  Eigen::Vector3d n(u(rng), u(rng), u(rng));
  return *Plane::FromNormalOffset(n, d(rng));
}

TEST(Plane, FromNormalOffsetNormalisesAndOrientsTowardsCamera) {
  const auto p = Plane::FromNormalOffset(Eigen::Vector3d(0, 0, 2), -4);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->normal.z(), -1, 1e-15);
  EXPECT_NEAR(p->offset_m, 2, 1e-15);
  EXPECT_FALSE(Plane::FromNormalOffset(Eigen::Vector3d::Zero(), 1));
}

TEST(Plane, FromPointsContainsThemAndRejectsCollinear) {
  const Eigen::Vector3d a(0, 1, 3), b(1, 1, 4), c(-1, 2, 3);
  const auto p = Plane::FromPoints(a, b, c);
  ASSERT_TRUE(p);
  for (const auto& q : {a, b, c}) EXPECT_NEAR(p->SignedDistance(q), 0, 1e-12);
  EXPECT_GE(p->offset_m, 0);
  EXPECT_FALSE(Plane::FromPoints(a, b, a + 2 * (b - a)));
}

// Property: the disparity-space form predicts the disparity of every point of the plane exactly,
// and converting back gives the same plane.
TEST(Plane, DisparityPlaneRoundTripIsExact) {
  std::mt19937 rng(7);
  const StereoCalibration c = Calib();
  for (int k = 0; k < 200; ++k) {
    const Plane p = RandomPlane(rng);
    const auto dp = ToDisparityPlane(p, c);
    ASSERT_TRUE(dp);
    for (double x : {0.0, 100.0, 639.0}) {
      for (double y : {0.0, 250.0, 479.0}) {
        const auto z = p.DepthAtPixel(c, x, y);
        if (!z) continue;
        EXPECT_NEAR(dp->At(x, y), c.DisparityFromDepth(*z), 1e-9 * (1 + std::abs(dp->At(x, y))));
      }
    }
    const auto back = PlaneFromDisparityPlane(*dp, c);
    ASSERT_TRUE(back);
    EXPECT_LT((back->normal - p.normal).norm(), 1e-12);
    EXPECT_NEAR(back->offset_m, p.offset_m, 1e-12 * p.offset_m);
  }
}

TEST(Plane, FrontoParallelDisparityPlaneIsConstant) {
  StereoCalibration c = Calib();
  c.doffs_px = 0;
  const Plane p = *Plane::FromNormalOffset(Eigen::Vector3d(0, 0, -1), 2.0);
  const auto dp = ToDisparityPlane(p, c);
  ASSERT_TRUE(dp);
  EXPECT_NEAR(dp->a, 0, 1e-15);
  EXPECT_NEAR(dp->b, 0, 1e-15);
  EXPECT_NEAR(dp->c, c.fx * c.baseline_m / 2.0, 1e-12);
}

TEST(Plane, DegenerateConversionsAreReported) {
  const StereoCalibration c = Calib();
  Plane through_origin;
  through_origin.normal = Eigen::Vector3d(1, 0, 0);
  through_origin.offset_m = 0;
  EXPECT_FALSE(ToDisparityPlane(through_origin, c));
  EXPECT_FALSE(PlaneFromDisparityPlane(DisparityPlane{0, 0, -c.doffs_px}, c));
}

// Property: a transformed plane contains the transformed points.
TEST(Plane, TransformedContainsTransformedPoints) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 100; ++k) {
    const auto p0 = Eigen::Vector3d(u(rng), u(rng), 3 + u(rng));
    const auto p1 = Eigen::Vector3d(u(rng), u(rng), 3 + u(rng));
    const auto p2 = Eigen::Vector3d(u(rng), u(rng), 3 + u(rng));
    const auto plane = Plane::FromPoints(p0, p1, p2);
    if (!plane) continue;
    Pose b_from_a;
    b_from_a.rotation = Eigen::Quaterniond(
        Eigen::AngleAxisd(u(rng) * 3, Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
    b_from_a.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 5;
    const Plane pb = plane->Transformed(b_from_a);
    EXPECT_GE(pb.offset_m, 0);
    EXPECT_NEAR(pb.normal.norm(), 1, 1e-12);
    for (const auto& q : {p0, p1, p2}) EXPECT_NEAR(pb.SignedDistance(b_from_a * q), 0, 1e-9);
  }
}

TEST(Plane, AngleAndApprox) {
  const Plane a = *Plane::FromNormalOffset(Eigen::Vector3d(0, -1, 0), 1.0);
  const Plane b = *Plane::FromNormalOffset(Eigen::Vector3d(0, -1, -1), 1.0);
  EXPECT_NEAR(a.AngleToDeg(b), 45.0, 1e-12);
  EXPECT_TRUE(a.IsApprox(a, 1e-9, 1e-9));
  EXPECT_FALSE(a.IsApprox(b, 44.0, 1.0));
}

TEST(PlaneMoments, FitsNoiselessPlaneExactlyAndMergesLikeOneSet) {
  const Plane truth = *Plane::FromNormalOffset(Eigen::Vector3d(0.2, -0.9, -0.3), 1.7);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-2, 2);
  PlaneMoments all, first, second;
  for (int i = 0; i < 400; ++i) {
    const double x = u(rng), z = 4 + u(rng);
    // Solve the plane for y.
    const double y =
        -(truth.normal.x() * x + truth.normal.z() * z + truth.offset_m) / truth.normal.y();
    const Eigen::Vector3d p(x, y, z);
    all.Add(p);
    (i % 2 ? first : second).Add(p);
  }
  first.Merge(second);
  for (const PlaneMoments* m : {&all, &first}) {
    const auto fit = m->FitPlane();
    ASSERT_TRUE(fit);
    EXPECT_LT(fit->plane.AngleToDeg(truth), 1e-6);
    EXPECT_NEAR(fit->plane.offset_m, truth.offset_m, 1e-8);
    EXPECT_LT(fit->rms_m, 1e-6);
  }
  EXPECT_EQ(first.count(), 400);
}

// The normal's stated uncertainty matches the scatter of the fitted normals over noisy draws:
// a square patch and a strip 8 times narrower (weaker in one direction), 60 points each with
// 1 cm of noise along the normal; over 300 draws the RMS angle to the truth is within 15 % of the
// mean stated sigma.
TEST(PlaneMoments, NormalSigmaMatchesTheScatterOfNoisyFits) {
  const Plane truth = *Plane::FromNormalOffset(Eigen::Vector3d(0, 0, -1), 3.0);
  for (double width : {1.0, 0.125}) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    std::normal_distribution<double> noise(0, 0.01);
    double sq = 0, stated = 0;
    const int draws = 300;
    for (int t = 0; t < draws; ++t) {
      PlaneMoments m;
      for (int i = 0; i < 60; ++i) m.Add({width * u(rng), u(rng), 3.0 + noise(rng)});
      const auto fit = m.FitPlane();
      ASSERT_TRUE(fit);
      const double a = fit->plane.AngleToDeg(truth) * std::numbers::pi / 180;
      sq += a * a;
      stated += fit->normal_sigma_rad;
    }
    const double rms = std::sqrt(sq / draws);
    EXPECT_NEAR(stated / draws, rms, 0.15 * rms) << "width " << width;
  }
}

TEST(PlaneMoments, RejectsTooFewAndCollinearPoints) {
  PlaneMoments m;
  m.Add({0, 0, 1});
  m.Add({1, 0, 1});
  EXPECT_FALSE(m.FitPlane());
  m.Add({2, 0, 1});
  m.Add({3, 0, 1});
  EXPECT_FALSE(m.FitPlane());
}

}  // namespace
}  // namespace stereoplanes
