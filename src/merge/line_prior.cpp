#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "stereoplanes/core/error.h"
#include "stereoplanes/match/match.h"
#include "stereoplanes/merge/merge.h"

namespace stereoplanes::merge {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The points' disparity noise variance about `plane` (n - 3 degrees of freedom, n >= 4), floored
// at min_sigma_px squared.
double NoiseVariance(const std::vector<fit::DisparityPoint>& pts, const DisparityPlane& plane,
                     double min_sigma_px) {
  double ssr = 0;
  for (const auto& q : pts) {
    const double e = q.disparity_px - plane.At(q.x_px, q.y_px);
    ssr += e * e;
  }
  return std::max(ssr / static_cast<double>(pts.size() - 3), min_sigma_px * min_sigma_px);
}

// The points' chi-square under `plane`, each point's share capped at `cap` (outliers).
double CappedChi2(const std::vector<fit::DisparityPoint>& pts, const DisparityPlane& plane,
                  double sigma2, double cap) {
  double sum = 0;
  for (const auto& q : pts) {
    const double e = q.disparity_px - plane.At(q.x_px, q.y_px);
    sum += std::min(e * e / sigma2, cap);
  }
  return sum;
}

// The points of `pts` on their main line: within max_dist_px of it in the image (the line
// through two of the points with the most points near it, of a fixed set of pairs: no random
// state) and within max_disp_px of the disparity's least-squares line along it (fitted twice:
// first keeping those within 3 max_disp_px, then within max_disp_px of the refit).
std::vector<fit::DisparityPoint> OnMainLine(std::vector<fit::DisparityPoint> pts,
                                            double max_dist_px, double max_disp_px) {
  const std::size_t n = pts.size();
  if (n < 2) return pts;
  double mx = 0, my = 0, ux = 1, uy = 0;
  auto along = [&](const fit::DisparityPoint& p) {
    return (p.x_px - mx) * ux + (p.y_px - my) * uy;
  };
  auto across = [&](const fit::DisparityPoint& p) {
    return std::abs(-(p.x_px - mx) * uy + (p.y_px - my) * ux);
  };
  std::size_t best = 0;
  double bx = 0, by = 0, bux = 1, buy = 0;
  constexpr std::size_t kPairs = 64;
  const std::size_t stride = std::max<std::size_t>(1, n / 256);
  for (std::size_t k = 0; k < kPairs; ++k) {
    const std::size_t i = (k * 7919) % n, j = (k * 104729 + n / 2 + 1) % n;
    const double dx = pts[j].x_px - pts[i].x_px, dy = pts[j].y_px - pts[i].y_px;
    const double len = std::hypot(dx, dy);
    if (i == j || !(len > 2 * max_dist_px)) continue;
    mx = pts[i].x_px;
    my = pts[i].y_px;
    ux = dx / len;
    uy = dy / len;
    std::size_t count = 0;  // on at most 256 of the points
    for (std::size_t m = 0; m < n; m += stride) count += across(pts[m]) <= max_dist_px;
    if (count > best) {
      best = count;
      bx = mx, by = my, bux = ux, buy = uy;
    }
  }
  if (best == 0) return {};
  mx = bx, my = by, ux = bux, uy = buy;
  std::erase_if(pts, [&](const fit::DisparityPoint& p) { return across(p) > max_dist_px; });
  for (int pass = 0; pass < 2 && pts.size() >= 2; ++pass) {
    // Disparity along the line: d = alpha + beta t.
    double st = 0, sd = 0, stt = 0, std_ = 0;
    for (const auto& p : pts) {
      const double t = along(p);
      st += t;
      sd += p.disparity_px;
      stt += t * t;
      std_ += t * p.disparity_px;
    }
    const double m = static_cast<double>(pts.size());
    const double det = m * stt - st * st;
    if (!(det > 0)) break;
    const double beta = (m * std_ - st * sd) / det, alpha = (sd - beta * st) / m;
    std::erase_if(pts, [&](const fit::DisparityPoint& p) {
      return std::abs(p.disparity_px - alpha - beta * along(p)) > (pass == 0 ? 3 : 1) * max_disp_px;
    });
  }
  return pts;
}

// Whether the boundary along `edge` (points of group g next to group h) is a T-junction's bar at
// one of its ends: past the end, h's side of the line is still h and g's side is a third
// surface — h's contour runs on straight where g's stops, as an occluder's does (g and the third
// surface behind it). Labels are regions, `group_of_region` their groups.
bool ContourRunsOnPastAnEnd(const cv::Mat1i& labels, const std::vector<int>& group_of_region, int g,
                            int h, const std::vector<fit::DisparityPoint>& edge) {
  if (edge.size() < 3) return false;
  double mx = 0, my = 0;
  for (const auto& p : edge) mx += p.x_px, my += p.y_px;
  mx /= static_cast<double>(edge.size());
  my /= static_cast<double>(edge.size());
  double sxx = 0, syy = 0, sxy = 0;
  for (const auto& p : edge) {
    sxx += (p.x_px - mx) * (p.x_px - mx);
    syy += (p.y_px - my) * (p.y_px - my);
    sxy += (p.x_px - mx) * (p.y_px - my);
  }
  const double angle = 0.5 * std::atan2(2 * sxy, sxx - syy);
  const double ux = std::cos(angle), uy = std::sin(angle);
  double tmin = std::numeric_limits<double>::infinity(), tmax = -tmin;
  for (const auto& p : edge) {
    const double t = (p.x_px - mx) * ux + (p.y_px - my) * uy;
    tmin = std::min(tmin, t), tmax = std::max(tmax, t);
  }
  auto group_at = [&](double x, double y) {
    const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
    if (xi < 0 || yi < 0 || xi >= labels.cols || yi >= labels.rows) return -2;
    const int l = labels(yi, xi);
    return l >= 0 && l < static_cast<int>(group_of_region.size()) ? group_of_region[l] : -1;
  };
  // h's side: the normal along which the edge's points see h 4 px away.
  double nx = -uy, ny = ux;
  int plus = 0, minus = 0;
  for (const auto& p : edge) {
    plus += group_at(p.x_px + 4 * nx, p.y_px + 4 * ny) == h;
    minus += group_at(p.x_px - 4 * nx, p.y_px - 4 * ny) == h;
  }
  if (minus > plus) nx = -nx, ny = -ny;
  if (std::max(plus, minus) < static_cast<int>(edge.size()) / 2) return false;
  for (const double sign : {-1.0, 1.0}) {
    int bar = 0, samples = 0;
    for (int s = 4; s <= 12; s += 2, ++samples) {
      const double t = sign < 0 ? tmin - s : tmax + s;
      const double x = mx + t * ux, y = my + t * uy;
      const int hs = group_at(x + 4 * nx, y + 4 * ny), gs = group_at(x - 4 * nx, y - 4 * ny);
      bar += hs == h && gs != g && gs != h && gs >= 0;
    }
    if (bar * 4 >= samples * 3) return true;
  }
  return false;
}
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
  CheckOption(max_contact_rms_px > 0, "LinePriorOptions.max_contact_rms_px", max_contact_rms_px,
              "must be > 0");
  CheckOption(contact_fit_min_points >= 3, "LinePriorOptions.contact_fit_min_points",
              contact_fit_min_points, "must be >= 3");
  CheckOption(contact_fit_min_rms_px >= 0, "LinePriorOptions.contact_fit_min_rms_px",
              contact_fit_min_rms_px, "must be >= 0");
  CheckOption(contact_fit_factor >= 1, "LinePriorOptions.contact_fit_factor", contact_fit_factor,
              "must be >= 1");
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
  CheckOption(max_point_chi2 > 0, "LinePriorOptions.max_point_chi2", max_point_chi2, "must be > 0");
  CheckOption(occluder_radius_px >= 0, "LinePriorOptions.occluder_radius_px", occluder_radius_px,
              "must be >= 0");
  CheckOption(occluder_tolerance_px > 0, "LinePriorOptions.occluder_tolerance_px",
              occluder_tolerance_px, "must be > 0");
  CheckOption(occluder_min_step_px > 0, "LinePriorOptions.occluder_min_step_px",
              occluder_min_step_px, "must be > 0");
  CheckOption(min_occluder_points >= 1, "LinePriorOptions.min_occluder_points", min_occluder_points,
              "must be >= 1");
  CheckOption(occluder_cost_factor > 0, "LinePriorOptions.occluder_cost_factor",
              occluder_cost_factor, "must be > 0");
  CheckOption(occluder_max_straggler_share >= 0 && occluder_max_straggler_share < 1,
              "LinePriorOptions.occluder_max_straggler_share", occluder_max_straggler_share,
              "must be in [0, 1)");
  CheckOption(std::isfinite(gravity_snap_deg) && gravity_snap_deg >= 0 && gravity_snap_deg <= 20,
              "LinePriorOptions.gravity_snap_deg", gravity_snap_deg, "must be in [0, 20]");
  CheckOption(
      std::isfinite(manhattan_snap_deg) && manhattan_snap_deg >= 0 && manhattan_snap_deg <= 20,
      "LinePriorOptions.manhattan_snap_deg", manhattan_snap_deg, "must be in [0, 20]");
  CheckOption(gravity_snap_max_chi2 > 0, "LinePriorOptions.gravity_snap_max_chi2",
              gravity_snap_max_chi2, "must be > 0");
  CheckOption(std::isfinite(gravity_snap_chi2_per_point) && gravity_snap_chi2_per_point >= 0,
              "LinePriorOptions.gravity_snap_chi2_per_point", gravity_snap_chi2_per_point,
              "must be >= 0");
  CheckOption(support_min_share >= 0 && support_min_share <= 1,
              "LinePriorOptions.support_min_share", support_min_share, "must be in [0, 1]");
  CheckOption(occluder_max_depth_ratio >= 1, "LinePriorOptions.occluder_max_depth_ratio",
              occluder_max_depth_ratio, "must be >= 1");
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
  // Each group's points and how they spread, and the ground contacts left out of its fit.
  std::vector<std::vector<fit::DisparityPoint>> pts(ng), contacts(ng);
  std::vector<fit::ImageSpread> spread(ng);
  for (int g = 0; g < ng; ++g) {
    for (int r : merged.group_regions[g]) {
      pts[g].insert(pts[g].end(), hyp[r].inliers.begin(), hyp[r].inliers.end());
      contacts[g].insert(contacts[g].end(), hyp[r].line_contacts.begin(),
                         hyp[r].line_contacts.end());
    }
    spread[g] = fit::SpreadOf(pts[g], {}, false);
  }
  // Groups whose orientation gravity set keep it.
  std::vector<bool> level(ng, false);
  for (int g = 0; g < ng; ++g) {
    // (Only when the group's plane is that level one: the merge's refit may have refused it.)
    const int lr = LevelRegionOfGroup(merged.group_regions[g], hyp);
    if (lr >= 0) {
      const auto group_cam = PlaneFromDisparityPlane(merged.group_plane[g], calib);
      const auto level_cam = PlaneFromDisparityPlane(*hyp[lr].plane, calib);
      level[g] = group_cam && level_cam &&
                 std::abs(group_cam->normal.dot(level_cam->normal)) > std::cos(1e-3);
    }
    if (level[g]) out.source[g] = OrientationSource::kGravity;
  }
  auto contact_rms = [&](int g, const DisparityPlane& dp) {
    double sq = 0;
    for (const auto& q : contacts[g]) sq += std::pow(q.disparity_px - dp.At(q.x_px, q.y_px), 2);
    return std::sqrt(sq / static_cast<double>(contacts[g].size()));
  };
  // Of the planes through group g's 3D line (its points on its fitted plane), the one whose
  // disparities best fit its contacts: the turn about the line on a half-degree grid, then
  // refined by ternary search over the grid step either side (the RMS is smooth in the turn).
  auto plane_through_line_fitting_contacts = [&](int g) -> std::optional<DisparityPlane> {
    const std::optional<fit::Line3d> line3d =
        fit::LineThroughPoints(pts[g], merged.group_plane[g], calib);
    if (!line3d) return std::nullopt;
    const Eigen::Vector3d u = line3d->direction.normalized();
    const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
    auto plane_at = [&](double turn_deg) -> std::optional<DisparityPlane> {
      const Eigen::Vector3d n = std::cos(turn_deg * kDeg) * e1 + std::sin(turn_deg * kDeg) * e2;
      const auto p = Plane::FromNormalOffset(n, -n.dot(line3d->point));
      return p ? ToDisparityPlane(*p, calib) : std::nullopt;
    };
    auto rms_at = [&](double turn_deg) {
      const auto dp = plane_at(turn_deg);
      return dp ? contact_rms(g, *dp) : kInf;
    };
    constexpr double kStep = 0.5;
    double best = kInf, best_turn = 0;
    for (double t = 0; t < 180; t += kStep) {
      const double r = rms_at(t);
      if (r < best) best = r, best_turn = t;
    }
    if (!std::isfinite(best)) return std::nullopt;
    double lo = best_turn - kStep, hi = best_turn + kStep;
    for (int it = 0; it < 40; ++it) {
      const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
      if (rms_at(m1) < rms_at(m2)) {
        hi = m2;
      } else {
        lo = m1;
      }
    }
    const double turn = 0.5 * (lo + hi);
    return rms_at(turn) <= best ? plane_at(turn) : plane_at(best_turn);
  };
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
  // The candidates for group g along the line of `line_pts` (on the group's fitted plane),
  // best score first: plane, orientation source, reference and score. With a neighbour's `edge`
  // only those that put all of it clearly in front or behind.
  struct Choice {
    DisparityPlane plane;
    OrientationSource source;
    int reference;
    double score;
    bool edge_in_front;  // the neighbour's edge in front of it (else behind, or no edge)
  };
  auto choose = [&](int g, const std::vector<fit::DisparityPoint>& line_pts, const Plane& current,
                    const std::vector<fit::DisparityPoint>& edge) -> std::vector<Choice> {
    const DisparityPlane& fitted = merged.group_plane[g];
    // The 3D line: the points on the group's plane, their centroid and main direction.
    if (line_pts.size() < 4) return {};
    const std::optional<fit::Line3d> line3d = fit::LineThroughPoints(line_pts, fitted, calib);
    if (!line3d) return {};
    const Eigen::Vector3d& c = line3d->point;
    // Occlusion ordering: the region's matched points lie on its plane or in front of it (an
    // occluder's edge), never behind it.
    // (A neighbour's edge seen past the group's own is not counted: those of its points that
    // are matches, not ground contacts.)
    std::vector<char> edge_matched(edge.size(), 0);
    for (std::size_t k = 0; k < edge.size(); ++k) {
      for (int r : merged.group_regions[g]) {
        for (const auto& q : region_points[r]) {
          edge_matched[k] |= q.x_px == edge[k].x_px && q.y_px == edge[k].y_px &&
                             q.disparity_px == edge[k].disparity_px;
        }
      }
    }
    auto behind = [&](const DisparityPlane& dp) {
      int count = 0;
      for (int r : merged.group_regions[g]) {
        for (const auto& q : region_points[r]) {
          count += q.disparity_px < dp.At(q.x_px, q.y_px) - o.behind_margin_px;
        }
      }
      for (std::size_t k = 0; k < edge.size(); ++k) {
        count -= edge_matched[k] &&
                 edge[k].disparity_px < dp.At(edge[k].x_px, edge[k].y_px) - o.behind_margin_px;
      }
      return count;
    };
    const int behind_fit = behind(fitted);
    const Eigen::Vector3d& line = line3d->direction;
    // The points' disparity noise, for the consistency test of each candidate.
    const double sigma2 = NoiseVariance(line_pts, fitted, o.min_sigma_px);
    auto chi2 = [&](const DisparityPlane& dp) {
      return CappedChi2(line_pts, dp, sigma2, o.max_point_chi2);
    };
    const double chi2_fit = chi2(fitted);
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
    std::vector<Choice> found;
    for (const Candidate& cand : cands) {
      const double along = cand.normal.dot(line);
      if (std::abs(along) > max_tilt_sin) continue;
      Eigen::Vector3d n = (cand.normal - along * line).normalized();
      if (n.dot(current.normal) < 0) n = -n;
      const double rot = std::acos(std::clamp(n.dot(current.normal), -1.0, 1.0)) / kDeg;
      // (The current plane is no guide when an occluder's edge drew it.)
      if (edge.empty() && rot > o.max_rotation_deg) continue;
      const auto p = Plane::FromNormalOffset(n, -n.dot(c));
      if (!p) continue;
      const auto dp = ToDisparityPlane(*p, calib);
      if (!dp) continue;
      const double dssr = chi2(*dp) - chi2_fit;
      if (dssr > o.max_chi2) continue;
      // The neighbour's edge must be clearly in front of the candidate (the neighbour occludes
      // the group) or clearly behind it (the neighbour is seen past the group's edge).
      int front = 0;
      if (!edge.empty()) {
        int back = 0;
        for (const fit::DisparityPoint& q : edge) {
          const double step = q.disparity_px - dp->At(q.x_px, q.y_px);
          front += step > o.occluder_min_step_px;
          back += step < -o.occluder_min_step_px;
        }
        const int m = static_cast<int>(edge.size());
        if (front < m && back < m) continue;
      }
      const double weight =
          prior_area(n) +
          (cand.source == OrientationSource::kGravity && up_in_cam ? o.gravity_weight_px : 0.0);
      if (!(weight > 0)) continue;
      // Prior (the area behind the orientation) times likelihood (the points' residuals and
      // the occlusion ordering); of (nearly) equal candidates the first wins: parallel before
      // perpendicular before gravity.
      const int extra_behind = std::max(0, behind(*dp) - behind_fit);
      const double score = std::log(weight) - 0.5 * dssr - o.behind_penalty * extra_behind;
      found.push_back(
          {*dp, cand.source, cand.group, score, front == static_cast<int>(edge.size())});
    }
    // Best first; of (nearly) equal ones the earlier.
    std::stable_sort(found.begin(), found.end(),
                     [](const Choice& a, const Choice& b) { return a.score > b.score + 1e-6; });
    return found;
  };
  auto seen_along_line = [&](const fit::ImageSpread& sp) {
    return sp.across_px < o.max_spread_px && 2 * sp.along_px >= o.min_length_px;
  };
  auto group_cost = [&](int g, const DisparityPlane& dp, long* px) {
    double sum = 0;
    *px = 0;
    for (int r : merged.group_regions[g]) {
      sum += seg.regions[r].area_px * match::RegionPlaneCost(left, right, seg, r, dp, cost_step);
      *px += seg.regions[r].area_px;
    }
    return sum;
  };
  // About 4000 samples a region are plenty for a 10 % comparison.
  auto comparison_step = [&](int r) {
    return std::max(
        cost_step, static_cast<int>(std::sqrt(static_cast<double>(seg.regions[r].area_px) / 4000)));
  };
  // group_cost on comparison_step's samples.
  auto sampled_cost = [&](int g, const DisparityPlane& dp, long* px) {
    double sum = 0;
    *px = 0;
    for (int r : merged.group_regions[g]) {
      sum += seg.regions[r].area_px *
             match::RegionPlaneCost(left, right, seg, r, dp, comparison_step(r));
      *px += seg.regions[r].area_px;
    }
    return sum;
  };
  auto occluded_cost = [&](int g, const DisparityPlane& dp, const match::RightSpan& h, long* px) {
    double sum = 0;
    *px = 0;
    for (int r : merged.group_regions[g]) {
      sum += seg.regions[r].area_px *
             match::RegionPlaneCostNotOccluded(left, right, seg, r, dp, h, comparison_step(r));
      *px += seg.regions[r].area_px;
    }
    return sum;
  };
  const int radius = o.occluder_radius_px;
  for (int g = 0; g < ng; ++g) {
    if (merged.group_fixed[g] || level[g] || pts[g].size() < 4) continue;
    const auto current = PlaneFromDisparityPlane(merged.group_plane[g], calib);
    if (!current) continue;
    long px = 0;
    if (seen_along_line(spread[g])) {
      std::vector<Choice> choices = choose(g, pts[g], *current, {});
      if (!contacts[g].empty() && !choices.empty()) {
        double best_rms = std::numeric_limits<double>::infinity();
        for (const Choice& c : choices) best_rms = std::min(best_rms, contact_rms(g, c.plane));
        const double limit = std::max(o.max_contact_rms_px, 2 * best_rms);
        std::erase_if(choices,
                      [&](const Choice& c) { return !(contact_rms(g, c.plane) <= limit); });
      }
      // Enough contacts measure the turn about the line themselves: the plane through the line
      // that fits them best replaces a choice that leaves them clearly off (and no choice).
      if (static_cast<int>(contacts[g].size()) >= o.contact_fit_min_points) {
        if (const auto through = plane_through_line_fitting_contacts(g)) {
          const double rms = contact_rms(g, *through);
          const double choice_rms = choices.empty() ? kInf : contact_rms(g, choices.front().plane);
          if (rms <= o.max_contact_rms_px && choice_rms > o.contact_fit_min_rms_px &&
              choice_rms > o.contact_fit_factor * rms) {
            choices.insert(choices.begin(),
                           Choice{*through, OrientationSource::kContact, -1, 0, false});
          }
        }
      }
      if (choices.empty()) continue;
      const Choice* choice = &choices.front();
      const double before = group_cost(g, merged.group_plane[g], &px);
      const double after = group_cost(g, choice->plane, &px);
      if (!(px > 0) || !std::isfinite(after) ||
          !(after <= o.max_cost_factor * before + o.cost_slack * px)) {
        continue;
      }
      out.group_plane[g] = choice->plane;
      out.group_cost[g] = after / static_cast<double>(px);
      out.source[g] = choice->source;
      out.reference_group[g] = choice->reference;
      continue;
    }
    if (radius <= 0) continue;
    // Seen along two lines, one of them a neighbour's edge: the plane through both may be the
    // group's own edge joined to the edge of the surface in front of it. The neighbours whose
    // plane explains some of the group's points near their pixels, and those points.
    std::vector<int> near_group(pts[g].size(), -1);
    std::vector<int> neighbours;
    for (std::size_t k = 0; k < pts[g].size(); ++k) {
      const fit::DisparityPoint& p = pts[g][k];
      const int x0 = static_cast<int>(p.x_px), y0 = static_cast<int>(p.y_px);
      for (int y = std::max(0, y0 - radius);
           y <= std::min(seg.labels.rows - 1, y0 + radius) && near_group[k] < 0; ++y) {
        for (int x = std::max(0, x0 - radius); x <= std::min(seg.labels.cols - 1, x0 + radius);
             ++x) {
          const int l = seg.labels(y, x);
          if (l < 0) continue;
          const int h = merged.group_of_region[l];
          // (Not the given ground: what meets it is the ground contacts' business.)
          if (h < 0 || h == g || merged.group_fixed[h]) continue;
          if (std::abs(merged.group_plane[h].At(p.x_px, p.y_px) - p.disparity_px) >
              o.occluder_tolerance_px) {
            continue;
          }
          near_group[k] = h;
          if (std::find(neighbours.begin(), neighbours.end(), h) == neighbours.end()) {
            neighbours.push_back(h);
          }
          break;
        }
      }
    }
    std::sort(neighbours.begin(), neighbours.end());
    // A candidate must keep the group's pixels within occluder_max_depth_ratio times the depth
    // of its farthest point: turned about a far line, a plane reaches infinity within its box.
    double dmin = std::numeric_limits<double>::infinity();
    for (const auto& q : pts[g]) dmin = std::min(dmin, q.disparity_px);
    auto within_reach = [&](const DisparityPlane& dp) {
      for (int r : merged.group_regions[g]) {
        const cv::Rect b = seg.regions[r].bbox;
        for (const cv::Point c :
             {b.tl(), b.br(), cv::Point(b.x, b.y + b.height), cv::Point(b.x + b.width, b.y)}) {
          if (!(dp.At(c.x, c.y) + calib.doffs_px >=
                (dmin + calib.doffs_px) / o.occluder_max_depth_ratio)) {
            return false;
          }
        }
      }
      return true;
    };
    double best_after = std::numeric_limits<double>::infinity();
    for (int h : neighbours) {
      std::vector<fit::DisparityPoint> rest, edge;
      for (std::size_t k = 0; k < pts[g].size(); ++k) {
        (near_group[k] == h ? edge : rest).push_back(pts[g][k]);
      }
      if (static_cast<int>(edge.size()) < o.min_occluder_points) continue;
      // The group's own line: the points away from the neighbour, but for a few stragglers
      // (corners the neighbour's plane explains less well).
      {
        std::vector<fit::DisparityPoint> kept =
            OnMainLine(rest, 2 * o.max_spread_px, o.occluder_tolerance_px);
        if (kept.size() >= (1 - o.occluder_max_straggler_share) * rest.size()) {
          rest = std::move(kept);
        }
      }
      const auto rs = fit::SpreadOf(rest, {}, false);
      if (!seen_along_line(rs)) continue;
      // Of the candidates, the one that explains the pixels best, when clearly better than the
      // fit (both costs without the pixels each plane hides behind the neighbour in the right
      // view).
      const std::vector<Choice> choices = choose(g, rest, *current, edge);
      if (choices.empty()) continue;
      const match::RightSpan span =
          match::RightImageSpan(seg, merged.group_regions[h], merged.group_plane[h]);
      const double before = occluded_cost(g, merged.group_plane[g], span, &px);
      const bool t_junction =
          o.occluder_t_junction &&
          ContourRunsOnPastAnEnd(seg.labels, merged.group_of_region, g, h, edge);
      for (const Choice& choice : choices) {
        if (!within_reach(choice.plane)) continue;
        const double after = occluded_cost(g, choice.plane, span, &px);
        // With the neighbour's contour running on past the group's edge, the image says which is
        // in front: a candidate that puts it in front need only explain the pixels about as well.
        const double limit = t_junction && choice.edge_in_front
                                 ? o.max_cost_factor * before + o.cost_slack * px
                                 : o.occluder_cost_factor * before;
        if (!(px > 0) || !std::isfinite(after) || !(after <= limit) || !(after < best_after)) {
          continue;
        }
        best_after = after;
        out.group_plane[g] = choice.plane;
        out.group_cost[g] = group_cost(g, choice.plane, &px) / static_cast<double>(px);
        out.source[g] = choice.source;
        out.reference_group[g] = choice.reference;
      }
    }
  }
  // Gravity snap: a group measured in two directions whose normal is within gravity_snap_deg of
  // vertical or horizontal takes the least-squares plane of that exact orientation when its
  // points do not contradict it. m = n / offset maps linearly to (a, b, c + doffs), so a
  // constrained orientation is a linear subspace of the disparity plane's parameters: vertical
  // normals span two dimensions (the offset and the azimuth stay free), the horizontal one.
  // Without a ground plane, the largest well-constrained group, when it covers support_min_share
  // of the image, stands in for gravity: parallel and perpendicular to it.
  int support = -1;
  if (!up_in_cam && o.support_min_share > 0) {
    double largest = 0;
    for (const Reference& ref : refs) {
      if (ref.area_px > largest) support = ref.group, largest = ref.area_px;
    }
    if (largest < o.support_min_share * static_cast<double>(seg.labels.total())) support = -1;
  }
  std::optional<Eigen::Vector3d> snap_up = up_in_cam;
  if (support >= 0) {
    if (const auto p = PlaneFromDisparityPlane(merged.group_plane[support], calib)) {
      snap_up = p->normal.normalized();
    }
  }
  if (snap_up && o.gravity_snap_deg > 0) {
    const Eigen::Vector3d& axis = *snap_up;  // gravity, or the support's normal
    // The map m -> (a, b, c + doffs), column by column: ToDisparityPlane of unit m.
    Eigen::Matrix3d lin;
    for (int i = 0; i < 3; ++i) {
      Plane unit;
      unit.normal = Eigen::Vector3d::Unit(i);
      unit.offset_m = 1;
      const DisparityPlane dp = *ToDisparityPlane(unit, calib);
      lin.col(i) = Eigen::Vector3d(dp.a, dp.b, dp.c + calib.doffs_px);
    }
    // Weighted least squares (the fits' tickets) of group g's d + doffs over (a, b, c + doffs) =
    // lin * basis * phi.
    auto solve = [&](int g, const Eigen::MatrixXd& dirs) -> std::optional<DisparityPlane> {
      const Eigen::Index k = dirs.cols();
      Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(k, k);
      Eigen::VectorXd atb = Eigen::VectorXd::Zero(k);
      for (const auto& q : pts[g]) {
        const Eigen::VectorXd row = (Eigen::RowVector3d(q.x_px, q.y_px, 1.0) * dirs).transpose();
        ata += q.weight * row * row.transpose();
        atb += q.weight * row * (q.disparity_px + calib.doffs_px);
      }
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(ata);
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return std::nullopt;
      const Eigen::Vector3d theta = dirs * ldlt.solve(atb);
      if (!theta.allFinite()) return std::nullopt;
      return DisparityPlane{theta.x(), theta.y(), theta.z() - calib.doffs_px};
    };
    // Takes `snapped` for group g when its points and pixels allow it, against its measured
    // plane (one budget for both snaps).
    auto take = [&](int g, const DisparityPlane& snapped, OrientationSource source, int reference) {
      const DisparityPlane& fitted = merged.group_plane[g];
      const double sigma2 = NoiseVariance(pts[g], fitted, o.min_sigma_px);
      if (CappedChi2(pts[g], snapped, sigma2, o.max_point_chi2) -
              CappedChi2(pts[g], fitted, sigma2, o.max_point_chi2) >
          std::max(o.gravity_snap_max_chi2,
                   o.gravity_snap_chi2_per_point * static_cast<double>(pts[g].size()))) {
        return;
      }
      long px = 0;
      const double before = sampled_cost(g, fitted, &px);
      const double after = sampled_cost(g, snapped, &px);
      if (!(px > 0) || !std::isfinite(after) ||
          !(after <= o.max_cost_factor * before + o.cost_slack * px)) {
        return;
      }
      out.group_plane[g] = snapped;
      out.group_cost[g] = after / static_cast<double>(px);
      out.source[g] = source;
      out.reference_group[g] = reference;
    };
    const double snap_sin = std::sin(o.gravity_snap_deg * kDeg);
    for (int g = 0; g < ng; ++g) {
      if (merged.group_fixed[g] || g == support || out.source[g] != OrientationSource::kMeasured) {
        continue;
      }
      // (At least 4 points: their noise about a plane has n - 3 degrees of freedom.)
      if (static_cast<int>(pts[g].size()) < std::max(o.min_reference_points, 4) ||
          seen_along_line(spread[g])) {
        continue;
      }
      const auto current = PlaneFromDisparityPlane(out.group_plane[g], calib);
      if (!current) continue;
      const double along_up = current->normal.dot(axis);
      Eigen::MatrixXd basis;  // columns: the allowed directions of m
      const bool upright = std::abs(along_up) < snap_sin;
      if (upright) {
        const Eigen::Vector3d e1 = (current->normal - along_up * axis).normalized();
        basis.resize(3, 2);
        basis.col(0) = e1;
        basis.col(1) = axis.cross(e1).normalized();
      } else if (std::abs(along_up) > std::sqrt(1 - snap_sin * snap_sin)) {
        basis = axis;
      } else {
        continue;
      }
      const auto snapped = solve(g, lin * basis);
      if (!snapped) continue;
      const auto snapped_plane = PlaneFromDisparityPlane(*snapped, calib);
      if (!snapped_plane ||
          snapped_plane->normal.dot(current->normal) < std::cos(o.gravity_snap_deg * kDeg)) {
        continue;
      }
      if (support < 0) {
        take(g, *snapped, OrientationSource::kGravity, -1);
      } else {
        take(g, *snapped,
             upright ? OrientationSource::kPerpendicular : OrientationSource::kParallel, support);
      }
    }
    // Manhattan azimuth: a vertical group within manhattan_snap_deg of parallel or perpendicular
    // to the largest vertical reference (walls meet at right angles; cabinets and doors stand
    // along them) takes that azimuth too, under the same tests (its offset refitted).
    if (o.manhattan_snap_deg > 0 && up_in_cam) {
      int wall = -1;
      double wall_area = 0;
      Eigen::Vector3d wall_normal = Eigen::Vector3d::Zero();
      for (const Reference& ref : refs) {
        if (merged.group_fixed[ref.group] || ref.area_px <= wall_area) continue;
        const auto p = PlaneFromDisparityPlane(out.group_plane[ref.group], calib);
        if (!p || std::abs(p->normal.dot(up)) > 1e-6) continue;  // vertical (snapped) only
        wall = ref.group, wall_area = ref.area_px, wall_normal = p->normal;
      }
      const double near_cos = std::cos(o.manhattan_snap_deg * kDeg);
      const Eigen::Vector3d perp = up.cross(wall_normal).normalized();
      for (int g = 0; g < ng && wall >= 0; ++g) {
        if (g == wall || out.source[g] != OrientationSource::kGravity) continue;
        const auto current = PlaneFromDisparityPlane(out.group_plane[g], calib);
        if (!current || std::abs(current->normal.dot(up)) > 1e-6) continue;
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        OrientationSource source = OrientationSource::kParallel;
        if (std::abs(current->normal.dot(wall_normal)) >= near_cos) {
          n = wall_normal;
        } else if (std::abs(current->normal.dot(perp)) >= near_cos) {
          n = perp;
          source = OrientationSource::kPerpendicular;
        } else {
          continue;
        }
        const auto snapped = solve(g, lin * n);
        if (snapped) take(g, *snapped, source, wall);
      }
    }
  }
  return out;
}

}  // namespace stereoplanes::merge
