// Trajectory errors against ground truth (Sturm et al. 2012, the TUM RGB-D benchmark's ATE and
// RPE): absolute trajectory error after an optional rigid alignment, and relative pose error over
// a fixed frame step.
#pragma once

#include <vector>

#include "stereoplanes/core/pose.h"

namespace stereoplanes::eval {

struct TrajectoryEvalOptions {
  bool align = false;             ///< align the estimate to the GT (Umeyama, rigid) before the ATE
  int rpe_delta = 1;              ///< frame step of the relative pose error, >= 1
  double max_time_diff_s = 0.02;  ///< association tolerance of timestamps, >= 0
  void Check() const;
};

struct TrajectoryReport {
  int matched = 0;  ///< associated pose pairs
  double ate_rmse_m = 0, ate_mean_m = 0, ate_max_m = 0;
  double rpe_translation_rmse_m = 0, rpe_translation_mean_m = 0;
  double rpe_rotation_rmse_deg = 0, rpe_rotation_mean_deg = 0;
  double path_length_m = 0;        ///< of the associated GT poses
  double final_drift_percent = 0;  ///< final position error / path length * 100
};

/// Associates poses by timestamp (nearest within max_time_diff_s). Throws Error(kBadInput) when
/// fewer than 2 poses associate.
TrajectoryReport EvaluateTrajectory(const std::vector<double>& gt_times,
                                    const std::vector<Pose>& gt_world_from_cam,
                                    const std::vector<double>& est_times,
                                    const std::vector<Pose>& est_world_from_cam,
                                    const TrajectoryEvalOptions& options);

}  // namespace stereoplanes::eval
