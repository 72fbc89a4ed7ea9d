#include "stereoplanes/eval/plane_metric_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/stats.h"
#include "stereoplanes/fit/fit.h"

namespace stereoplanes::eval {
namespace {

// The plane of the true disparities of one estimated plane's pixels: RANSAC on an even subsample
// (deterministic: a fixed stride and the fit's seeded stream), then least squares on every pixel
// within the tolerance, twice.
std::optional<DisparityPlane> FitTruth(const std::vector<fit::DisparityPoint>& pts,
                                       double tolerance_px) {
  constexpr std::size_t kMaxSample = 3000;
  const std::size_t stride = std::max<std::size_t>(1, (pts.size() + kMaxSample - 1) / kMaxSample);
  std::vector<fit::DisparityPoint> sample;
  sample.reserve(pts.size() / stride + 1);
  for (std::size_t i = 0; i < pts.size(); i += stride) sample.push_back(pts[i]);
  fit::FitOptions fo;
  fo.inlier_threshold_px = tolerance_px;
  fo.iterations = 300;
  fo.max_tickets = 1;
  fo.min_inliers = 3;
  fo.min_inlier_weight_fraction = 0;
  fo.behind_penalty = 0;
  const fit::PlaneFit rf = fit::FitDisparityPlane(sample, fo);
  std::optional<DisparityPlane> plane =
      rf.success ? std::optional<DisparityPlane>(rf.plane) : fit::LeastSquaresPlane(pts);
  if (!plane) return std::nullopt;
  std::vector<bool> use(pts.size());
  for (int round = 0; round < 2; ++round) {
    for (std::size_t i = 0; i < pts.size(); ++i) {
      use[i] = std::abs(pts[i].disparity_px - plane->At(pts[i].x_px, pts[i].y_px)) <= tolerance_px;
    }
    const auto ls = fit::LeastSquaresPlane(pts, &use);
    if (!ls) break;
    plane = ls;
  }
  return plane;
}

}  // namespace

void PlaneMetricEvalOptions::Check() const {
  CheckOption(min_area_fraction >= 0 && min_area_fraction <= 1,
              "PlaneMetricEvalOptions.min_area_fraction", min_area_fraction, "must be in [0, 1]");
  CheckOption(inlier_tolerance_px > 0, "PlaneMetricEvalOptions.inlier_tolerance_px",
              inlier_tolerance_px, "must be > 0");
  CheckOption(min_planar_fraction > 0 && min_planar_fraction <= 1,
              "PlaneMetricEvalOptions.min_planar_fraction", min_planar_fraction,
              "must be in (0, 1]");
  CheckOption(border_px >= 0, "PlaneMetricEvalOptions.border_px", border_px, "must be >= 0");
  CheckOption(depth_tolerance_relative > 0, "PlaneMetricEvalOptions.depth_tolerance_relative",
              depth_tolerance_relative, "must be > 0");
  CheckOption(max_normal_error_deg > 0, "PlaneMetricEvalOptions.max_normal_error_deg",
              max_normal_error_deg, "must be > 0");
}

PlaneMetricReport EvaluatePlanesMetric(const PlanarScene& est, const cv::Mat1f& gt,
                                       const StereoCalibration& calib, const cv::Mat1b& mask,
                                       const PlaneMetricEvalOptions& o) {
  o.Check();
  calib.Check();
  if (gt.empty()) ThrowBadInput("metric plane evaluation: the ground-truth disparity is empty");
  if (est.plane_labels.size() != gt.size()) {
    ThrowBadInput("metric plane evaluation: the plane labels are " +
                  std::to_string(est.plane_labels.cols) + "x" +
                  std::to_string(est.plane_labels.rows) + ", the ground-truth disparity " +
                  std::to_string(gt.cols) + "x" + std::to_string(gt.rows));
  }
  if (!mask.empty() && mask.size() != gt.size()) {
    ThrowBadInput("metric plane evaluation: the mask is " + std::to_string(mask.cols) + "x" +
                  std::to_string(mask.rows) + ", the ground-truth disparity " +
                  std::to_string(gt.cols) + "x" + std::to_string(gt.rows));
  }
  // The true disparities of each plane's evaluated pixels.
  std::map<int, std::vector<fit::DisparityPoint>> points;
  std::map<int, int> area;
  long valid = 0, labelled = 0;
  const int b = o.border_px;
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) {
      const int id = est.plane_labels(y, x);
      if (id >= 0) ++area[id];
      const float d = gt(y, x);
      if (x < b || y < b || x >= gt.cols - b || y >= gt.rows - b) continue;
      if (!std::isfinite(d) || !(d > 0) || (!mask.empty() && mask(y, x) == 0)) continue;
      ++valid;
      if (id < 0) continue;
      ++labelled;
      points[id].push_back({static_cast<double>(x), static_cast<double>(y), d, 1.0});
    }
  }
  PlaneMetricReport r;
  r.labelled_percent = valid > 0 ? 100.0 * static_cast<double>(labelled) / valid : 0.0;
  const double image_px = static_cast<double>(gt.total());
  long right_px = 0, weighted_px = 0;
  double sum_normal = 0, sum_depth = 0, sum_rms = 0;
  std::vector<double> normal_errors;
  for (const auto& [id, px] : area) {
    PlaneMetricMatch m;
    m.est_id = id;
    m.area_px = px;
    const ScenePlane* ep = est.FindPlane(id);
    const auto it = points.find(id);
    if (it != points.end()) {
      const std::vector<fit::DisparityPoint>& pts = it->second;
      m.gt_pixels = static_cast<int>(pts.size());
      // Depth agreement of every pixel with valid truth, planar in truth or not.
      long right = 0;
      if (ep) {
        for (const fit::DisparityPoint& p : pts) {
          const auto ze = ep->plane_in_cam.DepthAtPixel(calib, p.x_px, p.y_px);
          const double zg = calib.DepthFromDisparity(p.disparity_px);
          right += ze && std::abs(*ze - zg) <= o.depth_tolerance_relative * zg;
        }
      }
      m.within_depth_fraction = static_cast<double>(right) / static_cast<double>(pts.size());
      right_px += right;
      const auto gdp = FitTruth(pts, o.inlier_tolerance_px);
      const auto gplane = gdp ? PlaneFromDisparityPlane(*gdp, calib) : std::nullopt;
      if (gplane) {
        m.gt_plane = *gplane;
        long inliers = 0;
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        double sq_gt = 0, sq_est = 0;
        for (const fit::DisparityPoint& p : pts) {
          if (std::abs(p.disparity_px - gdp->At(p.x_px, p.y_px)) > o.inlier_tolerance_px) continue;
          ++inliers;
          const Eigen::Vector3d q =
              calib.BackProject(p.x_px, p.y_px, calib.DepthFromDisparity(p.disparity_px));
          centroid += q;
          sq_gt += std::pow(gplane->SignedDistance(q), 2);
          if (ep) sq_est += std::pow(ep->plane_in_cam.SignedDistance(q), 2);
        }
        m.inlier_fraction = static_cast<double>(inliers) / static_cast<double>(pts.size());
        m.planar = m.inlier_fraction >= o.min_planar_fraction;
        if (inliers > 0) {
          m.gt_rms_mm = 1000.0 * std::sqrt(sq_gt / static_cast<double>(inliers));
          m.rms_to_estimate_mm = 1000.0 * std::sqrt(sq_est / static_cast<double>(inliers));
          centroid /= static_cast<double>(inliers);
        }
        if (ep && inliers > 0) {
          m.normal_error_deg = gplane->AngleToDeg(ep->plane_in_cam);
          const Eigen::Vector2d c = calib.Project(centroid);
          const auto zg = gplane->DepthAtPixel(calib, c.x(), c.y());
          const auto ze = ep->plane_in_cam.DepthAtPixel(calib, c.x(), c.y());
          m.depth_error_relative =
              zg && ze ? std::abs(*ze - *zg) / *zg : std::numeric_limits<double>::infinity();
        }
      }
      m.summarised = ep && gplane && m.planar &&
                     static_cast<double>(m.gt_pixels) >= o.min_area_fraction * image_px;
    }
    if (m.summarised) {
      m.within = m.normal_error_deg < o.max_normal_error_deg &&
                 m.depth_error_relative < o.depth_tolerance_relative;
      ++r.summarised;
      r.within += m.within;
      sum_normal += m.normal_error_deg;
      sum_depth += m.depth_error_relative;
      sum_rms += m.rms_to_estimate_mm * m.gt_pixels;
      weighted_px += m.gt_pixels;
      normal_errors.push_back(m.normal_error_deg);
      r.max_normal_error_deg = std::max(r.max_normal_error_deg, m.normal_error_deg);
      r.max_depth_error_relative = std::max(r.max_depth_error_relative, m.depth_error_relative);
    }
    r.matches.push_back(m);
  }
  if (r.summarised > 0) {
    r.mean_normal_error_deg = sum_normal / r.summarised;
    r.mean_depth_error_relative = sum_depth / r.summarised;
    r.median_normal_error_deg = Median(normal_errors);
  }
  if (weighted_px > 0) r.mean_rms_to_estimate_mm = sum_rms / static_cast<double>(weighted_px);
  r.within_depth_percent =
      labelled > 0 ? 100.0 * static_cast<double>(right_px) / static_cast<double>(labelled) : 0.0;
  return r;
}

}  // namespace stereoplanes::eval
