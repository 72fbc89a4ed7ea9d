#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "stereoplanes/core/error.h"
#include "stereoplanes/match/match.h"
#include "stereoplanes/merge/merge.h"

namespace stereoplanes::merge {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

void LinePriorOptions::Check() const {
  CheckOption(max_spread_px > 0, "LinePriorOptions.max_spread_px", max_spread_px, "must be > 0");
  CheckOption(min_length_px > 0, "LinePriorOptions.min_length_px", min_length_px, "must be > 0");
  CheckOption(min_reference_points >= 3, "LinePriorOptions.min_reference_points",
              min_reference_points, "must be >= 3");
  CheckOption(min_reference_spread_px > 0, "LinePriorOptions.min_reference_spread_px",
              min_reference_spread_px, "must be > 0");
  CheckOption(max_line_tilt_deg > 0 && max_line_tilt_deg <= 45,
              "LinePriorOptions.max_line_tilt_deg", max_line_tilt_deg, "must be in (0, 45]");
  CheckOption(max_rotation_deg > 0 && max_rotation_deg <= 90, "LinePriorOptions.max_rotation_deg",
              max_rotation_deg, "must be in (0, 90]");
  CheckOption(max_cost_factor >= 1, "LinePriorOptions.max_cost_factor", max_cost_factor,
              "must be >= 1");
  CheckOption(cost_slack >= 0, "LinePriorOptions.cost_slack", cost_slack, "must be >= 0");
  CheckOption(max_chi2 > 0, "LinePriorOptions.max_chi2", max_chi2, "must be > 0");
  CheckOption(min_sigma_px > 0, "LinePriorOptions.min_sigma_px", min_sigma_px, "must be > 0");
  CheckOption(same_direction_deg > 0 && same_direction_deg <= 20,
              "LinePriorOptions.same_direction_deg", same_direction_deg, "must be in (0, 20]");
  CheckOption(perpendicular_share >= 0 && perpendicular_share <= 1,
              "LinePriorOptions.perpendicular_share", perpendicular_share, "must be in [0, 1]");
  CheckOption(gravity_weight_px >= 0, "LinePriorOptions.gravity_weight_px", gravity_weight_px,
              "must be >= 0");
  CheckOption(behind_penalty >= 0, "LinePriorOptions.behind_penalty", behind_penalty,
              "must be >= 0");
  CheckOption(behind_margin_px > 0, "LinePriorOptions.behind_margin_px", behind_margin_px,
              "must be > 0");
}

LinePriorResult ApplyLinePrior(const cv::Mat3b& left, const cv::Mat3b& right,
                               const Segmentation& seg, const std::vector<RegionHypothesis>& hyp,
                               const std::vector<std::vector<fit::DisparityPoint>>& region_points,
                               const MergeResult& merged, const StereoCalibration& calib,
                               const std::optional<Eigen::Vector3d>& up_in_cam,
                               const LinePriorOptions& o, int cost_step) {
  o.Check();
  const int ng = static_cast<int>(merged.group_plane.size());
  LinePriorResult out;
  out.group_plane = merged.group_plane;
  out.group_cost = merged.group_cost;
  out.source.assign(ng, OrientationSource::kMeasured);
  out.reference_group.assign(ng, -1);
  if (!o.enabled) return out;
  // Each group's points and how they spread.
  std::vector<std::vector<fit::DisparityPoint>> pts(ng);
  std::vector<fit::ImageSpread> spread(ng);
  for (int g = 0; g < ng; ++g) {
    for (int r : merged.group_regions[g]) {
      pts[g].insert(pts[g].end(), hyp[r].inliers.begin(), hyp[r].inliers.end());
    }
    spread[g] = fit::SpreadOf(pts[g], {}, false);
  }
  // References: fixed (given ground) groups and groups whose points spread in two directions,
  // weighted by their area.
  struct Reference {
    int group;
    Eigen::Vector3d normal;
    double area_px;
  };
  std::vector<Reference> refs;
  for (int g = 0; g < ng; ++g) {
    const bool constrained = static_cast<int>(pts[g].size()) >= o.min_reference_points &&
                             spread[g].across_px >= o.min_reference_spread_px;
    if (!merged.group_fixed[g] && !constrained) continue;
    if (const auto p = PlaneFromDisparityPlane(merged.group_plane[g], calib)) {
      double area = 0;
      for (int r : merged.group_regions[g]) area += seg.regions[r].area_px;
      refs.push_back({g, p->normal, area});
    }
  }
  const Eigen::Vector3d up = up_in_cam ? up_in_cam->normalized() : Eigen::Vector3d(0, -1, 0);
  const double max_tilt_sin = std::sin(o.max_line_tilt_deg * kDeg);
  const double same_cos = std::cos(o.same_direction_deg * kDeg);
  for (int g = 0; g < ng; ++g) {
    if (merged.group_fixed[g] || pts[g].size() < 4) continue;
    if (spread[g].across_px >= o.max_spread_px || 2 * spread[g].along_px < o.min_length_px)
      continue;
    const DisparityPlane& fitted = merged.group_plane[g];
    const auto current = PlaneFromDisparityPlane(fitted, calib);
    if (!current) continue;
    // The 3D line: the points on the group's plane, their centroid and main direction.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> xyz;
    double ssr_fit = 0;
    for (const auto& p : pts[g]) {
      const double d = fitted.At(p.x_px, p.y_px);
      ssr_fit += (p.disparity_px - d) * (p.disparity_px - d);
      const double z = calib.DepthFromDisparity(d);
      if (!std::isfinite(z) || z <= 0) continue;
      xyz.push_back(calib.BackProject(p.x_px, p.y_px, z));
      c += xyz.back();
    }
    if (xyz.size() < 3) continue;
    c /= static_cast<double>(xyz.size());
    // Occlusion ordering: the region's matched points lie on its plane or in front of it (an
    // occluder's edge), never behind it.
    auto behind = [&](const DisparityPlane& dp) {
      int count = 0;
      for (int r : merged.group_regions[g]) {
        for (const auto& q : region_points[r]) {
          count += q.disparity_px < dp.At(q.x_px, q.y_px) - o.behind_margin_px;
        }
      }
      return count;
    };
    const int behind_fit = behind(fitted);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const auto& q : xyz) scatter += (q - c) * (q - c).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter);
    const Eigen::Vector3d line = es.eigenvectors().col(2);
    // The points' disparity noise, for the consistency test of each candidate.
    const double sigma2 =
        std::max(ssr_fit / static_cast<double>(pts[g].size() - 3), o.min_sigma_px * o.min_sigma_px);
    // Candidate orientations that contain the line: parallel to a reference, perpendicular to
    // one, horizontal or vertical.
    struct Candidate {
      Eigen::Vector3d normal;
      OrientationSource source;
      int group;
    };
    std::vector<Candidate> cands;
    // A direction's prior: the area of the references parallel to it (within
    // same_direction_deg) plus perpendicular_share of those perpendicular to it.
    const double same_sin = std::sin(o.same_direction_deg * kDeg);
    auto prior_area = [&](const Eigen::Vector3d& dir) {
      double w = 0;
      for (const Reference& ref : refs) {
        const double cosine = std::abs(ref.normal.dot(dir));
        if (cosine >= same_cos) w += ref.area_px;
        if (cosine <= same_sin) w += o.perpendicular_share * ref.area_px;
      }
      return w;
    };
    for (const Reference& ref : refs) {
      if (ref.group != g) cands.push_back({ref.normal, OrientationSource::kParallel, ref.group});
    }
    for (const Reference& ref : refs) {
      if (ref.group == g) continue;
      const Eigen::Vector3d perp = line.cross(ref.normal);
      if (perp.norm() > 0.5) {
        cands.push_back({perp.normalized(), OrientationSource::kPerpendicular, ref.group});
      }
    }
    cands.push_back({up, OrientationSource::kGravity, -1});
    const Eigen::Vector3d vertical = line.cross(up);
    if (vertical.norm() > 0.5) {
      cands.push_back({vertical.normalized(), OrientationSource::kGravity, -1});
    }
    double best_score = -std::numeric_limits<double>::infinity();
    const Candidate* best = nullptr;
    Plane best_plane;
    for (const Candidate& cand : cands) {
      const double along = cand.normal.dot(line);
      if (std::abs(along) > max_tilt_sin) continue;
      Eigen::Vector3d n = (cand.normal - along * line).normalized();
      if (n.dot(current->normal) < 0) n = -n;
      const double rot = std::acos(std::clamp(n.dot(current->normal), -1.0, 1.0)) / kDeg;
      if (rot > o.max_rotation_deg) continue;
      const auto p = Plane::FromNormalOffset(n, -n.dot(c));
      if (!p) continue;
      const auto dp = ToDisparityPlane(*p, calib);
      if (!dp) continue;
      double ssr = 0;
      for (const auto& q : pts[g]) {
        const double e = q.disparity_px - dp->At(q.x_px, q.y_px);
        ssr += e * e;
      }
      const double dssr = (ssr - ssr_fit) / sigma2;
      if (dssr > o.max_chi2) continue;
      const double weight =
          prior_area(n) +
          (cand.source == OrientationSource::kGravity && up_in_cam ? o.gravity_weight_px : 0.0);
      if (!(weight > 0)) continue;
      // Prior (the area behind the orientation) times likelihood (the points' residuals and
      // the occlusion ordering); of (nearly) equal candidates the first wins: parallel before
      // perpendicular before gravity.
      const int extra_behind = std::max(0, behind(*dp) - behind_fit);
      const double score = std::log(weight) - 0.5 * dssr - o.behind_penalty * extra_behind;
      if (best && score <= best_score + 1e-6) continue;
      best_score = score;
      best = &cand;
      best_plane = *p;
    }
    if (!best) continue;
    const auto dp = ToDisparityPlane(best_plane, calib);
    if (!dp) continue;
    double before = 0, after = 0;
    long px = 0;
    for (int r : merged.group_regions[g]) {
      const double w = seg.regions[r].area_px;
      before += w * match::RegionPlaneCost(left, right, seg, r, merged.group_plane[g], cost_step);
      after += w * match::RegionPlaneCost(left, right, seg, r, *dp, cost_step);
      px += seg.regions[r].area_px;
    }
    if (!(px > 0) || !std::isfinite(after) ||
        !(after <= o.max_cost_factor * before + o.cost_slack * px)) {
      continue;
    }
    out.group_plane[g] = *dp;
    out.group_cost[g] = after / static_cast<double>(px);
    out.source[g] = best->source;
    out.reference_group[g] = best->group;
  }
  return out;
}

}  // namespace stereoplanes::merge
