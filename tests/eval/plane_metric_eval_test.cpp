#include "stereoplanes/eval/plane_metric_eval.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "stereoplanes/core/error.h"
#include "stereoplanes/synth/synth.h"
#include "test_util.h"

namespace stereoplanes::eval {
namespace {

// The ground-truth planes judged on the ground-truth disparity: the planes fitted to the true
// points are the planes themselves, every pixel's depth is right.
TEST(PlaneMetricEval, GroundTruthPlanesOnTheirOwnDisparityArePerfect) {
  const synth::RenderedFrame f = stereoplanes::testing::TinyRoomFrame();
  const PlaneMetricReport r = EvaluatePlanesMetric(f.scene, f.disparity_left, f.scene.calibration,
                                                   cv::Mat1b(), PlaneMetricEvalOptions{});
  EXPECT_GT(r.summarised, 3);
  EXPECT_EQ(r.within, r.summarised);
  EXPECT_LT(r.max_normal_error_deg, 0.01);
  EXPECT_LT(r.max_depth_error_relative, 1e-4);
  EXPECT_LT(r.mean_rms_to_estimate_mm, 0.1);
  EXPECT_GT(r.within_depth_percent, 99.9);
  EXPECT_GT(r.labelled_percent, 99.9);
  for (const PlaneMetricMatch& m : r.matches) {
    if (!m.summarised) continue;
    EXPECT_GT(m.inlier_fraction, 0.99) << m.est_id;
    EXPECT_LT(m.gt_rms_mm, 0.1) << m.est_id;
  }
}

// Each plane turned by 2 degrees about an axis through its patch centroid scores 2 degrees off,
// its depth at the centroid still right; moved 2 % of its centroid's depth along the viewing ray,
// it scores 2 % off and no pixel within 1 %.
TEST(PlaneMetricEval, PerturbedPlanesScoreAsThePerturbation) {
  const synth::RenderedFrame f = stereoplanes::testing::TinyRoomFrame();
  PlanarScene est = f.scene;
  for (ScenePlane& p : est.planes) {
    const Eigen::Vector3d n = p.plane_in_cam.normal;
    const Eigen::Vector3d n2 = Eigen::AngleAxisd(2.0 * M_PI / 180.0, n.unitOrthogonal()) * n;
    p.plane_in_cam = *Plane::FromNormalOffset(n2, -n2.dot(p.centroid_in_cam));
  }
  PlaneMetricEvalOptions all_pixels;
  all_pixels.border_px = 0;  // the patch as the ground truth's centroid saw it
  PlaneMetricReport r =
      EvaluatePlanesMetric(est, f.disparity_left, f.scene.calibration, cv::Mat1b(), all_pixels);
  ASSERT_GT(r.summarised, 3);
  EXPECT_EQ(r.within, 0);
  for (const PlaneMetricMatch& m : r.matches) {
    if (!m.summarised) continue;
    EXPECT_NEAR(m.normal_error_deg, 2.0, 0.01) << m.est_id;
    EXPECT_LT(m.depth_error_relative, 1e-3) << m.est_id;
  }
  est = f.scene;
  for (ScenePlane& p : est.planes) {
    // Scaling the offset by 1.02 scales every depth on the plane by 1.02.
    p.plane_in_cam.offset_m *= 1.02;
  }
  r = EvaluatePlanesMetric(est, f.disparity_left, f.scene.calibration, cv::Mat1b(),
                           PlaneMetricEvalOptions{});
  ASSERT_GT(r.summarised, 3);
  EXPECT_EQ(r.within, 0);
  EXPECT_LT(r.within_depth_percent, 0.1);
  for (const PlaneMetricMatch& m : r.matches) {
    if (!m.summarised) continue;
    EXPECT_LT(m.normal_error_deg, 0.01) << m.est_id;
    EXPECT_NEAR(m.depth_error_relative, 0.02, 1e-4) << m.est_id;
  }
}

// One label over the floor and a wall: not planar in truth, listed but not summarised; its
// pixels on the wall still count as right in depth where the estimate is the wall.
TEST(PlaneMetricEval, ALabelOverTwoSurfacesIsNotPlanar) {
  const synth::RenderedFrame f = stereoplanes::testing::TinyRoomFrame();
  PlanarScene est = f.scene;
  // The two largest planes.
  std::vector<std::pair<int, int>> by_area;
  for (const ScenePlane& p : est.planes)
    by_area.push_back({cv::countNonZero(est.plane_labels == p.id), p.id});
  std::sort(by_area.rbegin(), by_area.rend());
  ASSERT_GE(by_area.size(), 2u);
  const int keep = by_area[0].second, gone = by_area[1].second;
  est.plane_labels.setTo(keep, est.plane_labels == gone);
  const PlaneMetricReport r = EvaluatePlanesMetric(est, f.disparity_left, f.scene.calibration,
                                                   cv::Mat1b(), PlaneMetricEvalOptions{});
  bool seen = false;
  for (const PlaneMetricMatch& m : r.matches) {
    if (m.est_id != keep) continue;
    seen = true;
    EXPECT_FALSE(m.planar);
    EXPECT_FALSE(m.summarised);
    EXPECT_LT(m.inlier_fraction, 0.8);
    EXPECT_GT(m.inlier_fraction, 0.2);
    EXPECT_NEAR(m.within_depth_fraction, m.inlier_fraction, 0.05);
  }
  EXPECT_TRUE(seen);
  EXPECT_LT(r.within_depth_percent, 99.0);
}

TEST(PlaneMetricEval, TheMaskAndTheBorderSelectThePixels) {
  const synth::RenderedFrame f = stereoplanes::testing::TinyRoomFrame();
  PlaneMetricReport r =
      EvaluatePlanesMetric(f.scene, f.disparity_left, f.scene.calibration,
                           cv::Mat1b(f.disparity_left.size(), 0), PlaneMetricEvalOptions{});
  EXPECT_EQ(r.summarised, 0);
  EXPECT_EQ(r.labelled_percent, 0.0);
  for (const PlaneMetricMatch& m : r.matches) EXPECT_EQ(m.gt_pixels, 0);
  PlaneMetricEvalOptions o;
  o.border_px = 0;
  r = EvaluatePlanesMetric(f.scene, f.disparity_left, f.scene.calibration,
                           cv::Mat1b(f.disparity_left.size(), 255), o);
  long total = 0;
  for (const PlaneMetricMatch& m : r.matches) total += m.gt_pixels;
  EXPECT_EQ(total, cv::countNonZero(f.scene.plane_labels >= 0));
}

TEST(PlaneMetricEval, BadInputIsRefused) {
  const synth::RenderedFrame f = stereoplanes::testing::TinyRoomFrame();
  EXPECT_THROW(EvaluatePlanesMetric(f.scene, cv::Mat1f(5, 5, 1.f), f.scene.calibration, cv::Mat1b(),
                                    PlaneMetricEvalOptions{}),
               Error);
  EXPECT_THROW(EvaluatePlanesMetric(f.scene, f.disparity_left, f.scene.calibration,
                                    cv::Mat1b(5, 5, 255), PlaneMetricEvalOptions{}),
               Error);
  PlaneMetricEvalOptions o;
  o.min_planar_fraction = 0;
  EXPECT_THROW(EvaluatePlanesMetric(f.scene, f.disparity_left, f.scene.calibration, cv::Mat1b(), o),
               Error);
}

}  // namespace
}  // namespace stereoplanes::eval
