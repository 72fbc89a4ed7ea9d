#include "stereoplanes/boundary/boundary.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::boundary {

void BoundaryOptions::Check() const {
  CheckOption(polygon_tolerance_px > 0, "BoundaryOptions.polygon_tolerance_px",
              polygon_tolerance_px, "must be > 0");
  CheckOption(sample_step_px >= 1, "BoundaryOptions.sample_step_px", sample_step_px,
              "must be >= 1");
  CheckOption(min_segment_angle_deg >= 0 && min_segment_angle_deg < 90,
              "BoundaryOptions.min_segment_angle_deg", min_segment_angle_deg, "must be in [0, 90)");
  CheckOption(border_margin_px >= 0, "BoundaryOptions.border_margin_px", border_margin_px,
              "must be >= 0");
  CheckOption(min_region_px >= 1, "BoundaryOptions.min_region_px", min_region_px, "must be >= 1");
  CheckOption(min_hole_perimeter_px >= 0, "BoundaryOptions.min_hole_perimeter_px",
              min_hole_perimeter_px, "must be >= 0");
}

Boundaries ExtractBoundaries(const Segmentation& seg, const BoundaryOptions& o,
                             const std::vector<bool>* select) {
  o.Check();
  const cv::Mat1i& labels = seg.labels;
  const int n = static_cast<int>(seg.regions.size());
  Boundaries out;
  out.regions.resize(n);
  out.first_point.assign(n + 1, 0);
  const double min_slope = std::tan(o.min_segment_angle_deg * std::numbers::pi / 180.0);
  auto on_border = [&](cv::Point p) {
    return p.x < o.border_margin_px || p.y < o.border_margin_px ||
           p.x >= labels.cols - o.border_margin_px || p.y >= labels.rows - o.border_margin_px;
  };
  // Interest points of one closed polygon of region r: its joints, and points every
  // sample_step_px along its non-horizontal segments.
  auto add_points = [&](const std::vector<cv::Point>& poly, int r) {
    const int m = static_cast<int>(poly.size());
    for (int i = 0; i < m; ++i) {
      const cv::Point a = poly[i], b = poly[(i + 1) % m];
      out.points.push_back({a, r, true, on_border(a)});
      const cv::Point d = b - a;
      const double len = std::hypot(d.x, d.y);
      if (std::abs(d.y) <= min_slope * std::abs(d.x) || len < 2.0 * o.sample_step_px) continue;
      const int steps = static_cast<int>(len / o.sample_step_px);
      for (int k = 1; k < steps; ++k) {
        const double t = static_cast<double>(k) / steps;
        cv::Point q(static_cast<int>(std::lround(a.x + t * d.x)),
                    static_cast<int>(std::lround(a.y + t * d.y)));
        // The straight segment may leave the region by up to the fit tolerance: snap back to the
        // nearest region pixel on the same row.
        for (int s = 0; s <= 3 && labels(q.y, q.x) != r; ++s) {
          for (int dx : {s, -s}) {
            const int x = std::clamp(q.x + dx, 0, labels.cols - 1);
            if (labels(q.y, x) == r) {
              q.x = x;
              break;
            }
          }
        }
        if (labels(q.y, q.x) != r) continue;
        out.points.push_back({q, r, false, on_border(q)});
      }
    }
  };
  for (int r = 0; r < n; ++r) {
    out.first_point[r] = static_cast<int>(out.points.size());
    const RegionStats& st = seg.regions[r];
    out.regions[r].region = r;
    if (st.area_px < o.min_region_px || (select && !(*select)[r])) continue;
    // A one-pixel frame keeps contours of regions touching the bbox edge closed.
    const cv::Rect box = st.bbox;
    cv::Mat1b mask(box.height + 2, box.width + 2, uchar{0});
    for (int y = 0; y < box.height; ++y) {
      const int* row = labels[box.y + y] + box.x;
      uchar* m = mask[y + 1] + 1;
      for (int x = 0; x < box.width; ++x) m[x] = row[x] == r ? 255 : 0;
    }
    // Outer boundaries and the boundaries of holes (a table around the objects standing on it,
    // a wall around a picture): both are edges of the region, and a region whose outer boundary
    // is the image border has all its edges inside.
    std::vector<std::vector<cv::Point>> contours;
    std::vector<cv::Vec4i> hierarchy;
    cv::findContours(mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE,
                     cv::Point(box.x - 1, box.y - 1));
    if (contours.empty()) continue;
    // The largest outer contour is the region's polygon; every other contour long enough to
    // carry a point gets its points too, in findContours' order.
    int outer = -1;
    for (int c = 0; c < static_cast<int>(contours.size()); ++c) {
      if (hierarchy[c][3] < 0 &&
          (outer < 0 || contours[c].size() > contours[static_cast<std::size_t>(outer)].size())) {
        outer = c;
      }
    }
    for (int c = 0; c < static_cast<int>(contours.size()); ++c) {
      const bool is_hole = hierarchy[c][3] >= 0;
      if (c != outer && !is_hole) continue;
      if (is_hole && static_cast<int>(contours[c].size()) < o.min_hole_perimeter_px) continue;
      std::vector<cv::Point> poly;
      cv::approxPolyDP(contours[c], poly, o.polygon_tolerance_px, true);
      if (c == outer) out.regions[r].polygon = poly;
      add_points(poly, r);
    }
  }
  out.first_point[n] = static_cast<int>(out.points.size());
  return out;
}

}  // namespace stereoplanes::boundary
