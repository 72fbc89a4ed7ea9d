#include "stereoplanes/eval/trajectory_eval.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "stereoplanes/core/error.h"

namespace stereoplanes::eval {

void TrajectoryEvalOptions::Check() const {
  CheckOption(rpe_delta >= 1, "TrajectoryEvalOptions.rpe_delta", rpe_delta, "must be >= 1");
  CheckOption(max_time_diff_s >= 0, "TrajectoryEvalOptions.max_time_diff_s", max_time_diff_s,
              "must be >= 0");
}

TrajectoryReport EvaluateTrajectory(const std::vector<double>& gt_t, const std::vector<Pose>& gt,
                                    const std::vector<double>& est_t, const std::vector<Pose>& est,
                                    const TrajectoryEvalOptions& o) {
  o.Check();
  if (gt_t.size() != gt.size() || est_t.size() != est.size()) {
    ThrowBadInput("trajectory: timestamps and poses differ in number");
  }
  // Associate each estimate with the nearest GT timestamp.
  std::vector<Pose> a, b;  // a = GT, b = estimate
  std::vector<std::size_t> order(gt.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](auto u, auto v) { return gt_t[u] < gt_t[v]; });
  std::vector<double> sorted_t;
  for (auto i : order) sorted_t.push_back(gt_t[i]);
  for (std::size_t k = 0; k < est.size(); ++k) {
    const auto it = std::lower_bound(sorted_t.begin(), sorted_t.end(), est_t[k]);
    long best = -1;
    double best_dt = o.max_time_diff_s;
    for (auto jt : {it, it == sorted_t.begin() ? it : it - 1}) {
      if (jt == sorted_t.end()) continue;
      const double dt = std::abs(*jt - est_t[k]);
      if (dt <= best_dt) {
        best_dt = dt;
        best = jt - sorted_t.begin();
      }
    }
    if (best >= 0) {
      a.push_back(gt[order[best]]);
      b.push_back(est[k]);
    }
  }
  if (a.size() < 2) {
    ThrowBadInput("trajectory: only " + std::to_string(a.size()) +
                  " poses associate by timestamp; at least 2 needed");
  }
  TrajectoryReport r;
  r.matched = static_cast<int>(a.size());
  // Optional rigid alignment gt_from_est of the positions.
  Pose gt_from_est;
  if (o.align) {
    Eigen::Matrix3Xd src(3, b.size()), dst(3, a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      src.col(static_cast<Eigen::Index>(i)) = b[i].translation;
      dst.col(static_cast<Eigen::Index>(i)) = a[i].translation;
    }
    const Eigen::Matrix4d t = Eigen::umeyama(src, dst, false);
    gt_from_est = Pose::FromRotationTranslation(t.topLeftCorner<3, 3>(), t.topRightCorner<3, 1>());
  }
  double sum_sq = 0, sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = (a[i].translation - gt_from_est * b[i].translation).norm();
    sum_sq += e * e;
    sum += e;
    r.ate_max_m = std::max(r.ate_max_m, e);
    if (i > 0) r.path_length_m += (a[i].translation - a[i - 1].translation).norm();
  }
  const double n = static_cast<double>(a.size());
  r.ate_rmse_m = std::sqrt(sum_sq / n);
  r.ate_mean_m = sum / n;
  const double final_err = (a.back().translation - gt_from_est * b.back().translation).norm();
  r.final_drift_percent = r.path_length_m > 0 ? 100.0 * final_err / r.path_length_m : 0.0;
  double t_sq = 0, t_sum = 0, r_sq = 0, r_sum = 0;
  int count = 0;
  for (std::size_t i = 0; i + o.rpe_delta < a.size(); ++i) {
    const Pose dg = a[i].Inverse() * a[i + o.rpe_delta];
    const Pose de = b[i].Inverse() * b[i + o.rpe_delta];
    const Pose err = dg.Inverse() * de;
    const double et = err.translation.norm(), er = err.RotationAngleDeg();
    t_sq += et * et;
    t_sum += et;
    r_sq += er * er;
    r_sum += er;
    ++count;
  }
  if (count > 0) {
    r.rpe_translation_rmse_m = std::sqrt(t_sq / count);
    r.rpe_translation_mean_m = t_sum / count;
    r.rpe_rotation_rmse_deg = std::sqrt(r_sq / count);
    r.rpe_rotation_mean_deg = r_sum / count;
  }
  return r;
}

}  // namespace stereoplanes::eval
