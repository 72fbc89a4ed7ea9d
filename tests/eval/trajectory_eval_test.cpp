#include "stereoplanes/eval/trajectory_eval.h"

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"

namespace stereoplanes::eval {
namespace {

struct Traj {
  std::vector<double> t;
  std::vector<Pose> poses;
};

Traj Circle() {
  Traj tr;
  for (int i = 0; i < 20; ++i) {
    Pose p;
    const double a = 0.1 * i;
    p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()));
    p.translation = Eigen::Vector3d(std::sin(a), 0.01 * i, std::cos(a));
    tr.t.push_back(0.05 * i);
    tr.poses.push_back(p);
  }
  return tr;
}

TEST(TrajectoryEval, SelfIsZeroAndAConstantOffsetIsTheAte) {
  const Traj gt = Circle();
  TrajectoryReport r = EvaluateTrajectory(gt.t, gt.poses, gt.t, gt.poses, {});
  EXPECT_EQ(r.matched, 20);
  EXPECT_NEAR(r.ate_rmse_m, 0, 1e-12);
  EXPECT_NEAR(r.rpe_rotation_rmse_deg, 0, 1e-6);
  Traj est = gt;
  for (Pose& p : est.poses) p.translation += Eigen::Vector3d(0.1, 0, 0);
  r = EvaluateTrajectory(gt.t, gt.poses, est.t, est.poses, {});
  EXPECT_NEAR(r.ate_rmse_m, 0.1, 1e-12);
  EXPECT_NEAR(r.ate_max_m, 0.1, 1e-12);
  // A world offset leaves the relative motion untouched...
  EXPECT_LT(r.rpe_translation_rmse_m, 1e-12);
  // ...and the rigid alignment removes it.
  TrajectoryEvalOptions align;
  align.align = true;
  EXPECT_LT(EvaluateTrajectory(gt.t, gt.poses, est.t, est.poses, align).ate_rmse_m, 1e-9);
}

TEST(TrajectoryEval, RelativeErrorOfAPerturbedStep) {
  const Traj gt = Circle();
  Traj est = gt;
  // From frame 10 on, every pose is moved by 5 cm: exactly one relative step is off by 5 cm.
  for (int i = 10; i < 20; ++i) est.poses[i].translation += Eigen::Vector3d(0, 0.05, 0);
  const TrajectoryReport r = EvaluateTrajectory(gt.t, gt.poses, est.t, est.poses, {});
  EXPECT_NEAR(r.rpe_translation_mean_m, 0.05 / 19, 1e-12);
  EXPECT_NEAR(r.rpe_translation_rmse_m, std::sqrt(0.05 * 0.05 / 19), 1e-12);
  EXPECT_NEAR(r.final_drift_percent, 100 * 0.05 / r.path_length_m, 1e-9);
}

TEST(TrajectoryEval, UnassociatedTimestampsAreRefused) {
  const Traj gt = Circle();
  Traj est = gt;
  for (double& t : est.t) t += 100;
  EXPECT_THROW(EvaluateTrajectory(gt.t, gt.poses, est.t, est.poses, {}), Error);
}

}  // namespace
}  // namespace stereoplanes::eval
