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
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE,
                     cv::Point(box.x - 1, box.y - 1));
    if (contours.empty()) continue;
    const auto& contour =
        *std::max_element(contours.begin(), contours.end(),
                          [](const auto& a, const auto& b) { return a.size() < b.size(); });
    std::vector<cv::Point> poly;
    cv::approxPolyDP(contour, poly, o.polygon_tolerance_px, true);
    out.regions[r].polygon = poly;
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
  }
  out.first_point[n] = static_cast<int>(out.points.size());
  return out;
}

}  // namespace stereoplanes::boundary
