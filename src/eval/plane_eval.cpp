#include "stereoplanes/eval/plane_eval.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "stereoplanes/core/error.h"

namespace stereoplanes::eval {

void PlaneEvalOptions::Check() const {
  CheckOption(min_area_fraction >= 0 && min_area_fraction <= 1,
              "PlaneEvalOptions.min_area_fraction", min_area_fraction, "must be in [0, 1]");
  CheckOption(found_iou > 0 && found_iou <= 1, "PlaneEvalOptions.found_iou", found_iou,
              "must be in (0, 1]");
}

PlaneEvalReport EvaluatePlanes(const PlanarScene& gt, const PlanarScene& est,
                               const PlaneEvalOptions& o) {
  o.Check();
  if (gt.plane_labels.empty() || est.plane_labels.empty()) {
    ThrowBadInput("plane evaluation needs the plane label images of both scenes");
  }
  if (gt.plane_labels.size() != est.plane_labels.size()) {
    ThrowBadInput(
        "plane label images differ in size: ground truth " + std::to_string(gt.plane_labels.cols) +
        "x" + std::to_string(gt.plane_labels.rows) + ", estimate " +
        std::to_string(est.plane_labels.cols) + "x" + std::to_string(est.plane_labels.rows));
  }
  std::map<std::pair<int, int>, long> overlap;
  std::map<int, long> gt_area, est_area;
  for (int y = 0; y < gt.plane_labels.rows; ++y) {
    for (int x = 0; x < gt.plane_labels.cols; ++x) {
      const int g = gt.plane_labels(y, x), e = est.plane_labels(y, x);
      if (g >= 0) ++gt_area[g];
      if (e >= 0) ++est_area[e];
      if (g >= 0 && e >= 0) ++overlap[{g, e}];
    }
  }
  const double image_px = static_cast<double>(gt.plane_labels.total());
  PlaneEvalReport r;
  double sum_normal = 0, sum_depth = 0, sum_iou = 0;
  for (const auto& [g, area] : gt_area) {
    PlaneMatch m;
    m.gt_id = g;
    m.gt_area_px = static_cast<int>(area);
    const ScenePlane* gp = gt.FindPlane(g);
    if (gp) {
      m.gt_name = gp->name;
      m.gt_class = gp->plane_class;
    }
    m.summarised = static_cast<double>(area) >= o.min_area_fraction * image_px;
    long best = 0;
    for (auto it = overlap.lower_bound({g, -1}); it != overlap.end() && it->first.first == g;
         ++it) {
      if (it->second > best) {
        best = it->second;
        m.est_id = it->first.second;
      }
    }
    const ScenePlane* ep = m.est_id >= 0 ? est.FindPlane(m.est_id) : nullptr;
    if (m.est_id >= 0) {
      const double uni = static_cast<double>(area + est_area[m.est_id] - best);
      m.iou = static_cast<double>(best) / uni;
      m.recovered_fraction = static_cast<double>(best) / static_cast<double>(area);
    }
    if (gp && ep) {
      m.normal_error_deg = gp->plane_in_cam.AngleToDeg(ep->plane_in_cam);
      m.offset_error_m = std::abs(gp->plane_in_cam.offset_m - ep->plane_in_cam.offset_m);
      const Eigen::Vector3d c = gp->centroid_in_cam;
      if (c.z() > 0) {
        const Eigen::Vector2d px = gt.calibration.Project(c);
        const auto zg = gp->plane_in_cam.DepthAtPixel(gt.calibration, px.x(), px.y());
        const auto ze = ep->plane_in_cam.DepthAtPixel(gt.calibration, px.x(), px.y());
        if (zg && ze) {
          m.depth_error_m = std::abs(*ze - *zg);
          m.depth_error_relative = m.depth_error_m / *zg;
        } else {
          m.depth_error_m = m.depth_error_relative = std::numeric_limits<double>::infinity();
        }
      }
    }
    m.found = ep != nullptr && m.iou >= o.found_iou;
    if (m.summarised) {
      ++r.summarised;
      sum_iou += m.found ? m.iou : 0.0;
      if (m.found) {
        ++r.found;
        sum_normal += m.normal_error_deg;
        sum_depth += m.depth_error_relative;
        r.max_normal_error_deg = std::max(r.max_normal_error_deg, m.normal_error_deg);
        r.max_depth_error_relative = std::max(r.max_depth_error_relative, m.depth_error_relative);
      }
    }
    r.matches.push_back(m);
  }
  if (r.found > 0) {
    r.mean_normal_error_deg = sum_normal / r.found;
    r.mean_depth_error_relative = sum_depth / r.found;
  }
  if (r.summarised > 0) r.mean_iou = sum_iou / r.summarised;
  return r;
}

}  // namespace stereoplanes::eval
