#include "stereoplanes/merge/merge.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "stereoplanes/core/error.h"
#include "stereoplanes/match/match.h"

namespace stereoplanes::merge {
namespace {

double MaxDisparityDifference(const DisparityPlane& p, const DisparityPlane& q, const cv::Rect& a,
                              const cv::Rect& b) {
  double worst = 0;
  for (const cv::Rect& r : {a, b}) {
    for (int cx : {r.x, r.x + r.width - 1}) {
      for (int cy : {r.y, r.y + r.height - 1}) {
        worst = std::max(worst, std::abs(p.At(cx, cy) - q.At(cx, cy)));
      }
    }
  }
  return worst;
}

double NormalAngleDeg(const DisparityPlane& p, const DisparityPlane& q,
                      const StereoCalibration& calib) {
  const auto a = PlaneFromDisparityPlane(p, calib), b = PlaneFromDisparityPlane(q, calib);
  if (!a || !b) return 180.0;
  return a->AngleToDeg(*b);
}

}  // namespace

void MergeOptions::Check() const {
  CheckOption(max_region_cost > 0, "MergeOptions.max_region_cost", max_region_cost, "must be > 0");
  CheckOption(max_own_region_cost > 0, "MergeOptions.max_own_region_cost", max_own_region_cost,
              "must be > 0");
  CheckOption(own_plane_shift_px > 0, "MergeOptions.own_plane_shift_px", own_plane_shift_px,
              "must be > 0");
  CheckOption(own_plane_min_cost_rise >= 1, "MergeOptions.own_plane_min_cost_rise",
              own_plane_min_cost_rise, "must be >= 1");
  CheckOption(std::isfinite(own_plane_exempt_depth_ratio) && own_plane_exempt_depth_ratio >= 1,
              "MergeOptions.own_plane_exempt_depth_ratio", own_plane_exempt_depth_ratio,
              "must be finite and >= 1");
  CheckOption(max_disparity_difference_px > 0, "MergeOptions.max_disparity_difference_px",
              max_disparity_difference_px, "must be > 0");
  CheckOption(max_angle_deg > 0, "MergeOptions.max_angle_deg", max_angle_deg, "must be > 0");
  CheckOption(cost_sample_step_px >= 1, "MergeOptions.cost_sample_step_px", cost_sample_step_px,
              "must be >= 1");
  CheckOption(max_passes >= 1, "MergeOptions.max_passes", max_passes, "must be >= 1");
  CheckOption(std::isfinite(fragment_max_chroma) && fragment_max_chroma >= 0,
              "MergeOptions.fragment_max_chroma", fragment_max_chroma, "must be >= 0");
  CheckOption(std::isfinite(fragment_max_brightness_ratio) && fragment_max_brightness_ratio >= 1,
              "MergeOptions.fragment_max_brightness_ratio", fragment_max_brightness_ratio,
              "must be >= 1");
  CheckOption(std::isfinite(fragment_min_support_ratio) && fragment_min_support_ratio >= 1,
              "MergeOptions.fragment_min_support_ratio", fragment_min_support_ratio,
              "must be >= 1");
  CheckOption(fragment_min_explained_share >= 0 && fragment_min_explained_share <= 1,
              "MergeOptions.fragment_min_explained_share", fragment_min_explained_share,
              "must be in [0, 1]");
  CheckOption(std::isfinite(fragment_tolerance_px) && fragment_tolerance_px > 0,
              "MergeOptions.fragment_tolerance_px", fragment_tolerance_px, "must be > 0");
  CheckOption(std::isfinite(fragment_edge_factor) && fragment_edge_factor >= 0,
              "MergeOptions.fragment_edge_factor", fragment_edge_factor, "must be >= 0");
  CheckOption(std::isfinite(fragment_edge_slack) && fragment_edge_slack >= 0,
              "MergeOptions.fragment_edge_slack", fragment_edge_slack, "must be >= 0");
  CheckOption(fragment_edge_window_px >= 0, "MergeOptions.fragment_edge_window_px",
              fragment_edge_window_px, "must be >= 0");
}

int LevelRegionOfGroup(const std::vector<int>& regions, const std::vector<RegionHypothesis>& hyp) {
  std::size_t level_points = 0, points = 0;
  int first_level = -1;
  for (const int r : regions) {
    points += hyp[r].inliers.size();
    if (!hyp[r].level || !hyp[r].plane) continue;
    level_points += hyp[r].inliers.size();
    if (first_level < 0) first_level = r;
  }
  return first_level >= 0 && 2 * level_points > points ? first_level : -1;
}

MergeResult MergePlanes(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                        const std::vector<RegionHypothesis>& hyp, const StereoCalibration& calib,
                        const MergeOptions& o, const fit::FitOptions& fo) {
  o.Check();
  const int n = static_cast<int>(seg.regions.size());
  SP_CHECK(static_cast<int>(hyp.size()) == n);
  auto cost = [&](int r, const DisparityPlane& p) {
    return match::RegionPlaneCost(left, right, seg, r, p, o.cost_sample_step_px);
  };
  // 1. Reliable regions: their own plane explains their pixels.
  std::vector<std::optional<DisparityPlane>> plane(n);
  std::vector<bool> fixed(n, false);
  // Own planes above max_region_cost but within max_own_region_cost: the fallback of step 2.
  std::vector<bool> own_fallback(n, false);
  const double own_limit = std::max(o.max_own_region_cost, o.max_region_cost);
  for (int r = 0; r < n; ++r) {
    if (!hyp[r].plane || seg.regions[r].area_px == 0) continue;
    fixed[r] = hyp[r].fixed;
    const double c = fixed[r] ? 0.0 : cost(r, *hyp[r].plane);
    if (c <= o.max_region_cost) {
      plane[r] = hyp[r].plane;
    } else if (c <= own_limit) {
      // ... when its depth varies little over the region's box (its disparities at the box's
      // corners within a factor own_plane_exempt_depth_ratio, all positive) ...
      const DisparityPlane& p = *hyp[r].plane;
      const cv::Rect& box = seg.regions[r].bbox;
      const double x1 = box.x + box.width - 1, y1 = box.y + box.height - 1;
      const double d[4] = {p.At(box.x, box.y), p.At(x1, box.y), p.At(box.x, y1), p.At(x1, y1)};
      const auto [dmin, dmax] = std::minmax_element(d, d + 4);
      if (*dmin > 0 && *dmax <= o.own_plane_exempt_depth_ratio * *dmin) {
        own_fallback[r] = true;
        continue;
      }
      // ... or else when it is a clear minimum of the cost: the plane shifted by
      // own_plane_shift_px either way costs more by own_plane_min_cost_rise.
      const double s = o.own_plane_shift_px;
      const double shifted = std::min(cost(r, DisparityPlane{p.a, p.b, p.c + s}),
                                      cost(r, DisparityPlane{p.a, p.b, p.c - s}));
      own_fallback[r] = shifted >= o.own_plane_min_cost_rise * c;
    }
  }
  // 2. Regions without a plane adopt the best of their neighbours' planes, when it explains them;
  //    adopted planes propagate in later passes. Then those whose own plane was only within
  //    max_own_region_cost and that nothing adopted take it, and adoption runs again from them.
  auto adopt = [&] {
    for (int pass = 0; pass < o.max_passes; ++pass) {
      bool changed = false;
      std::vector<std::optional<DisparityPlane>> next = plane;
      for (int r = 0; r < n; ++r) {
        if (plane[r] || seg.regions[r].area_px == 0) continue;
        double best = o.max_region_cost;
        for (int nb : seg.Neighbours(r)) {
          if (!plane[nb]) continue;
          const double c = cost(r, *plane[nb]);
          if (c <= best) {
            best = c;
            next[r] = plane[nb];
          }
        }
        changed |= next[r].has_value();
      }
      plane = std::move(next);
      if (!changed) break;
    }
  };
  adopt();
  bool fell_back = false;
  for (int r = 0; r < n; ++r) {
    if (own_fallback[r] && !plane[r]) {
      plane[r] = hyp[r].plane;
      fell_back = true;
    }
  }
  if (fell_back) adopt();
  // 3. Merge adjacent regions with the same plane, refit, repeat until nothing merges.
  std::vector<int> group(n);
  std::iota(group.begin(), group.end(), 0);
  std::map<int, DisparityPlane> gplane;
  for (int r = 0; r < n; ++r) {
    if (plane[r]) gplane[r] = *plane[r];
  }
  auto find = [&](int r) {
    while (group[r] != r) r = group[r] = group[group[r]];
    return r;
  };
  std::vector<bool> gfixed = fixed;  // per group root
  std::vector<int> support(n, 0);
  std::vector<bool> fragment(n, false);  // merged as a fragment of a neighbour: not refitted on
  // The matched points behind a group's plane: its regions' inliers (fragments' left out).
  auto group_points = [&](int g) {
    std::vector<fit::DisparityPoint> pts;
    for (int r = 0; r < n; ++r) {
      if (find(r) == g && !fragment[r]) {
        pts.insert(pts.end(), hyp[r].inliers.begin(), hyp[r].inliers.end());
      }
    }
    return pts;
  };
  auto group_point_count = [&](int g) {
    std::size_t count = 0;
    for (int r = 0; r < n; ++r) {
      if (find(r) == g && !fragment[r]) count += hyp[r].inliers.size();
    }
    return count;
  };
  // One colour under shading (MergeOptions::fragment_max_chroma).
  auto one_colour = [&](int a, int b) {
    const Eigen::Vector3d& ca = seg.regions[a].mean_color;
    const Eigen::Vector3d& cb = seg.regions[b].mean_color;
    const double sa = ca.sum(), sb = cb.sum();
    if (!(sa > 0) || !(sb > 0)) return false;
    return (ca / sa - cb / sb).lpNorm<1>() <= o.fragment_max_chroma &&
           std::max(sa, sb) <= o.fragment_max_brightness_ratio * std::min(sa, sb);
  };
  // Whether two regions meet without an edge: the mean colour step (sum over channels of
  // |left(p) - left(q)|) over the 4-neighbour pixel pairs across their shared boundary at most
  // fragment_edge_factor times the larger of the mean steps between neighbouring pixels inside
  // either, plus fragment_edge_slack: image noise and texture between two bands of one shaded
  // surface, a clear step at a crease between two walls of one paint. Measured within the
  // smaller region's box grown by fragment_edge_window_px (the texture beside the boundary),
  // once per pair.
  std::map<std::pair<int, int>, bool> edge_free;
  auto no_edge = [&](int a, int b) {
    const auto key = std::pair(std::min(a, b), std::max(a, b));
    if (const auto it = edge_free.find(key); it != edge_free.end()) return it->second;
    const int small = seg.regions[a].area_px <= seg.regions[b].area_px ? a : b;
    const int m = o.fragment_edge_window_px;
    const cv::Rect w = (seg.regions[small].bbox + cv::Size(2 * m, 2 * m) - cv::Point(m, m)) &
                       cv::Rect(0, 0, seg.labels.cols, seg.labels.rows);
    double sum[3] = {0, 0, 0};  // inside a, inside b, across
    long count[3] = {0, 0, 0};
    // 0: a's own pixel pair, 1: b's, 2: one pixel of each; -1: any other pair.
    auto side = [&](int l) { return l == a ? 0 : l == b ? 1 : -1; };
    auto add = [&](int la, int lb, const cv::Vec3b& ca, const cv::Vec3b& cb) {
      const int sa = side(la), sb = side(lb);
      const int k = sa < 0 || sb < 0 ? -1 : sa == sb ? sa : 2;
      if (k < 0) return;
      sum[k] += std::abs(ca[0] - cb[0]) + std::abs(ca[1] - cb[1]) + std::abs(ca[2] - cb[2]);
      ++count[k];
    };
    for (int y = w.y; y < w.y + w.height; ++y) {
      for (int x = w.x; x < w.x + w.width; ++x) {
        if (x + 1 < w.x + w.width) {
          add(seg.labels(y, x), seg.labels(y, x + 1), left(y, x), left(y, x + 1));
        }
        if (y + 1 < w.y + w.height) {
          add(seg.labels(y, x), seg.labels(y + 1, x), left(y, x), left(y + 1, x));
        }
      }
    }
    auto mean = [&](int k) { return count[k] > 0 ? sum[k] / static_cast<double>(count[k]) : 0.0; };
    const bool free =
        count[2] > 0 &&
        mean(2) <= o.fragment_edge_factor * std::max(mean(0), mean(1)) + o.fragment_edge_slack;
    edge_free[key] = free;
    return free;
  };
  // Whether group `weak`'s points are explained by group `strong`'s plane, `strong` standing on
  // enough more points (a fixed plane on any number).
  auto explains = [&](int strong, int weak) {
    const std::vector<fit::DisparityPoint> w = group_points(weak);
    if (w.empty()) return false;
    if (!gfixed[strong] && static_cast<double>(group_point_count(strong)) <
                               o.fragment_min_support_ratio * static_cast<double>(w.size())) {
      return false;
    }
    const DisparityPlane& p = gplane[strong];
    std::size_t near = 0;
    for (const fit::DisparityPoint& q : w) {
      near += std::abs(q.disparity_px - p.At(q.x_px, q.y_px)) <= o.fragment_tolerance_px;
    }
    return static_cast<double>(near) >=
           o.fragment_min_explained_share * static_cast<double>(w.size());
  };
  for (int pass = 0; pass < o.max_passes; ++pass) {
    bool merged = false;
    for (const RegionAdjacency& e : seg.adjacency) {
      const int ga = find(e.a), gb = find(e.b);
      if (ga == gb || !gplane.count(ga) || !gplane.count(gb)) continue;
      const DisparityPlane& pa = gplane[ga];
      const DisparityPlane& pb = gplane[gb];
      // The plane the merged group starts from: either (the same plane), or a fragment's
      // stronger neighbour's. A fragment takes that plane; its points, which agree with it only
      // within the looser fragment tolerance, stay out of the group's refits.
      int from = -1;
      if (MaxDisparityDifference(pa, pb, seg.regions[e.a].bbox, seg.regions[e.b].bbox) <=
              o.max_disparity_difference_px &&
          NormalAngleDeg(pa, pb, calib) <= o.max_angle_deg) {
        from = std::min(ga, gb);
      } else if (o.fragment_max_chroma > 0 && !(gfixed[ga] && gfixed[gb]) && one_colour(e.a, e.b) &&
                 no_edge(e.a, e.b)) {
        int weak = -1;
        if (!gfixed[gb] && explains(ga, gb)) {
          from = ga;
          weak = gb;
        } else if (!gfixed[ga] && explains(gb, ga)) {
          from = gb;
          weak = ga;
        }
        for (int r = 0; weak >= 0 && r < n; ++r) {
          if (find(r) == weak) fragment[r] = true;
        }
      }
      if (from < 0) continue;
      const int keep = std::min(ga, gb), drop = std::max(ga, gb);
      if (from == drop) gplane[keep] = gplane[drop];
      // A fixed (given ground) plane survives the merge whichever root is kept.
      if (gfixed[drop]) {
        gplane[keep] = gplane[drop];
        gfixed[keep] = true;
      }
      group[drop] = keep;
      gplane.erase(drop);
      merged = true;
    }
    // Refit each group on the inliers of all its regions (fixed groups keep their plane).
    std::map<int, std::vector<int>> members;
    for (int r = 0; r < n; ++r) {
      if (gplane.count(find(r))) members[find(r)].push_back(r);
    }
    for (auto& [g, regs] : members) {
      const bool is_fixed = gfixed[g];
      std::vector<fit::DisparityPoint> pts;
      for (int r : regs) {
        if (!fragment[r]) pts.insert(pts.end(), hyp[r].inliers.begin(), hyp[r].inliers.end());
      }
      support[g] = static_cast<int>(pts.size());
      if (is_fixed || !merged) continue;
      // Regions whose orientation gravity set keep it: their points place it.
      const int level = LevelRegionOfGroup(regs, hyp);
      const std::optional<Plane> level_plane =
          level >= 0 ? PlaneFromDisparityPlane(*hyp[level].plane, calib) : std::nullopt;
      const fit::PlaneFit refit =
          level_plane ? fit::FitPlaneOfOrientation(pts, level_plane->normal, calib, fo)
                      : fit::FitDisparityPlane(pts, fo, static_cast<std::uint64_t>(g));
      // The refit stays the plane its regions agreed on: their union can hold a plane they do not
      // (a box's front and a sliver of its side: their ground contacts, an L on the floor, are all
      // on the floor's plane, and outweigh the face's matches).
      if (refit.success && NormalAngleDeg(refit.plane, gplane[g], calib) <= o.max_angle_deg) {
        gplane[g] = refit.plane;
      }
    }
    if (!merged) break;
  }
  // Dense numbering of the groups in label order.
  MergeResult out;
  out.group_of_region.assign(n, -1);
  std::map<int, int> index;
  for (int r = 0; r < n; ++r) {
    const int g = find(r);
    if (!gplane.count(g)) continue;
    auto [it, inserted] = index.try_emplace(g, static_cast<int>(out.group_plane.size()));
    if (inserted) {
      out.group_plane.push_back(gplane[g]);
      out.group_regions.emplace_back();
      out.group_support.push_back(support[g]);
      out.group_fixed.push_back(false);
    }
    out.group_of_region[r] = it->second;
    out.group_regions[it->second].push_back(r);
    if (fixed[r]) out.group_fixed[it->second] = true;
  }
  for (std::size_t g = 0; g < out.group_plane.size(); ++g) {
    double sum = 0;
    long px = 0;
    for (int r : out.group_regions[g]) {
      sum += cost(r, out.group_plane[g]) * seg.regions[r].area_px;
      px += seg.regions[r].area_px;
    }
    out.group_cost.push_back(px ? sum / static_cast<double>(px) : 0.0);
  }
  return out;
}

}  // namespace stereoplanes::merge
