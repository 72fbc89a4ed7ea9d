#include "stereoplanes/core/pose.h"

#include <gtest/gtest.h>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/error.h"

namespace stereoplanes {
namespace {

Pose Example() {
  Pose p;
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  p.translation = Eigen::Vector3d(0.5, -1, 2);
  return p;
}

TEST(Pose, InverseAndComposition) {
  const Pose p = Example();
  const Eigen::Vector3d x(0.3, 0.1, -2);
  EXPECT_LT((p.Inverse() * (p * x) - x).norm(), 1e-12);
  EXPECT_TRUE((p * p.Inverse()).IsApprox(Pose::Identity(), 1e-12, 1e-9));
  // c_from_a = c_from_b * b_from_a applied to a point.
  Pose q;
  q.translation = Eigen::Vector3d(1, 1, 1);
  EXPECT_LT(((q * p) * x - q * (p * x)).norm(), 1e-12);
}

TEST(Pose, MatrixRoundTripAndAngle) {
  const Pose p = Example();
  const Pose back = Pose::FromMatrix3x4(p.Matrix3x4());
  EXPECT_TRUE(back.IsApprox(p, 1e-12, 1e-9));
  EXPECT_NEAR(p.RotationAngleDeg(), 0.7 * 180 / 3.14159265358979323846, 1e-9);
  EXPECT_NEAR(p.Matrix4()(3, 3), 1.0, 0);
}

TEST(Calibration, DepthDisparityAndProjection) {
  StereoCalibration c;
  c.fx = c.fy = 500;
  c.cx = 320;
  c.cy = 240;
  c.baseline_m = 0.1;
  c.doffs_px = 2;
  EXPECT_DOUBLE_EQ(c.DepthFromDisparity(48), 1.0);
  EXPECT_DOUBLE_EQ(c.DisparityFromDepth(1.0), 48);
  EXPECT_TRUE(std::isinf(c.DepthFromDisparity(-2)));
  const Eigen::Vector3d p = c.BackProject(400, 100, 2.0);
  const Eigen::Vector2d px = c.Project(p);
  EXPECT_NEAR(px.x(), 400, 1e-12);
  EXPECT_NEAR(px.y(), 100, 1e-12);
  EXPECT_NO_THROW(c.Check());
}

TEST(Calibration, CheckNamesTheBadField) {
  StereoCalibration c;
  c.fx = 0;
  c.fy = 500;
  c.baseline_m = 0.1;
  try {
    c.Check("calib.txt");
    FAIL() << "zero focal length accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("calib.txt: focal length fx"), std::string::npos);
  }
  c.fx = 500;
  c.baseline_m = -0.1;
  EXPECT_THROW(c.Check(), Error);
  c.baseline_m = 0.1;
  c.cx = std::nan("");
  EXPECT_THROW(c.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes
