#include "stereoplanes/fit/ground.h"

#include <cmath>
#include <numbers>

#include "stereoplanes/core/error.h"

namespace stereoplanes::fit {

void GroundEstimateOptions::Check() const {
  CheckOption(std::isfinite(max_tilt_deg) && max_tilt_deg > 0 && max_tilt_deg < 90,
              "GroundEstimateOptions.max_tilt_deg", max_tilt_deg, "must be in (0, 90)");
  CheckOption(min_area_fraction > 0 && min_area_fraction <= 1,
              "GroundEstimateOptions.min_area_fraction", min_area_fraction, "must be in (0, 1]");
  CheckOption(min_region_agreement > 0 && min_region_agreement <= 1,
              "GroundEstimateOptions.min_region_agreement", min_region_agreement,
              "must be in (0, 1]");
  CheckOption(min_points >= 3, "GroundEstimateOptions.min_points", min_points, "must be >= 3");
  CheckOption(std::isfinite(max_normal_sigma_deg) && max_normal_sigma_deg > 0,
              "GroundEstimateOptions.max_normal_sigma_deg", max_normal_sigma_deg, "must be > 0");
}

namespace {

// Whether a region's points agree with `plane`: at least `min_share` of their tickets within
// `band` pixels of it (and at least 3 points).
bool Agrees(const std::vector<DisparityPoint>& pts, const DisparityPlane& plane, double band,
            double min_share) {
  if (pts.size() < 3) return false;
  double in = 0, all = 0;
  for (const DisparityPoint& p : pts) {
    all += p.weight;
    if (std::abs(p.disparity_px - plane.At(p.x_px, p.y_px)) <= band) in += p.weight;
  }
  return all > 0 && in >= min_share * all;
}

}  // namespace

bool NearUp(const DisparityPlane& plane, const StereoCalibration& calib, double max_tilt_deg) {
  const auto p = PlaneFromDisparityPlane(plane, calib);
  return p && p->normal.dot(Eigen::Vector3d(0, -1, 0)) >=
                  std::cos(max_tilt_deg * std::numbers::pi / 180.0);
}

std::optional<GroundEstimate> EstimateGround(
    const std::vector<std::optional<DisparityPlane>>& plane_of_region,
    const std::vector<std::vector<DisparityPoint>>& points, const std::vector<int>& area_px,
    long image_px, const StereoCalibration& calib, const FitOptions& fit,
    const GroundEstimateOptions& o) {
  o.Check();
  fit.Check();
  const int n = static_cast<int>(plane_of_region.size());
  if (static_cast<int>(points.size()) != n || static_cast<int>(area_px.size()) != n) {
    ThrowInvalidArgument("EstimateGround: plane_of_region, points and area_px differ in size");
  }
  auto near_up = [&](const DisparityPlane& dp) { return NearUp(dp, calib, o.max_tilt_deg); };
  const double band = fit.inlier_threshold_px;
  // The best supported candidate: the area of the regions that agree with it.
  int best = -1;
  long best_area = 0;
  for (int s = 0; s < n; ++s) {
    if (!plane_of_region[s] || !near_up(*plane_of_region[s])) continue;
    long area = 0;
    for (int r = 0; r < n; ++r) {
      if (Agrees(points[r], *plane_of_region[s], band, o.min_region_agreement)) area += area_px[r];
    }
    if (area > best_area) {
      best_area = area;
      best = s;
    }
  }
  if (best < 0 || static_cast<double>(best_area) < o.min_area_fraction * image_px) {
    return std::nullopt;
  }
  GroundEstimate g;
  std::vector<DisparityPoint> all;
  for (int r = 0; r < n; ++r) {
    if (!Agrees(points[r], *plane_of_region[best], band, o.min_region_agreement)) continue;
    g.regions.push_back(r);
    all.insert(all.end(), points[r].begin(), points[r].end());
  }
  const PlaneFit f = FitDisparityPlane(all, fit, 0x47524F554E44ull);  // "GROUND"
  if (!f.success || f.inliers < o.min_points || !near_up(f.plane)) return std::nullopt;
  std::vector<DisparityPoint> inliers;
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (f.is_inlier[k]) inliers.push_back(all[k]);
  }
  g.normal_sigma_deg = NormalSigmaDeg(inliers, f.plane, calib);
  if (!(g.normal_sigma_deg <= o.max_normal_sigma_deg)) return std::nullopt;
  const auto plane = PlaneFromDisparityPlane(f.plane, calib);
  if (!plane) return std::nullopt;
  g.plane = f.plane;
  g.plane_in_cam = *plane;
  g.points = f.inliers;
  return g;
}

}  // namespace stereoplanes::fit
