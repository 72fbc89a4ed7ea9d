#include "stereoplanes/fit/silhouette.h"

#include <cmath>

#include "stereoplanes/core/error.h"
#include "stereoplanes/fit/split.h"

namespace stereoplanes::fit {

void SilhouetteOptions::Check() const {
  CheckOption(radius_px >= 1, "SilhouetteOptions.radius_px", radius_px, "must be >= 1");
  CheckOption(std::isfinite(behind_px) && behind_px > 0, "SilhouetteOptions.behind_px", behind_px,
              "must be > 0");
  CheckOption(std::isfinite(farther_px) && farther_px > 0, "SilhouetteOptions.farther_px",
              farther_px, "must be > 0");
  CheckOption(min_points >= 1, "SilhouetteOptions.min_points", min_points, "must be >= 1");
  CheckOption(min_others >= 4, "SilhouetteOptions.min_others", min_others, "must be >= 4");
  CheckOption(std::isfinite(min_others_spread_px) && min_others_spread_px >= 0,
              "SilhouetteOptions.min_others_spread_px", min_others_spread_px, "must be >= 0");
  CheckOption(std::isfinite(max_normal_sigma_deg) && max_normal_sigma_deg > 0,
              "SilhouetteOptions.max_normal_sigma_deg", max_normal_sigma_deg, "must be > 0");
  CheckOption(std::isfinite(min_gain_share) && min_gain_share >= 0 && min_gain_share <= 1,
              "SilhouetteOptions.min_gain_share", min_gain_share, "must be in [0, 1]");
  CheckOption(std::isfinite(max_behind_share) && max_behind_share >= 0 && max_behind_share <= 1,
              "SilhouetteOptions.max_behind_share", max_behind_share, "must be in [0, 1]");
}

SilhouetteRefit RefitWithoutPointsPastRightSilhouette(
    const std::vector<DisparityPoint>& points, std::size_t n_matches, int region,
    const DisparityPlane& plane, const cv::Mat1i& labels, const cv::Rect& box,
    const std::vector<std::optional<DisparityPlane>>& plane_of_region, const cv::Mat3b& left,
    const cv::Mat3b& right, const StereoCalibration& calib, const FitOptions& fit,
    std::uint64_t seed_salt, const SilhouetteOptions& o) {
  o.Check();
  SP_CHECK(n_matches <= points.size());
  SilhouetteRefit out;
  out.plane = plane;
  out.keep.assign(points.size(), true);
  if (!o.enabled) return out;
  // The matches on the right silhouette, each with the neighbour across it (label and column).
  const int rad = o.radius_px;
  std::vector<int> across(points.size(), -1), across_x(points.size(), 0);
  std::vector<DisparityPoint> others;
  std::vector<bool> other_is_match;
  int on_silhouette = 0;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const int x = static_cast<int>(std::lround(points[k].x_px));
    const int y = static_cast<int>(std::lround(points[k].y_px));
    bool silhouette = false;
    if (k < n_matches && y >= 0 && y < labels.rows && x >= 0 && x < labels.cols) {
      int sx = 0, sy = 0, count = 0;
      for (int yy = std::max(0, y - rad); yy <= std::min(labels.rows - 1, y + rad); ++yy) {
        for (int xx = std::max(0, x - rad); xx <= std::min(labels.cols - 1, x + rad); ++xx) {
          if (labels(yy, xx) != region) sx += xx - x, sy += yy - y, ++count;
        }
      }
      silhouette = count > 0 && sx > 0 && sx >= std::abs(sy);
      for (int xx = x + 1; silhouette && xx <= std::min(labels.cols - 1, x + rad + 2); ++xx) {
        if (labels(y, xx) != region) {
          across[k] = labels(y, xx), across_x[k] = xx;
          break;
        }
      }
    }
    if (silhouette) {
      ++on_silhouette;
    } else {
      others.push_back(points[k]);
      other_is_match.push_back(k < n_matches);
    }
  }
  if (on_silhouette < o.min_points || static_cast<int>(others.size()) < o.min_others ||
      SpreadOf(others, {}, false).across_px < o.min_others_spread_px) {
    return out;
  }
  // The others' plane can gain at most the tickets the region's plane leaves out (a cheap test
  // before the fit).
  auto explained = [&](const DisparityPlane& p, const DisparityPoint& q) {
    return std::abs(q.disparity_px - p.At(q.x_px, q.y_px)) <= fit.inlier_threshold_px;
  };
  auto behind = [&](const DisparityPlane& p, const DisparityPoint& q) {
    return q.disparity_px < p.At(q.x_px, q.y_px) - o.behind_px;
  };
  double total = 0, by_old = 0;
  for (const DisparityPoint& q : others) {
    total += q.weight;
    if (explained(plane, q)) by_old += q.weight;
  }
  if (!(total - by_old >= o.min_gain_share * total)) return out;
  const PlaneFit f = FitDisparityPlane(others, fit, seed_salt);
  if (!f.success) return out;
  std::vector<DisparityPoint> inliers;
  for (std::size_t k = 0; k < others.size(); ++k) {
    if (f.is_inlier[k]) inliers.push_back(others[k]);
  }
  if (!(NormalSigmaDeg(inliers, f.plane, calib) <= o.max_normal_sigma_deg)) return out;
  // Past the silhouette: behind the others' plane, with the neighbour across farther still.
  auto past = [&](std::size_t k) {
    const int nb = across[k];
    if (nb < 0 || nb >= static_cast<int>(plane_of_region.size()) || !plane_of_region[nb]) {
      return false;
    }
    const DisparityPoint& q = points[k];
    return behind(f.plane, q) && plane_of_region[nb]->At(across_x[k], q.y_px) <
                                     f.plane.At(across_x[k], q.y_px) - o.farther_px;
  };
  int n_past = 0;
  for (std::size_t k = 0; k < points.size(); ++k) n_past += past(k);
  if (n_past < o.min_points || 2 * n_past < on_silhouette) return out;
  // The two readings must disagree about the other points too.
  double by_new = 0;
  for (const DisparityPoint& q : others) {
    if (explained(f.plane, q)) by_new += q.weight;
  }
  if (!(by_new - by_old >= o.min_gain_share * total)) return out;
  // Nor may the others' plane put more of their matches behind it (occlusion ordering: a
  // region's matches lie on its plane or in front of it, on an occluder's edge): through the
  // edges of what stands in front of a wall, it leaves the wall's own edges behind.
  double matched = 0, behind_new = 0, behind_old = 0;
  for (std::size_t k = 0; k < others.size(); ++k) {
    if (!other_is_match[k]) continue;
    const DisparityPoint& q = others[k];
    matched += q.weight;
    if (behind(f.plane, q)) behind_new += q.weight;
    if (behind(plane, q)) behind_old += q.weight;
  }
  if (!(behind_new - behind_old <= o.max_behind_share * matched)) return out;
  if (!(MeanPixelCost(labels, box, region, left, right, f.plane) <
        MeanPixelCost(labels, box, region, left, right, plane))) {
    return out;
  }
  out.applied = true;
  out.plane = f.plane;
  for (std::size_t k = 0; k < points.size(); ++k) out.keep[k] = !past(k);
  return out;
}

}  // namespace stereoplanes::fit
