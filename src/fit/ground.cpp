#include "stereoplanes/fit/ground.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "stereoplanes/core/error.h"
#include "stereoplanes/fit/fit.h"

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
  std::vector<int> region_of;  // per inlier, its index in g.regions
  {
    std::size_t k = 0;
    for (std::size_t j = 0; j < g.regions.size(); ++j) {
      for (std::size_t e = 0; e < points[g.regions[j]].size(); ++e, ++k) {
        if (!f.is_inlier[k]) continue;
        inliers.push_back(all[k]);
        region_of.push_back(static_cast<int>(j));
      }
    }
  }
  g.statistical_normal_sigma_deg = NormalSigmaDeg(inliers, f.plane, calib);
  if (!(g.statistical_normal_sigma_deg <= o.max_normal_sigma_deg)) return std::nullopt;
  const auto plane = PlaneFromDisparityPlane(f.plane, calib);
  if (!plane) return std::nullopt;
  // The jackknife over the regions with inliers: sigma^2 = (m - 1) / m * sum |n_j - n|^2, n_j
  // the least-squares normal without region j, n the mean of those (small angles).
  std::vector<Eigen::Vector3d> without;
  std::vector<bool> use(inliers.size());
  for (std::size_t j = 0; j < g.regions.size(); ++j) {
    bool had = false;
    for (std::size_t k = 0; k < inliers.size(); ++k) {
      use[k] = region_of[k] != static_cast<int>(j);
      had |= !use[k];
    }
    if (!had) continue;
    const auto dp = LeastSquaresPlane(inliers, &use);
    const auto p = dp ? PlaneFromDisparityPlane(*dp, calib) : std::nullopt;
    if (p) without.push_back(p->normal.dot(plane->normal) < 0 ? -p->normal : p->normal);
  }
  double jackknife_deg = 0;
  if (without.size() >= 3) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& v : without) mean += v;
    mean /= static_cast<double>(without.size());
    double sq = 0;
    for (const Eigen::Vector3d& v : without) sq += (v - mean).squaredNorm();
    const double m = static_cast<double>(without.size());
    jackknife_deg = std::sqrt((m - 1) / m * sq) * 180.0 / std::numbers::pi;
  }
  g.normal_sigma_deg = std::max(g.statistical_normal_sigma_deg, jackknife_deg);
  g.plane = f.plane;
  g.plane_in_cam = *plane;
  g.points = f.inliers;
  return g;
}

void GroundCheckOptions::Check() const {
  CheckOption(std::isfinite(max_texture) && max_texture >= 0, "GroundCheckOptions.max_texture",
              max_texture, "must be >= 0");
  CheckOption(std::isfinite(max_texture_off_colour) && max_texture_off_colour >= 0,
              "GroundCheckOptions.max_texture_off_colour", max_texture_off_colour,
              "must be finite and >= 0");
  CheckOption(std::isfinite(agree_px) && agree_px > 0, "GroundCheckOptions.agree_px", agree_px,
              "must be > 0");
  CheckOption(std::isfinite(front_px) && front_px >= agree_px, "GroundCheckOptions.front_px",
              front_px, "must be >= agree_px");
  CheckOption(radius_px >= 1, "GroundCheckOptions.radius_px", radius_px, "must be >= 1");
  CheckOption(std::isfinite(explain_px) && explain_px > 0, "GroundCheckOptions.explain_px",
              explain_px, "must be > 0");
  CheckOption(std::isfinite(explainer_max_chroma) && explainer_max_chroma >= 0,
              "GroundCheckOptions.explainer_max_chroma", explainer_max_chroma,
              "must be finite and >= 0");
  CheckOption(std::isfinite(ground_min_chroma) && ground_min_chroma >= 0,
              "GroundCheckOptions.ground_min_chroma", ground_min_chroma, "must be finite and >= 0");
  CheckOption(min_points >= 3, "GroundCheckOptions.min_points", min_points, "must be >= 3");
  CheckOption(min_share > 0 && min_share <= 1, "GroundCheckOptions.min_share", min_share,
              "must be in (0, 1]");
  CheckOption(std::isfinite(min_coverage) && min_coverage >= 0, "GroundCheckOptions.min_coverage",
              min_coverage, "must be >= 0");
}

namespace {

// The standard deviations of a region's pixels along and across their main direction.
ImageSpread PixelSpread(const Segmentation& seg, int region) {
  const cv::Rect b = seg.regions[region].bbox;
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (int y = b.y; y < b.br().y; ++y) {
    const int* row = seg.labels[y];
    for (int x = b.x; x < b.br().x; ++x) {
      if (row[x] != region) continue;
      n += 1;
      sx += x;
      sy += y;
      sxx += static_cast<double>(x) * x;
      syy += static_cast<double>(y) * y;
      sxy += static_cast<double>(x) * y;
    }
  }
  if (n == 0) return {};
  const double mx = sx / n, my = sy / n;
  return SpreadOfCovariance(sxx / n - mx * mx, syy / n - my * my, sxy / n - mx * my);
}

}  // namespace

std::vector<bool> GroundRegionsInDoubt(const std::vector<std::vector<DisparityPoint>>& points,
                                       const std::vector<bool>& ground_regions,
                                       const DisparityPlane& ground, const GroundCheckOptions& o) {
  o.Check();
  SP_CHECK(points.size() == ground_regions.size());
  std::vector<bool> doubt(points.size(), false);
  for (std::size_t r = 0; r < points.size(); ++r) {
    if (!ground_regions[r]) continue;
    int front = 0;
    for (const DisparityPoint& p : points[r]) {
      front += p.disparity_px - ground.At(p.x_px, p.y_px) >= o.front_px;
    }
    doubt[r] = front >= o.min_points;
  }
  return doubt;
}

double ChromaticityL1(const Segmentation& seg, int a, int b) {
  return (Chromaticity(seg.regions[a].mean_color) - Chromaticity(seg.regions[b].mean_color))
      .lpNorm<1>();
}

int LargestGroundRegion(const Segmentation& seg, const std::vector<bool>& ground_regions) {
  SP_CHECK(ground_regions.size() == seg.regions.size());
  int largest = -1;
  for (std::size_t r = 0; r < ground_regions.size(); ++r) {
    if (ground_regions[r] &&
        (largest < 0 || seg.regions[r].area_px > seg.regions[largest].area_px)) {
      largest = static_cast<int>(r);
    }
  }
  return largest;
}

bool OffGroundColour(const Segmentation& seg, int region, int largest_ground,
                     const GroundCheckOptions& o) {
  return largest_ground >= 0 && largest_ground != region &&
         ChromaticityL1(seg, region, largest_ground) >= o.ground_min_chroma;
}

GroundCheck CheckGroundRegions(const std::vector<std::vector<DisparityPoint>>& points,
                               const Segmentation& seg, const std::vector<bool>& ground_regions,
                               const DisparityPlane& ground,
                               const std::vector<std::optional<DisparityPlane>>& plane_of_region,
                               const FitOptions& fit, const GroundCheckOptions& o) {
  o.Check();
  const std::size_t n = points.size();
  SP_CHECK(ground_regions.size() == n && plane_of_region.size() == n);
  const cv::Mat1i& labels = seg.labels;
  SP_CHECK(seg.regions.size() == n);
  GroundCheck out;
  out.contradicted.assign(n, false);
  out.agreeing.assign(n, 0);
  out.contradicting.assign(n, 0);
  // The region not labelled ground, with a pixel near p, whose plane passes through p's
  // disparity there in front of the ground (the occluder that owns p's edge, or another part of
  // p's surface); -1 when there is none.
  auto explainer = [&](int region, const DisparityPoint& p) {
    const int px = static_cast<int>(std::lround(p.x_px)),
              py = static_cast<int>(std::lround(p.y_px));
    const double g = ground.At(p.x_px, p.y_px);
    for (int y = std::max(py - o.radius_px, 0); y <= std::min(py + o.radius_px, labels.rows - 1);
         ++y) {
      for (int x = std::max(px - o.radius_px, 0); x <= std::min(px + o.radius_px, labels.cols - 1);
           ++x) {
        const int l = labels(y, x);
        if (l == region || l < 0 || static_cast<std::size_t>(l) >= n || ground_regions[l] ||
            !plane_of_region[l]) {
          continue;
        }
        const double other = plane_of_region[l]->At(p.x_px, p.y_px);
        if (other > g && std::abs(other - p.disparity_px) <= o.explain_px) return l;
      }
    }
    return -1;
  };
  const int largest_ground = LargestGroundRegion(seg, ground_regions);
  for (std::size_t r = 0; r < n; ++r) {
    if (!ground_regions[r]) continue;
    std::vector<DisparityPoint> against, along, excused;
    std::vector<int> by;  // the regions that explain the excused points
    for (const DisparityPoint& p : points[r]) {
      const double off = p.disparity_px - ground.At(p.x_px, p.y_px);
      if (std::abs(off) <= o.agree_px) {
        along.push_back(p);
      } else if (off >= o.front_px) {
        const int l = explainer(static_cast<int>(r), p);
        if (l < 0) {
          against.push_back(p);
        } else {
          excused.push_back(p);
          if (std::find(by.begin(), by.end(), l) == by.end()) by.push_back(l);
        }
      }
    }
    out.agreeing[r] = static_cast<int>(along.size());
    out.contradicting[r] = static_cast<int>(against.size());
    std::optional<ImageSpread> of_region;  // computed when a plane comes to the coverage test
    // Whether `plane` is the region's surface: it holds at least min_points of the points in
    // front (`front`) and, with the agreeing points it holds too (the region's contact line
    // with the ground lies on both), at least min_share of `all` of them, spread over the region
    // when some points agree with the ground or `cover`.
    auto stands = [&](const DisparityPlane& plane, const std::vector<DisparityPoint>& front,
                      std::size_t all, bool cover) {
      std::vector<DisparityPoint> held;
      for (const DisparityPoint& p : front) {
        if (std::abs(p.disparity_px - plane.At(p.x_px, p.y_px)) <= fit.inlier_threshold_px) {
          held.push_back(p);
        }
      }
      if (static_cast<int>(held.size()) < o.min_points) return false;
      for (const DisparityPoint& p : along) {
        if (std::abs(p.disparity_px - plane.At(p.x_px, p.y_px)) <= fit.inlier_threshold_px) {
          held.push_back(p);
        }
      }
      if (static_cast<double>(held.size()) < o.min_share * static_cast<double>(all)) return false;
      if (along.empty() && !cover) return true;
      if (!of_region) of_region = PixelSpread(seg, static_cast<int>(r));
      const ImageSpread s = SpreadOf(held, {}, false);
      return s.along_px >= o.min_coverage * of_region->along_px &&
             s.across_px >= o.min_coverage * of_region->across_px;
    };
    // The plane of the points nothing explains, ...
    if (static_cast<int>(against.size()) >= o.min_points) {
      const PlaneFit f = FitDisparityPlane(against, fit, static_cast<std::uint64_t>(r));
      out.contradicted[r] =
          f.success && stands(f.plane, against, against.size() + along.size(), false);
    }
    // ... or a neighbour's plane through the points it explains, over the whole region: a part
    // of the same surface (bands of one face), not an occluder along one of its edges.
    std::vector<DisparityPoint> front = against;
    front.insert(front.end(), excused.begin(), excused.end());
    for (std::size_t k = 0; k < by.size() && !out.contradicted[r]; ++k) {
      out.contradicted[r] =
          stands(*plane_of_region[by[k]], front, front.size() + along.size(), true);
    }
    // ... or the plane of all its points in front, when a neighbour explains some and nothing
    // the rest: a face that meets its neighbours at convex edges, whose edges those faces' planes
    // explain as well, but not its edges where nothing stands (a box front on a table, its sides
    // and top beside it). Background seen past occluders has every edge in front explained.
    if (!out.contradicted[r] && o.fit_with_explained && !against.empty() && !excused.empty() &&
        static_cast<int>(front.size()) >= o.min_points) {
      const PlaneFit f = FitDisparityPlane(front, fit, static_cast<std::uint64_t>(r));
      out.contradicted[r] = f.success && stands(f.plane, front, front.size() + along.size(), true);
      if (!out.contradicted[r] && o.fit_with_agreeing && !along.empty()) {
        std::vector<DisparityPoint> with_along = front;
        with_along.insert(with_along.end(), along.begin(), along.end());
        const PlaneFit g = FitDisparityPlane(with_along, fit, static_cast<std::uint64_t>(r));
        out.contradicted[r] =
            g.success && stands(g.plane, front, front.size() + along.size(), true);
      }
    }
    // ... or the colour of a neighbour that explains its points in front, not the ground's.
    if (!out.contradicted[r] && o.explainer_max_chroma > 0 &&
        static_cast<int>(excused.size()) >= o.min_points &&
        OffGroundColour(seg, static_cast<int>(r), largest_ground, o)) {
      for (const int l : by) {
        if (ChromaticityL1(seg, static_cast<int>(r), l) <= o.explainer_max_chroma) {
          out.contradicted[r] = true;
          break;
        }
      }
    }
  }
  return out;
}

}  // namespace stereoplanes::fit
