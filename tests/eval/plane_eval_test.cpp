#include "stereoplanes/eval/plane_eval.h"

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/synth/synth.h"
#include "test_util.h"

namespace stereoplanes::eval {
namespace {

PlanarScene Gt() { return stereoplanes::testing::TinyRoomFrame().scene; }

TEST(PlaneEval, GroundTruthAgainstItselfIsPerfect) {
  const PlanarScene gt = Gt();
  const PlaneEvalReport r = EvaluatePlanes(gt, gt, PlaneEvalOptions{});
  EXPECT_GT(r.summarised, 3);
  EXPECT_EQ(r.found, r.summarised);
  EXPECT_EQ(r.max_normal_error_deg, 0.0);
  EXPECT_EQ(r.max_depth_error_relative, 0.0);
  EXPECT_EQ(r.mean_iou, 1.0);
}

// Every estimated plane is the GT plane turned by 2 degrees about an axis through its patch
// centroid: the normal errors are 2 degrees and the depth at the centroid is unchanged; then
// every plane moved 3 cm along its normal: offset errors of 3 cm.
TEST(PlaneEval, PerturbedPlanesScoreAsThePerturbation) {
  const PlanarScene gt = Gt();
  PlanarScene est = gt;
  for (ScenePlane& p : est.planes) {
    const Eigen::Vector3d n = p.plane_in_cam.normal;
    const Eigen::Vector3d axis = n.unitOrthogonal();
    const Eigen::Vector3d n2 = Eigen::AngleAxisd(2.0 * M_PI / 180.0, axis) * n;
    p.plane_in_cam = *Plane::FromNormalOffset(n2, -n2.dot(p.centroid_in_cam));
  }
  PlaneEvalReport r = EvaluatePlanes(gt, est, PlaneEvalOptions{});
  EXPECT_EQ(r.found, r.summarised);
  for (const PlaneMatch& m : r.matches) {
    EXPECT_NEAR(m.normal_error_deg, 2.0, 1e-9) << m.gt_name;
    EXPECT_LT(m.depth_error_relative, 1e-9) << m.gt_name;
  }
  est = gt;
  for (ScenePlane& p : est.planes) p.plane_in_cam.offset_m += 0.03;
  r = EvaluatePlanes(gt, est, PlaneEvalOptions{});
  for (const PlaneMatch& m : r.matches) EXPECT_NEAR(m.offset_error_m, 0.03, 1e-12) << m.gt_name;
}

TEST(PlaneEval, MissingPlanesAreNotFound) {
  const PlanarScene gt = Gt();
  PlanarScene est = gt;
  est.plane_labels.setTo(-1);
  const PlaneEvalReport r = EvaluatePlanes(gt, est, PlaneEvalOptions{});
  EXPECT_EQ(r.found, 0);
  EXPECT_EQ(r.mean_iou, 0.0);
  est.plane_labels = cv::Mat1i(5, 5, 0);
  EXPECT_THROW(EvaluatePlanes(gt, est, PlaneEvalOptions{}), Error);
}

}  // namespace
}  // namespace stereoplanes::eval
