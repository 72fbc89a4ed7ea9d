// Stage 2 (seed 000, section IV.A): each region's boundary as a closed curve, fitted with
// connected straight segments by iterative splitting (Douglas-Peucker); interest points at the
// segment joints plus extra points along every non-horizontal segment, because vertical edges
// match reliably on horizontal epipolar lines. Points near the image border are flagged.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/segmentation.h"

namespace stereoplanes::boundary {

struct BoundaryOptions {
  /// Largest distance of the curve from its straight-segment fit, pixels, > 0.
  double polygon_tolerance_px = 2.0;
  /// Spacing of the extra points along non-horizontal segments, pixels, >= 1.
  int sample_step_px = 3;
  /// A segment is non-horizontal when it rises more than this angle, degrees, in [0, 90).
  double min_segment_angle_deg = 13.0;
  /// Points closer than this to the image border are flagged on_border, pixels, >= 0.
  int border_margin_px = 3;
  /// Regions smaller than this get no interest points, pixels, >= 1.
  int min_region_px = 30;
  /// The boundary of a hole in a region (the objects on a table, a picture on a wall) gets
  /// interest points when it is at least this long, pixels (0 = every hole; a very large value
  /// gives the outer boundary alone, as before 2026-12-23).
  int min_hole_perimeter_px = 12;

  void Check() const;
};

struct InterestPoint {
  cv::Point px;  ///< on the region's boundary (a pixel of the region)
  int region = -1;
  bool joint = false;      ///< a joint of the segment fit (else sampled along a segment)
  bool on_border = false;  ///< within border_margin_px of the image edge
};

struct RegionBoundary {
  int region = -1;
  std::vector<cv::Point> polygon;  ///< the segment fit of the outer boundary, closed
};

struct Boundaries {
  std::vector<RegionBoundary> regions;  ///< indexed by region label
  std::vector<InterestPoint> points;    ///< grouped by region, ascending label
  std::vector<int> first_point;         ///< per region, index of its first point (size n+1)
};

/// With `select` (per region), only the selected regions get their boundary and points (a
/// region's depend on its own pixels only).
Boundaries ExtractBoundaries(const Segmentation& seg, const BoundaryOptions& options,
                             const std::vector<bool>* select = nullptr);

}  // namespace stereoplanes::boundary
