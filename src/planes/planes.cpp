#include "stereoplanes/planes/planes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/fit/ground.h"

namespace stereoplanes::planes {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

cv::Mat3b AsBgr(const cv::Mat& img) {
  if (img.channels() == 3) return img;
  cv::Mat3b out;
  cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
  return out;
}

// Groups of fewer than `min_px` pixels join the adjacent group of at least `min_px` whose plane
// (group_plane) explains their pixels best: the least area-weighted mean cost of their regions
// under it, at most `max_cost`. Groups that none explains are left as they are. Small groups
// are visited in order (they join large ones only, so the order does not matter).
void JoinSmallGroups(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                     const std::vector<DisparityPlane>& group_plane, int min_px, double max_cost,
                     int step, merge::MergeResult& merged) {
  const std::size_t groups = merged.group_regions.size();
  std::vector<long> px(groups, 0);
  for (std::size_t g = 0; g < groups; ++g) {
    for (int r : merged.group_regions[g]) px[g] += seg.regions[r].area_px;
  }
  std::vector<int> join(groups, -1);
  for (std::size_t g = 0; g < groups; ++g) {
    if (px[g] >= min_px || px[g] == 0) continue;
    std::vector<int> targets;
    for (int r : merged.group_regions[g]) {
      for (int nb : seg.Neighbours(r)) {
        const int t = merged.group_of_region[nb];
        if (t >= 0 && px[t] >= min_px) targets.push_back(t);
      }
    }
    std::sort(targets.begin(), targets.end());
    targets.erase(std::unique(targets.begin(), targets.end()), targets.end());
    double best = max_cost;
    for (int t : targets) {
      double sum = 0;
      for (int r : merged.group_regions[g]) {
        sum += seg.regions[r].area_px *
               match::RegionPlaneCost(left, right, seg, r, group_plane[t], step);
      }
      const double c = sum / static_cast<double>(px[g]);
      if (c <= best) {
        best = c;
        join[g] = t;
      }
    }
  }
  for (std::size_t g = 0; g < groups; ++g) {
    const int t = join[g];
    if (t < 0) continue;
    for (int r : merged.group_regions[g]) merged.group_of_region[r] = t;
    std::vector<int>& into = merged.group_regions[t];
    into.insert(into.end(), merged.group_regions[g].begin(), merged.group_regions[g].end());
    std::sort(into.begin(), into.end());
    merged.group_regions[g].clear();
  }
}

}  // namespace

void PlanesOptions::Check() const {
  segment.Check();
  boundary.Check();
  match.Check();
  fit.Check();
  split.Check();
  merge.Check();
  refine.Check();
  line_prior.Check();
  detail.Check();
  plane_choice.Check();
  CheckOption(plane_choice_reach >= 0, "PlanesOptions.plane_choice_reach", plane_choice_reach,
              "must be >= 0");
  CheckOption(detail_max_relative_offset > 0 && detail_max_relative_offset <= 1,
              "PlanesOptions.detail_max_relative_offset", detail_max_relative_offset,
              "must be in (0, 1]");
  scene.Check();
  ground_estimate.Check();
  ground_check.Check();
  CheckOption(std::isfinite(ground_contact_max_front_px) && ground_contact_max_front_px >= 0,
              "PlanesOptions.ground_contact_max_front_px", ground_contact_max_front_px,
              "must be >= 0");
  CheckOption(std::isfinite(ground_contact_radius_px) && ground_contact_radius_px >= 0,
              "PlanesOptions.ground_contact_radius_px", ground_contact_radius_px, "must be >= 0");
  CheckOption(min_plane_px >= 1, "PlanesOptions.min_plane_px", min_plane_px, "must be >= 1");
  CheckOption(std::isfinite(normal_sigma_min_match_px) && normal_sigma_min_match_px >= 0,
              "PlanesOptions.normal_sigma_min_match_px", normal_sigma_min_match_px,
              "must be finite and >= 0");
  CheckOption(std::isfinite(normal_sigma_min_contact_px) && normal_sigma_min_contact_px >= 0,
              "PlanesOptions.normal_sigma_min_contact_px", normal_sigma_min_contact_px,
              "must be finite and >= 0");
  CheckOption(std::isfinite(min_plane_disparity_px) && min_plane_disparity_px >= 0,
              "PlanesOptions.min_plane_disparity_px", min_plane_disparity_px, "must be >= 0");
  ownership.Check();
  silhouette.Check();
  CheckOption(std::isfinite(right_view_tolerance_px) && right_view_tolerance_px >= 0,
              "PlanesOptions.right_view_tolerance_px", right_view_tolerance_px, "must be >= 0");
  CheckOption(ground_contact_weight >= 0, "PlanesOptions.ground_contact_weight",
              ground_contact_weight, "must be >= 0");
  CheckOption(ground_contact_step_px >= 1, "PlanesOptions.ground_contact_step_px",
              ground_contact_step_px, "must be >= 1");
  CheckOption(std::isfinite(ground_contact_edge_contrast) && ground_contact_edge_contrast >= 0,
              "PlanesOptions.ground_contact_edge_contrast", ground_contact_edge_contrast,
              "must be >= 0");
  CheckOption(
      std::isfinite(ground_contact_max_edge_shift_px) && ground_contact_max_edge_shift_px >= 0,
      "PlanesOptions.ground_contact_max_edge_shift_px", ground_contact_max_edge_shift_px,
      "must be >= 0");
  CheckOption(
      std::isfinite(ground_contact_peak_agreement_px) && ground_contact_peak_agreement_px >= 0,
      "PlanesOptions.ground_contact_peak_agreement_px", ground_contact_peak_agreement_px,
      "must be finite and >= 0");
  CheckOption(rematch_passes >= 0 && rematch_passes <= 5, "PlanesOptions.rematch_passes",
              rematch_passes, "must be in [0, 5]");
  CheckOption(fit_range_margin_px >= 0, "PlanesOptions.fit_range_margin_px", fit_range_margin_px,
              "must be >= 0");
  CheckOption(max_extrapolation_depth_ratio == 0 || max_extrapolation_depth_ratio >= 1,
              "PlanesOptions.max_extrapolation_depth_ratio", max_extrapolation_depth_ratio,
              "must be 0 (no limit) or >= 1");
  CheckOption(min_image_stddev >= 0, "PlanesOptions.min_image_stddev", min_image_stddev,
              "must be >= 0");
}

Plane GroundPlaneFromAttitude(double height_m, double pitch_deg, double roll_deg) {
  if (!(height_m > 0) || !std::isfinite(height_m)) {
    ThrowInvalidArgument("ground: camera height " + std::to_string(height_m) + " m must be > 0");
  }
  const double k = std::numbers::pi / 180.0;
  const Eigen::Vector3d up =
      Eigen::AngleAxisd(roll_deg * k, Eigen::Vector3d::UnitZ()) *
      (Eigen::AngleAxisd(pitch_deg * k, Eigen::Vector3d::UnitX()) * Eigen::Vector3d(0, -1, 0));
  Plane p;
  p.normal = up.normalized();
  p.offset_m = height_m;
  return p;
}

PlanesResult EstimatePlanes(const PlanesInput& in, const PlanesOptions& o) {
  o.Check();
  in.calibration.Check("calibration");
  if (in.left.empty() || in.right.empty()) ThrowBadInput("planes: an input image is empty");
  if (in.left.size() != in.right.size()) {
    ThrowBadInput("planes: the images differ in size (" + std::to_string(in.left.cols) + "x" +
                  std::to_string(in.left.rows) + " and " + std::to_string(in.right.cols) + "x" +
                  std::to_string(in.right.rows) + ")");
  }
  if (in.left.type() != in.right.type() || in.left.depth() != CV_8U) {
    ThrowBadInput("planes: the images must both be 8-bit, grey or colour alike");
  }
  // A uniform (e.g. all-black) image has nothing to match: bad input, not an empty scene.
  cv::Scalar mean, stddev;
  cv::meanStdDev(in.left, mean, stddev);
  if (stddev[0] + stddev[1] + stddev[2] < o.min_image_stddev) {
    ThrowBadInput("planes: the left image is uniform (no structure to match)");
  }
  if (cv::norm(in.left, in.right, cv::NORM_INF) == 0) {
    ThrowBadInput(
        "planes: the left and right images are identical (no disparity to measure: the same "
        "image given twice?)");
  }
  PlanesResult res;
  Stopwatch clock(res.timings);
  const cv::Mat3b left = AsBgr(in.left);
  cv::Mat3b right = AsBgr(in.right);
  const StereoCalibration& calib = in.calibration;

  res.segmentation = segment::SegmentImage(left, o.segment);
  clock.Lap("segment");
  const Segmentation& seg = res.segmentation;  // splits replace it (stage 5b)
  int n = static_cast<int>(seg.regions.size());
  res.boundaries = boundary::ExtractBoundaries(seg, o.boundary);
  clock.Lap("boundary");

  // Planes keep their disparities near the searched range over their regions.
  fit::FitOptions fo = o.fit;
  const double margin = o.fit_range_margin_px;
  fo.min_disparity_px = std::max(fo.min_disparity_px, o.match.min_disparity_px - margin);
  fo.max_disparity_px = std::min(fo.max_disparity_px, o.match.max_disparity_px + margin);
  std::vector<merge::RegionHypothesis> hyp(n);
  std::vector<std::vector<fit::DisparityPoint>> points(n);  // the matches
  std::vector<std::optional<DisparityPlane>> first(n);
  // Ground contacts: points of the fits (with the matches), not matches.
  std::vector<std::vector<fit::DisparityPoint>> contact(n);
  // Per contact of the last find_contacts: whether its edge was found in the image.
  std::vector<std::vector<bool>> contact_found(n);
  // The contacts of a region seen along one line, out of its fits: those with a found edge.
  std::vector<std::vector<fit::DisparityPoint>> line_contact(n);
  // The camera-frame normal of a region gravity split off as level (stage 5b): its fits place
  // that orientation and do not turn it.
  std::vector<std::optional<Eigen::Vector3d>> level_normal(n);
  std::optional<Plane> ground_cam = in.ground_in_cam;
  std::optional<DisparityPlane> ground;
  // Region r's reliable matches as fit points, weighted by their tickets.
  auto reliable_points = [&](int r, const std::vector<match::PointMatch>& matches) {
    std::vector<fit::DisparityPoint> pts;
    for (int i = res.boundaries.first_point[r]; i < res.boundaries.first_point[r + 1]; ++i) {
      const match::PointMatch& m = matches[i];
      if (!m.reliable) continue;
      const cv::Point p = res.boundaries.points[i].px;
      pts.push_back({static_cast<double>(p.x), static_cast<double>(p.y), m.disparity_px,
                     fit::Tickets(m.confidence, o.fit.max_tickets)});
    }
    return pts;
  };
  auto with_contact = [&](int r, const std::vector<fit::DisparityPoint>& pts) {
    std::vector<fit::DisparityPoint> all = pts;
    all.insert(all.end(), contact[r].begin(), contact[r].end());
    return all;
  };
  // Region r's plane without the points past its right silhouette (PlanesOptions::silhouette),
  // the neighbours read from `planes`: `pts` (its matches) and `plane` updated when it applies.
  auto refit_past_silhouette = [&](int r, std::vector<fit::DisparityPoint>& pts,
                                   DisparityPlane& plane,
                                   const std::vector<std::optional<DisparityPlane>>& planes) {
    if (!o.silhouette.enabled) return;
    const fit::SilhouetteRefit s = fit::RefitWithoutPointsPastRightSilhouette(
        with_contact(r, pts), pts.size(), r, plane, seg.labels, seg.regions[r].bbox, planes, left,
        right, calib, fo, static_cast<std::uint64_t>(r), o.silhouette);
    if (!s.applied) return;
    std::vector<fit::DisparityPoint> kept;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      if (s.keep[k]) kept.push_back(pts[k]);
    }
    pts = std::move(kept);
    plane = s.plane;
  };
  // Slanted re-matching: the selected regions' points matched again along their first planes,
  // then the planes refitted on them (kept only when the refit succeeds). Regions are
  // independent: a subset now and the rest later is the same as all at once.
  auto rematch = [&](const std::vector<bool>& select) {
    for (int pass = 0; pass < o.rematch_passes; ++pass) {
      const std::vector<std::optional<DisparityPlane>> before = first;  // the neighbours'
      std::vector<std::optional<DisparityPlane>> own = before;
      for (int r = 0; r < n; ++r) {
        if (res.ground_regions[r] || !select[r]) own[r].reset();
      }
      const std::vector<match::PointMatch> again =
          match::RematchAlongPlanes(left, right, seg, res.boundaries, own, o.match);
      for (int r = 0; r < n; ++r) {
        if (!own[r]) continue;
        std::vector<fit::DisparityPoint> pts = reliable_points(r, again);
        fit::PlaneFit f =
            level_normal[r]
                ? fit::FitPlaneOfOrientation(pts, *level_normal[r], calib, fo)
                : fit::FitDisparityPlane(with_contact(r, pts), fo, static_cast<std::uint64_t>(r));
        if (!f.success) continue;
        if (!level_normal[r]) refit_past_silhouette(r, pts, f.plane, before);
        first[r] = f.plane;
        points[r] = std::move(pts);
      }
    }
  };
  // Region r's first plane from its matches (and ground contacts).
  auto fit_region = [&](int r) {
    points[r].clear();
    first[r].reset();
    if (res.ground_regions[r]) {
      first[r] = *ground;
      return;
    }
    points[r] = reliable_points(r, res.matches);
    // A region seen along one line of its own keeps to the line prior's orientations; those of
    // its ground contacts whose edge was found in the image only rule some out.
    line_contact[r].clear();
    if (fit::SpreadOf(points[r], {}, false).across_px < o.line_prior.max_spread_px) {
      SP_CHECK(contact_found[r].size() == contact[r].size());
      for (std::size_t k = 0; k < contact[r].size(); ++k) {
        if (contact_found[r][k]) line_contact[r].push_back(contact[r][k]);
      }
      contact[r].clear();
    }
    const fit::PlaneFit f =
        fit::FitDisparityPlane(with_contact(r, points[r]), fo, static_cast<std::uint64_t>(r));
    if (f.success) first[r] = f.plane;
  };
  // Ground contacts of every region under the ground known so far.
  auto find_contacts = [&]() {
    std::vector<std::vector<fit::DisparityPoint>> out(n);
    contact_found.assign(n, {});
    if (!ground || !(o.ground_contact_weight > 0)) return out;
    std::vector<cv::Rect> boxes(n);
    for (int r = 0; r < n; ++r) boxes[r] = seg.regions[r].bbox;
    std::vector<std::vector<bool>> found;
    out = fit::GroundContactPoints(
        seg.labels, boxes, res.ground_regions, *ground, o.ground_contact_weight,
        o.ground_contact_step_px, o.ground_contact_edge_contrast > 0 ? cv::Mat(left) : cv::Mat(),
        o.ground_contact_edge_contrast, o.ground_contact_max_edge_shift_px, &found,
        o.ground_contact_peak_agreement_px);
    if (o.ground_contact_max_front_px > 0) {
      for (int r = 0; r < n; ++r) {
        if (out[r].empty()) continue;
        std::vector<bool> kept;
        out[r] = fit::ContactsNotContradicted(
            out[r], reliable_points(r, res.matches), r, seg.labels, res.ground_regions,
            o.ground_contact_radius_px, o.ground_contact_max_front_px, &kept);
        std::vector<bool> kept_found;
        for (std::size_t k = 0; k < kept.size(); ++k) {
          if (kept[k]) kept_found.push_back(found[r][k]);
        }
        found[r] = std::move(kept_found);
      }
    }
    contact_found = std::move(found);
    return out;
  };
  // Stage 5b: regions with a second surface beside their first plane are split; the parts get
  // their boundaries, ground contacts and planes anew (the other regions' depend on their own
  // pixels only and stay). Returns whether any region was split.
  auto split_regions = [&]() {
    cv::Mat1i labels = seg.labels.clone();
    std::vector<int> changed;
    // The parts gravity split off: their first plane is the level one, not a fit of the few
    // matches their old region left them (a line, and whatever strayed onto it).
    std::vector<std::pair<int, DisparityPlane>> level_parts;
    const int n_before = n;
    // Undoes a split: the part's pixels (label `part`, inside `box`) back to region r.
    auto give_back = [&](const cv::Rect& box, int part, int r) {
      for (int y = box.y; y < box.br().y; ++y) {
        for (int x = box.x; x < box.br().x; ++x) {
          if (labels(y, x) == part) labels(y, x) = r;
        }
      }
    };
    const double upright_sin = std::sin(o.split.level_split_max_tilt_deg * std::numbers::pi / 180);
    // Region r's level plane from all its matches off its first plane (SplitOptions::
    // level_from_unreliable), split off by the pixels; whether it was.
    auto split_level_by_all_matches = [&](int r, int new_label) {
      const auto first_cam = PlaneFromDisparityPlane(*first[r], calib);
      if (!first_cam || !(std::abs(first_cam->normal.dot(ground_cam->normal)) <= upright_sin)) {
        return false;
      }
      std::vector<fit::DisparityPoint> off;
      std::vector<cv::Point> first_seeds;
      for (int i = res.boundaries.first_point[r]; i < res.boundaries.first_point[r + 1]; ++i) {
        const match::PointMatch& m = res.matches[i];
        const boundary::InterestPoint& ip = res.boundaries.points[i];
        if (ip.on_border || !(m.confidence < 1) || !std::isfinite(m.disparity_px)) continue;
        const double gap = std::abs(m.disparity_px - first[r]->At(ip.px.x, ip.px.y));
        if (m.reliable && gap <= fo.inlier_threshold_px) first_seeds.push_back(ip.px);
        if (gap < o.split.min_gap_px) continue;
        off.push_back(
            {static_cast<double>(ip.px.x), static_cast<double>(ip.px.y), m.disparity_px, 1.0});
      }
      if (static_cast<int>(off.size()) < o.split.level_unreliable_min_points) return false;
      // The level plane most of them agree on: each point's (either side of the camera), its
      // inliers counted; then the least-squares level plane of the best one's inliers.
      const double doffs = calib.doffs_px;
      std::optional<DisparityPlane> best;
      int best_count = 0;
      for (const Eigen::Vector3d& side :
           {Eigen::Vector3d(ground_cam->normal), Eigen::Vector3d(-ground_cam->normal)}) {
        Plane unit;
        unit.normal = side;
        unit.offset_m = 1;
        const std::optional<DisparityPlane> g = ToDisparityPlane(unit, calib);
        if (!g) continue;
        // Per point, d + doffs = scale * gs: gs is the plane at a unit offset, without doffs.
        std::vector<double> gs(off.size());
        for (std::size_t k = 0; k < off.size(); ++k) {
          gs[k] = g->At(off[k].x_px, off[k].y_px) + doffs;
        }
        for (std::size_t k = 0; k < off.size(); ++k) {
          if (!(gs[k] > 0)) continue;
          const double scale = (off[k].disparity_px + doffs) / gs[k];
          int count = 0;
          for (std::size_t j = 0; j < off.size(); ++j) {
            count += gs[j] > 0 && std::abs(off[j].disparity_px + doffs - scale * gs[j]) <=
                                      fo.inlier_threshold_px;
          }
          if (count > best_count) {
            best_count = count;
            best = DisparityPlane{scale * g->a, scale * g->b, scale * (g->c + doffs) - doffs};
          }
        }
      }
      if (!best || best_count < o.split.level_unreliable_min_points) return false;
      std::vector<fit::DisparityPoint> agree;
      for (const fit::DisparityPoint& q : off) {
        if (std::abs(q.disparity_px - best->At(q.x_px, q.y_px)) <= fo.inlier_threshold_px) {
          agree.push_back(q);
        }
      }
      const auto best_cam = PlaneFromDisparityPlane(*best, calib);
      if (!best_cam) return false;
      const fit::PlaneFit f = fit::FitPlaneOfOrientation(agree, best_cam->normal, calib, fo);
      if (!f.success) return false;
      std::vector<cv::Point> level_seeds;
      for (std::size_t k = 0; k < agree.size(); ++k) {
        if (f.is_inlier[k]) {
          level_seeds.emplace_back(static_cast<int>(agree[k].x_px),
                                   static_cast<int>(agree[k].y_px));
        }
      }
      // Points along the edge of a neighbour whose plane is that level plane are its crease or
      // edge, not a surface of this region (a wall's top edge under the ceiling's plane).
      const int reach = o.split.level_unreliable_neighbour_radius_px;
      for (const int q : seg.Neighbours(r)) {
        if (q >= static_cast<int>(first.size()) || !first[q]) continue;
        int shared = 0;
        for (const cv::Point& p : level_seeds) {
          if (!(std::abs(f.plane.At(p.x, p.y) - first[q]->At(p.x, p.y)) <=
                fo.inlier_threshold_px)) {
            continue;
          }
          bool beside = false;
          for (int y = std::max(p.y - reach, 0);
               y <= std::min(p.y + reach, seg.labels.rows - 1) && !beside; ++y) {
            for (int x = std::max(p.x - reach, 0);
                 x <= std::min(p.x + reach, seg.labels.cols - 1) && !beside; ++x) {
              beside = seg.labels(y, x) == q;
            }
          }
          shared += beside;
        }
        if (2 * shared > static_cast<int>(level_seeds.size())) return false;
      }
      const cv::Rect box = seg.regions[r].bbox;
      // Undecided pixels to the part of the nearest decided pixel or seed: the upright plane's
      // inliers may be two legs, whose hull holds the underside between them.
      fit::SplitOptions by_path = o.split;
      by_path.first_hull = false;
      by_path.rest_to_second = false;
      if (fit::SplitRegion(labels, box, r, new_label, left, right, *first[r], {f.plane},
                           first_seeds, level_seeds, by_path) == 0) {
        return false;
      }
      // No crease or step test (AreTwoSurfaces): no bias of one surface's points makes an upright
      // and a level plane, the pixels decided the cut, and the upright plane may be off where the
      // parts meet (two legs' plane). Instead the level plane must explain its part about as
      // well as the region's plane explains the rest.
      if (!(fit::MeanPixelCost(labels, box, new_label, left, right, f.plane) <=
            o.split.level_unreliable_max_cost_ratio *
                fit::MeanPixelCost(labels, box, r, left, right, *first[r]))) {
        give_back(box, new_label, r);
        return false;
      }
      level_parts.emplace_back(new_label, f.plane);
      return true;
    };
    for (int r = 0; r < n_before; ++r) {
      if (res.ground_regions[r] || !first[r]) continue;
      if (ground_cam && o.split.level_split && o.split.level_from_unreliable) {
        const int new_label = n_before + static_cast<int>(changed.size()) / 2;
        if (split_level_by_all_matches(r, new_label)) {
          changed.push_back(r);
          changed.push_back(new_label);
          continue;
        }
      }
      auto second =
          fit::FindSecondSurface(points[r], *first[r], fo, o.split, static_cast<std::uint64_t>(r));
      // Else, with gravity, a level one the region's extrapolated plane hid.
      bool level_only = false;
      if (!second && ground_cam && o.split.level_split) {
        fit::SplitOptions near_support = o.split;
        near_support.front_margin_px = o.split.level_split_front_margin_px;
        near_support.min_points = o.split.level_split_min_points;
        second = fit::FindSecondSurface(points[r], *first[r], fo, near_support,
                                        static_cast<std::uint64_t>(r));
        if (second && second->first_plane) second.reset();  // not two faces standing on it
        level_only = second.has_value();
      }
      if (!second) continue;
      std::vector<cv::Point> seeds[2];
      for (std::size_t k = 0; k < points[r].size(); ++k) {
        const cv::Point p(static_cast<int>(points[r][k].x_px), static_cast<int>(points[r][k].y_px));
        if (second->first_inlier[k]) seeds[0].push_back(p);
        if (second->second_inlier[k]) seeds[1].push_back(p);
      }
      const int new_label = n_before + static_cast<int>(changed.size()) / 2;
      // A second surface seen along one line may also be level or upright through it.
      std::vector<DisparityPlane> candidates{second->plane};
      std::optional<DisparityPlane> level;  // the level one, when the first is upright
      if (ground_cam) {
        std::vector<fit::DisparityPoint> inliers;
        for (std::size_t k = 0; k < points[r].size(); ++k) {
          if (second->second_inlier[k]) inliers.push_back(points[r][k]);
        }
        const Eigen::Vector3d& up = ground_cam->normal;
        const auto first_cam =
            PlaneFromDisparityPlane(second->first_plane.value_or(*first[r]), calib);
        const bool first_upright =
            first_cam && std::abs(first_cam->normal.dot(up)) <=
                             std::sin(o.split.level_split_max_tilt_deg * std::numbers::pi / 180);
        for (const DisparityPlane& p : fit::GravityPlanesThroughLine(
                 inliers, second->plane, calib, up, o.line_prior.max_spread_px)) {
          candidates.push_back(p);
          // (GravityPlanesThroughLine's level plane has the normal `up` itself: 1 mrad tells
          // it from the upright one.)
          const auto p_cam = PlaneFromDisparityPlane(p, calib);
          if (first_upright && o.split.level_split && p_cam &&
              std::abs(p_cam->normal.dot(up)) > std::cos(1e-3)) {
            level = p;
          }
        }
        // Points over a band rather than along one line: the level plane that fits them, when
        // their own plane is near level.
        const auto second_cam = PlaneFromDisparityPlane(second->plane, calib);
        if (!level && first_upright && o.split.level_split && second_cam &&
            std::abs(second_cam->normal.dot(up)) >=
                std::cos(o.split.level_split_max_tilt_deg * std::numbers::pi / 180)) {
          const Eigen::Vector3d side = second_cam->normal.dot(up) > 0 ? up : Eigen::Vector3d(-up);
          const fit::PlaneFit f = fit::FitPlaneOfOrientation(inliers, side, calib, fo);
          if (f.success) level = f.plane;
        }
      }
      const cv::Rect box = seg.regions[r].bbox;
      auto undo = [&]() { give_back(box, new_label, r); };
      int chosen = -1;
      const DisparityPlane first_plane = second->first_plane.value_or(*first[r]);
      DisparityPlane second_plane;
      if (!level_only &&
          fit::SplitRegion(labels, box, r, new_label, left, right, first_plane, candidates,
                           seeds[0], seeds[1], o.split, &chosen,
                           o.split.crease_cut && second->first_plane.has_value()) > 0) {
        second_plane = candidates[chosen];
      } else if (level) {
        // Without texture: gravity backs the split when the level part holds its points.
        fit::SplitOptions by_gravity = o.split;
        by_gravity.min_decided_share = 0;
        if (fit::SplitRegion(labels, box, r, new_label, left, right, first_plane, {*level},
                             seeds[0], seeds[1], by_gravity, &chosen, false) == 0) {
          continue;
        }
        int held = 0;
        for (const cv::Point& p : seeds[1]) held += labels(p.y, p.x) == new_label;
        if (held < o.split.level_split_min_seed_share * static_cast<double>(seeds[1].size())) {
          undo();
          continue;
        }
        second_plane = *level;
        level_parts.emplace_back(new_label, *level);
      } else {
        continue;
      }
      // Two surfaces meet at an angle (along the cut) or one occludes the other; else the split
      // is undone.
      if (!fit::AreTwoSurfaces(labels, box, r, new_label, first_plane, second_plane, calib,
                               o.split)) {
        undo();
        continue;
      }
      changed.push_back(r);
      changed.push_back(new_label);
    }
    if (changed.empty()) return false;
    cv::Rect area = seg.regions[changed[0]].bbox;  // the split regions' pixels are inside
    for (std::size_t k = 0; k < changed.size(); k += 2) area |= seg.regions[changed[k]].bbox;
    UpdateSegmentation(res.segmentation, labels, changed, area, left);
    n = static_cast<int>(seg.regions.size());
    std::vector<bool> split(n, false);
    for (int r : changed) split[r] = true;
    const boundary::Boundaries parts = boundary::ExtractBoundaries(seg, o.boundary, &split);
    // The boundaries: the split regions' from `parts`, the others' as they were. Matches: a
    // part's point where the region had a point at the same pixel keeps that point's match (its
    // window then held both surfaces; the re-match along the parts' planes that follows
    // replaces it), its new points along the cut wait unmatched for that re-match.
    boundary::Boundaries bnd;
    bnd.regions.resize(n);
    bnd.first_point.assign(n + 1, 0);
    std::vector<match::PointMatch> matches;
    std::vector<int> old_of;  // per split part: the region it came from
    old_of.assign(n, -1);
    for (std::size_t k = 0; k < changed.size(); k += 2) {
      old_of[changed[k]] = changed[k];
      old_of[changed[k + 1]] = changed[k];
    }
    for (int r = 0; r < n; ++r) {
      bnd.first_point[r] = static_cast<int>(bnd.points.size());
      const boundary::Boundaries& from = split[r] ? parts : res.boundaries;
      bnd.regions[r] = from.regions[r];
      for (int i = from.first_point[r]; i < from.first_point[r + 1]; ++i) {
        bnd.points.push_back(from.points[i]);
        match::PointMatch m;
        if (!split[r]) {
          m = res.matches[i];
        } else {
          const int q = old_of[r];
          for (int j = res.boundaries.first_point[q]; j < res.boundaries.first_point[q + 1]; ++j) {
            if (res.boundaries.points[j].px == from.points[i].px) {
              m = res.matches[j];
              break;
            }
          }
        }
        m.point = static_cast<int>(matches.size());
        matches.push_back(m);
      }
    }
    bnd.first_point[n] = static_cast<int>(bnd.points.size());
    res.boundaries = std::move(bnd);
    res.matches = std::move(matches);
    res.ground_regions.resize(n, false);
    points.resize(n);
    first.resize(n);
    // (A region's contacts depend on its pixels and on which pixels are ground; no split region
    // is ground.)
    const std::vector<std::vector<fit::DisparityPoint>> fresh = find_contacts();
    contact.resize(n);
    line_contact.resize(n);
    for (int r : changed) contact[r] = fresh[r];
    level_normal.resize(n);
    for (int r : changed) fit_region(r);
    for (const auto& [r, plane] : level_parts) {
      const std::optional<Plane> level_cam = PlaneFromDisparityPlane(plane, calib);
      if (!level_cam) continue;  // (a level candidate is a camera plane: not reached)
      level_normal[r] = level_cam->normal;
      const fit::PlaneFit f = fit::FitPlaneOfOrientation(points[r], *level_normal[r], calib, fo);
      first[r] = f.success ? f.plane : plane;
    }
    return true;
  };
  // A ground region whose own edges stand in front of the ground, unexplained by the planes
  // around it, is not ground (fit::CheckGroundRegions); the planes around it are first fits of
  // their matches alone, before the ground contacts that depend on which regions are ground.
  // The regions that stay ground keep no matches: their plane is the ground's.
  auto check_ground = [&](const std::vector<bool>& unmatched) {
    std::vector<std::vector<fit::DisparityPoint>> own(n);  // none for the unmatched regions
    for (int r = 0; r < n; ++r) {
      if (!unmatched[r]) own[r] = reliable_points(r, res.matches);
    }
    const std::vector<bool> doubt =
        fit::GroundRegionsInDoubt(own, res.ground_regions, *ground, o.ground_check);
    if (std::find(doubt.begin(), doubt.end(), true) != doubt.end()) {
      // The planes of the regions beside the doubted ones.
      std::vector<bool> near(n, false);
      for (const RegionAdjacency& a : seg.adjacency) {
        if (doubt[a.a]) near[a.b] = true;
        if (doubt[a.b]) near[a.a] = true;
      }
      std::vector<std::optional<DisparityPlane>> planes(n);
      for (int r = 0; r < n; ++r) {
        if (!near[r] || res.ground_regions[r]) continue;
        const fit::PlaneFit f = fit::FitDisparityPlane(own[r], fo, static_cast<std::uint64_t>(r));
        if (f.success) planes[r] = f.plane;
      }
      // One region at a time, the smallest first: once it has its plane, it may explain the
      // edges of the ground beside it (a table whose boxes' faces were labelled ground too).
      for (;;) {
        const fit::GroundCheck gc = fit::CheckGroundRegions(own, seg, res.ground_regions, *ground,
                                                            planes, fo, o.ground_check);
        int pick = -1;
        for (int r = 0; r < n; ++r) {
          if (gc.contradicted[r] &&
              (pick < 0 || seg.regions[r].area_px < seg.regions[pick].area_px)) {
            pick = r;
          }
        }
        if (pick < 0) break;
        res.ground_regions[pick] = false;
        const fit::PlaneFit f =
            fit::FitDisparityPlane(own[pick], fo, static_cast<std::uint64_t>(pick));
        if (f.success) planes[pick] = f.plane;
      }
    }
    for (int r = 0; r < n; ++r) {
      if (!res.ground_regions[r]) continue;
      for (int i = res.boundaries.first_point[r]; i < res.boundaries.first_point[r + 1]; ++i) {
        res.matches[i] = match::PointMatch{};
      }
    }
  };
  // Stages 3-5 under the ground known so far: the global match, the right camera's response,
  // the local match and the regions' first planes, re-matched along them.
  auto match_and_fit = [&](bool estimating) {
    ground.reset();
    if (ground_cam) ground = ToDisparityPlane(*ground_cam, calib);
    right = AsBgr(in.right);
    res.ground_regions.assign(n, false);
    res.gain_bias = {};
    res.gain_bias_from_planes = false;
    if (ground) {
      res.ground_regions =
          match::MatchGround(left, right, seg, res.boundaries, *ground, o.match).is_ground;
    }
    if (ground && o.match.compensate_gain) {
      res.gain_bias =
          match::EstimateGainBias(left, right, seg, res.ground_regions, *ground, o.match);
      if (res.gain_bias.pixels > 0) right = match::CompensateGainBias(right, res.gain_bias);
    }
    clock.Lap("ground");
    // The points of the ground regions the check below reads are matched too: those without
    // the texture that makes the global match's test hold for the ground alone.
    std::vector<bool> skip = res.ground_regions;
    if (ground && o.ground_check.enabled) {
      const std::vector<double> texture = match::HorizontalTexture(left, seg);
      const int largest_ground = fit::LargestGroundRegion(seg, res.ground_regions);
      for (int r = 0; r < n; ++r) {
        if (skip[r] && (texture[r] <= o.ground_check.max_texture ||
                        (texture[r] <= o.ground_check.max_texture_off_colour &&
                         fit::OffGroundColour(seg, r, largest_ground, o.ground_check)))) {
          skip[r] = false;
        }
      }
    }
    res.matches = match::MatchPoints(left, right, seg, res.boundaries, skip, o.match);
    clock.Lap("match");
    if (ground && o.ground_check.enabled) {
      check_ground(skip);
      clock.Lap("ground check");
    }
    contact = find_contacts();
    for (int r = 0; r < n; ++r) fit_region(r);
    {
      // (Every region's neighbours as fitted, whatever the order.)
      const std::vector<std::optional<DisparityPlane>> fitted = first;
      for (int r = 0; r < n; ++r) {
        if (first[r] && !res.ground_regions[r]) {
          refit_past_silhouette(r, points[r], *first[r], fitted);
        }
      }
    }
    // Without the ground's estimate of the right camera's response (no ground yet, or too few
    // of its pixels), the response from the regions' first planes: the re-match and every later
    // stage compare the compensated images. Uncompensated, a 3 % gain difference is 4 grey
    // levels on a bright wall, and its high-contrast edges are matched 0.05-0.1 px off.
    // (`right` is still the raw right image here: nothing compensated it.)
    if (o.match.compensate_gain && res.gain_bias.pixels == 0) {
      res.gain_bias = match::EstimateGainBiasUnderPlanes(
          left, right, seg, first, o.match.gain_planes_sample_step_px, o.match);
      res.gain_bias_from_planes = res.gain_bias.pixels > 0;
      if (res.gain_bias.pixels > 0) right = match::CompensateGainBias(right, res.gain_bias);
    }
    clock.Lap("fit");
    if (o.split.enabled && split_regions()) clock.Lap("split");
    res.reliable_matches = 0;
    for (int r = 0; r < n; ++r) res.reliable_matches += static_cast<int>(points[r].size());
    std::vector<bool> select(n);
    for (int r = 0; r < n; ++r) {
      // Before a ground estimate only its candidates need the re-match's precision.
      select[r] = !estimating ||
                  (first[r] && fit::NearUp(*first[r], calib, o.ground_estimate.max_tilt_deg));
    }
    rematch(select);
    clock.Lap("rematch");
    return select;
  };
  const bool estimate = !ground_cam && o.ground_estimate.enabled;
  const std::vector<bool> rematched = match_and_fit(estimate);
  // Without a given ground, the ground from the first planes, and stages 3-5 again under it.
  if (estimate) {
    std::vector<int> area(n);
    for (int r = 0; r < n; ++r) area[r] = seg.regions[r].area_px;
    const auto est = fit::EstimateGround(first, points, area, static_cast<long>(left.total()),
                                         calib, fo, o.ground_estimate);
    clock.Lap("estimate");
    if (est) {
      ground_cam = est->plane_in_cam;
      res.ground_estimated = true;
      res.ground_estimate_regions = est->regions;
      res.ground_normal_sigma_deg = est->normal_sigma_deg;
      match_and_fit(false);
    } else {
      // No ground: the regions left out re-matched as they would have been.
      std::vector<bool> rest(n);
      for (int r = 0; r < n; ++r) rest[r] = !rematched[r];
      rematch(rest);
      clock.Lap("rematch");
    }
  }
  res.ground_in_cam = ground_cam;
  // The nearest each region's first plane is supported: the largest disparity of the points it
  // explains (matches and ground contacts), which bounds the plane over the region's pixels.
  std::vector<double> max_supported(n, kInf);
  for (int r = 0; r < n; ++r) {
    if (res.ground_regions[r] || !first[r]) continue;
    double dmax = -kInf;
    for (const fit::DisparityPoint& q : with_contact(r, points[r])) {
      if (std::abs(q.disparity_px - first[r]->At(q.x_px, q.y_px)) <= fo.inlier_threshold_px) {
        dmax = std::max(dmax, q.disparity_px);
      }
    }
    if (std::isfinite(dmax)) max_supported[r] = dmax + fo.inlier_threshold_px;
  }
  hyp.resize(n);
  for (int r = 0; r < n; ++r) {
    if (res.ground_regions[r]) {
      hyp[r].plane = *ground;
      hyp[r].fixed = true;
      continue;
    }
    if (!first[r]) continue;
    // Second fit without the points whose edge belongs to an occluding neighbour, and without
    // those a nearer neighbour hides from the right camera (neighbours' first planes).
    std::vector<fit::DisparityPoint> pts = with_contact(r, points[r]);
    std::size_t n_matches = points[r].size();
    auto drop = [&](const std::vector<bool>& keep) {
      std::vector<fit::DisparityPoint> kept;
      std::size_t kept_matches = 0;
      for (std::size_t k = 0; k < pts.size(); ++k) {
        if (!keep[k]) continue;
        kept.push_back(pts[k]);
        kept_matches += k < n_matches;
      }
      pts = std::move(kept);
      n_matches = kept_matches;
    };
    drop(fit::KeepPointsNotOwnedByOccluders(pts, n_matches, r, seg.labels, first, fo,
                                            static_cast<std::uint64_t>(r), o.ownership));
    if (o.right_view_tolerance_px > 0) {
      drop(fit::KeepPointsVisibleInRightView(pts, n_matches, r, seg.labels, first,
                                             o.match.max_disparity_px, o.right_view_tolerance_px,
                                             max_supported));
    }
    const fit::PlaneFit f = level_normal[r]
                                ? fit::FitPlaneOfOrientation(pts, *level_normal[r], calib, fo)
                                : fit::FitDisparityPlane(pts, fo, static_cast<std::uint64_t>(r));
    if (!f.success) continue;
    hyp[r].plane = f.plane;
    hyp[r].level = level_normal[r].has_value();
    for (std::size_t k = 0; k < pts.size(); ++k) {
      if (f.is_inlier[k]) hyp[r].inliers.push_back(pts[k]);
    }
    hyp[r].line_contacts = line_contact[r];
  }
  clock.Lap("refit");
  merge::MergeResult merged = merge::MergePlanes(left, right, seg, hyp, calib, o.merge, fo);
  clock.Lap("merge");
  std::optional<Eigen::Vector3d> up;
  if (ground_cam) up = ground_cam->normal;
  const merge::LinePriorResult prior = merge::ApplyLinePrior(
      left, right, seg, hyp, points, merged, calib, up, o.line_prior, o.merge.cost_sample_step_px);
  clock.Lap("prior");

  // Photometric refinement of every merged plane on all its pixels (not the given ground).
  std::vector<DisparityPlane> group_plane = prior.group_plane;
  std::vector<OrientationSource> source = prior.source;
  if (o.refine.iterations > 0) {
    cv::Mat1f lg, rg, rgx;
    cv::Mat grey;
    cv::cvtColor(left, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(lg, CV_32F);
    cv::cvtColor(right, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(rg, CV_32F);
    cv::Sobel(rg, rgx, CV_32F, 1, 0, 3, 1.0 / 8.0);
    cv::parallel_for_(cv::Range(0, static_cast<int>(group_plane.size())), [&](const cv::Range& gr) {
      // One mask per worker, cleared box by box: no full-image allocation per group.
      cv::Mat1b mask(left.size(), uchar{0});
      for (int g = gr.start; g < gr.end; ++g) {
        if (merged.group_fixed[g]) continue;
        cv::Rect box = seg.regions[merged.group_regions[g].front()].bbox;
        for (int r : merged.group_regions[g]) box |= seg.regions[r].bbox;
        for (int r : merged.group_regions[g]) {
          const cv::Rect b = seg.regions[r].bbox;
          for (int y = b.y; y < b.y + b.height; ++y) {
            for (int x = b.x; x < b.x + b.width; ++x) {
              if (seg.labels(y, x) == r) mask(y, x) = 255;
            }
          }
        }
        const fit::RefineResult rr =
            fit::RefinePlanePhotometric(lg, rg, rgx, mask, box, group_plane[g], o.refine);
        mask(box).setTo(0);
        if (!rr.success) continue;
        // Keep the refined plane only when it explains the group's pixels better.
        double before = 0, after = 0;
        for (int r : merged.group_regions[g]) {
          const double w = seg.regions[r].area_px;
          before += w * match::RegionPlaneCost(left, right, seg, r, group_plane[g],
                                               o.merge.cost_sample_step_px);
          after += w * match::RegionPlaneCost(left, right, seg, r, rr.plane,
                                              o.merge.cost_sample_step_px);
        }
        if (after < before) {
          group_plane[g] = rr.plane;
          source[g] = OrientationSource::kMeasured;  // by the pixels
        }
      }
    });
  }
  clock.Lap("refine");

  // Groups under the size limit join the adjacent large group whose plane explains them best.
  if (o.join_small_planes) {
    JoinSmallGroups(left, right, seg, group_plane, o.min_plane_px, o.merge.max_region_cost,
                    o.merge.cost_sample_step_px, merged);
  }
  clock.Lap("join");

  // Scene: groups above the size limit become planes, numbered in order of their first region.
  PlanarScene& scene = res.scene;
  scene.calibration = calib;
  scene.calibration.width = left.cols;
  scene.calibration.height = left.rows;
  scene.measured_from = MeasuredFrom::kStereo;
  if (ground_cam) {
    scene.up_in_cam = ground_cam->normal;
    scene.ground_in_cam = ground_cam;
    scene.ground_estimated = res.ground_estimated;
  }
  std::vector<int> plane_of_group(merged.group_plane.size(), -1);
  for (std::size_t g = 0; g < merged.group_plane.size(); ++g) {
    long px = 0;
    for (int r : merged.group_regions[g]) px += seg.regions[r].area_px;
    const auto plane = PlaneFromDisparityPlane(group_plane[g], calib);
    if (px < o.min_plane_px || !plane) continue;
    // Its disparity at the centroid of its pixels (the mean over them: d is affine).
    double sum_d = 0;
    for (int r : merged.group_regions[g]) {
      const Eigen::Vector2d& c = seg.regions[r].centroid_px;
      sum_d += seg.regions[r].area_px * group_plane[g].At(c.x(), c.y());
    }
    if (sum_d / static_cast<double>(px) + calib.doffs_px < o.min_plane_disparity_px) continue;
    ScenePlane sp;
    sp.id = static_cast<int>(scene.planes.size());
    sp.plane_in_cam = *plane;
    sp.regions = merged.group_regions[g];
    // Confidence: how well the plane explains its pixels, 1 at zero cost, 0 at the threshold
    // (and beyond it, a plane kept on its own matches: merge::MergeOptions::max_own_region_cost).
    sp.confidence = std::clamp(1.0 - prior.group_cost[g] / o.merge.max_region_cost, 0.0, 1.0);
    sp.orientation = source[g];
    // The fit behind it: its regions' matched points, those within the fit's inlier band of the
    // group's plane, and their distance to it in 3D (each point at its measured disparity).
    if (!merged.group_fixed[g]) {
      double sq = 0;
      std::vector<fit::DisparityPoint> inliers;
      for (int r : merged.group_regions[g]) {
        for (const fit::DisparityPoint& q : points[r]) {
          ++sp.fit_points;
          if (std::abs(q.disparity_px - group_plane[g].At(q.x_px, q.y_px)) >
                  o.fit.inlier_threshold_px ||
              !(q.disparity_px + calib.doffs_px > 0)) {
            continue;
          }
          const double dist = plane->SignedDistance(
              calib.BackProject(q.x_px, q.y_px, calib.DepthFromDisparity(q.disparity_px)));
          inliers.push_back(q);
          sq += dist * dist;
        }
      }
      sp.fit_inliers = static_cast<int>(inliers.size());
      sp.fit_rms_m = sp.fit_inliers ? std::sqrt(sq / sp.fit_inliers) : 0;
      // The normal's uncertainty from all the points its fits used: the inliers, and the ground
      // contacts within the band (a box whose matches are its one vertical edge has its turn
      // about that edge from its contacts only, and their scatter says how well).
      for (int r : merged.group_regions[g]) {
        for (const fit::DisparityPoint& q : contact[r]) {
          if (std::abs(q.disparity_px - group_plane[g].At(q.x_px, q.y_px)) <=
              o.fit.inlier_threshold_px) {
            inliers.push_back(q);
          }
        }
      }
      sp.fit_normal_sigma_deg =
          fit::NormalSigmaDeg(inliers, group_plane[g], calib, o.normal_sigma_min_match_px,
                              o.normal_sigma_min_contact_px);
    }
    plane_of_group[g] = sp.id;
    scene.planes.push_back(sp);
  }
  // The reference of a borrowed orientation, by plane id (-1 when it is not in the scene).
  for (std::size_t g = 0; g < merged.group_plane.size(); ++g) {
    if (plane_of_group[g] >= 0 && prior.reference_group[g] >= 0 &&
        source[g] != OrientationSource::kMeasured) {
      scene.planes[plane_of_group[g]].orientation_reference =
          plane_of_group[prior.reference_group[g]];
    }
  }
  // The smallest disparity a group's plane may take at its pixels: that of its farthest
  // supporting point (under the group's plane) over the extrapolation ratio; in disparity,
  // d + doffs scales as 1 / depth. A supporting point is an inlier of its region's fit that the
  // group's plane explains too: a region merged into the group, or given its plane, may have
  // inliers the group's plane passes far from (beyond infinity, even).
  std::vector<double> min_group_disparity(merged.group_plane.size(), -kInf);
  if (o.max_extrapolation_depth_ratio > 0) {
    for (std::size_t g = 0; g < merged.group_plane.size(); ++g) {
      if (merged.group_fixed[g]) continue;
      double dmin = kInf;
      for (int r : merged.group_regions[g]) {
        for (const fit::DisparityPoint& q : hyp[r].inliers) {
          const double d = group_plane[g].At(q.x_px, q.y_px);
          if (std::abs(d - q.disparity_px) <= fo.inlier_threshold_px) dmin = std::min(dmin, d);
        }
      }
      if (std::isfinite(dmin) && dmin + calib.doffs_px > 0) {
        min_group_disparity[g] =
            (dmin + calib.doffs_px) / o.max_extrapolation_depth_ratio - calib.doffs_px;
      }
    }
  }
  scene.plane_labels = cv::Mat1i(left.size(), -1);
  res.disparity_px = cv::Mat1f(left.size(), kInf);
  res.depth_m = cv::Mat1f(left.size(), kInf);
  // Row by row, a run of one region at a time (its group looked up once); the depth as
  // StereoCalibration::DepthFromDisparity gives it, inline.
  const double fb = calib.fx * calib.baseline_m;
  for (int y = 0; y < left.rows; ++y) {
    const int* lab = seg.labels[y];
    int* out_label = scene.plane_labels[y];
    float* out_d = res.disparity_px[y];
    float* out_z = res.depth_m[y];
    for (int x = 0; x < left.cols;) {
      int e = x + 1;
      while (e < left.cols && lab[e] == lab[x]) ++e;
      const int g = merged.group_of_region[lab[x]];
      if (g >= 0 && plane_of_group[g] >= 0) {
        const DisparityPlane& pl = group_plane[g];
        const int id = plane_of_group[g];
        const double dmin = min_group_disparity[g];
        for (int u = x; u < e; ++u) {
          const double d = pl.At(u, y);
          const double denom = d + calib.doffs_px;
          if (!(denom > 0)) continue;  // at or beyond infinity: no depth
          if (d < dmin) continue;      // extrapolated far beyond its points
          out_label[u] = id;
          out_d[u] = static_cast<float>(d);
          out_z[u] = static_cast<float>(fb / denom);
        }
      }
      x = e;
    }
  }
  clock.Lap("scene");
  // Stage 8, the dense maps only (the planes and plane_labels stay): each pixel's choice of an
  // adjacent plane, the holes filled, then the per-pixel detail around the disparity each pixel
  // was given (detail_input), grouped by detail_labels (its plane, or its hole region).
  res.plane_disparity_px = res.disparity_px.clone();
  res.detail_moved = cv::Mat1b(left.size(), 0);
  res.filled = cv::Mat1b(left.size(), 0);
  res.other_plane = cv::Mat1b(left.size(), 0);
  cv::Mat1i detail_labels = scene.plane_labels.clone();
  cv::Mat1f detail_input = res.plane_disparity_px.clone();
  // The group of each plane id.
  std::vector<int> group_of_plane(scene.planes.size(), -1);
  for (std::size_t g = 0; g < plane_of_group.size(); ++g) {
    if (plane_of_group[g] >= 0) group_of_plane[plane_of_group[g]] = static_cast<int>(g);
  }
  // Pixels of a poorly explained plane may take an adjacent plane that explains them better.
  if (o.plane_choice.enabled && !scene.planes.empty()) {
    std::vector<DisparityPlane> dplanes(scene.planes.size());
    std::vector<double> conf(scene.planes.size());
    for (std::size_t i = 0; i < scene.planes.size(); ++i) {
      dplanes[i] = group_plane[group_of_plane[i]];
      conf[i] = scene.planes[i].confidence;
    }
    // A pixel takes an adjacent plane only near the disparities of that plane's own pixels
    // (plane_choice_reach): extrapolated beyond them (the given floor above its horizon) a plane
    // can reach any depth.
    std::vector<double> dlo(scene.planes.size(), kInf), dhi(scene.planes.size(), -kInf);
    for (int y = 0; y < left.rows; ++y) {
      for (int x = 0; x < left.cols; ++x) {
        const int l = scene.plane_labels(y, x);
        if (l < 0) continue;
        dlo[l] = std::min(dlo[l], static_cast<double>(res.plane_disparity_px(y, x)));
        dhi[l] = std::max(dhi[l], static_cast<double>(res.plane_disparity_px(y, x)));
      }
    }
    const cv::Mat1i chosen = match::ChoosePlanePerPixel(left, right, seg.labels, scene.plane_labels,
                                                        dplanes, conf, o.plane_choice);
    for (int y = 0; y < left.rows; ++y) {
      for (int x = 0; x < left.cols; ++x) {
        const int c = chosen(y, x);
        if (c == scene.plane_labels(y, x) || c < 0) continue;
        const double d = dplanes[c].At(x, y);
        if (!(d + calib.doffs_px > 0) || d < min_group_disparity[group_of_plane[c]]) continue;
        const double m = o.plane_choice_reach;
        if (d < dlo[c] - m * (dlo[c] + calib.doffs_px) ||
            d > dhi[c] + m * (dhi[c] + calib.doffs_px)) {
          continue;
        }
        detail_input(y, x) = static_cast<float>(d);
        detail_labels(y, x) = c;
        res.disparity_px(y, x) = static_cast<float>(d);
        res.depth_m(y, x) = static_cast<float>(fb / (d + calib.doffs_px));
        res.other_plane(y, x) = 255;
      }
    }
  }
  clock.Lap("choice");
  // Holes (pixels of no plane) filled from the nearest plane pixels along the row, each hole
  // region a label of its own for the detail.
  if (o.fill_holes && !scene.planes.empty()) {
    const int first_hole_label = static_cast<int>(scene.planes.size());
    std::vector<int> before(left.cols), after(left.cols);
    for (int y = 0; y < left.rows; ++y) {
      const int* pl = scene.plane_labels[y];
      const float* d = res.plane_disparity_px[y];
      int last = -1;
      for (int x = 0; x < left.cols; ++x) {
        if (pl[x] >= 0 && std::isfinite(d[x])) last = x;
        before[x] = last;
      }
      last = -1;
      for (int x = left.cols - 1; x >= 0; --x) {
        if (pl[x] >= 0 && std::isfinite(d[x])) last = x;
        after[x] = last;
      }
      for (int x = 0; x < left.cols; ++x) {
        if (pl[x] >= 0 && std::isfinite(d[x])) continue;
        const int a = before[x], b = after[x];
        if (a < 0 && b < 0) continue;
        // The farther of the two: most holes are the background a nearer surface hides from
        // the right camera, or a surface no plane explains beside one.
        const double v = a < 0 ? d[b] : b < 0 ? d[a] : std::min(d[a], d[b]);
        if (!(v + calib.doffs_px > 0)) continue;
        detail_input(y, x) = static_cast<float>(v);
        detail_labels(y, x) = first_hole_label + seg.labels(y, x);
        res.disparity_px(y, x) = static_cast<float>(v);
        res.depth_m(y, x) = static_cast<float>(fb / (v + calib.doffs_px));
        res.filled(y, x) = 255;
      }
    }
  }
  if (o.detail.enabled && !scene.planes.empty()) {
    match::DetailResult det =
        match::RefineAlongPlanes(left, right, detail_input, detail_labels, o.detail);
    for (int y = 0; y < left.rows; ++y) {
      for (int x = 0; x < left.cols; ++x) {
        if (!det.moved(y, x)) continue;
        const double d = det.disparity_px(y, x);
        const double denom = d + calib.doffs_px;
        if (!(denom > 0)) continue;  // moved to or beyond infinity: the plane's stays
        // ... and so it does beyond the depth its plane's pixels may take (the extrapolation
        // limit above): a few pixels of disparity are far in depth on a distant plane.
        if (!res.filled(y, x) && d < min_group_disparity[group_of_plane[detail_labels(y, x)]]) {
          continue;
        }
        const double plane_d = detail_input(y, x);
        if (std::abs(d - plane_d) > o.detail_max_relative_offset * (plane_d + calib.doffs_px)) {
          continue;
        }
        res.disparity_px(y, x) = det.disparity_px(y, x);
        res.depth_m(y, x) = static_cast<float>(fb / denom);
        res.detail_moved(y, x) = 255;
      }
    }
  }
  clock.Lap("detail");
  if (scene.planes.empty()) {
    ThrowRuntime("no plane found: " + std::to_string(res.reliable_matches) +
                 " reliable matches in " + std::to_string(n) +
                 " regions (do the images overlap, and is the disparity range right?)");
  }
  DescribeScene(o.scene, scene);
  clock.Lap("describe");
  return res;
}

}  // namespace stereoplanes::planes
