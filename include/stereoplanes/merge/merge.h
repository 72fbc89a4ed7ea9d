// Stage 6 (seed 000, section IV.C): plane merging and refinement. Regions whose own plane is
// missing or does not explain their pixels try their reliable neighbours' planes (the modified
// neighbouring plane hypothesis of Tao et al. 2001), accepted only when the matching cost under
// that plane is below a threshold; then adjacent regions with the same or very close planes are
// merged, recursively until nothing merges, and each merged plane is refitted on all its points.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/segmentation.h"
#include "stereoplanes/fit/fit.h"

namespace stereoplanes::merge {

struct MergeOptions {
  /// A plane explains a region when the region's mean colour SAD per pixel and channel under it
  /// is at most this, grey levels, > 0.
  double max_region_cost = 9.0;
  /// Two planes are "the same" when their disparities differ by at most this at the corners of
  /// both regions' boxes, pixels, > 0 ...
  double max_disparity_difference_px = 0.6;
  /// ... and their camera-frame normals by at most this, degrees, > 0.
  double max_angle_deg = 3.0;
  int cost_sample_step_px = 2;  ///< pixel stride of the cost, >= 1
  int max_passes = 8;           ///< adoption and merging passes, >= 1
  void Check() const;
};

/// What the earlier stages know about one region.
struct RegionHypothesis {
  std::optional<DisparityPlane> plane;       ///< its own fit, if any
  std::vector<fit::DisparityPoint> inliers;  ///< the points that support it
  bool fixed = false;                        ///< the plane is given (ground): never refitted
};

struct MergeResult {
  std::vector<int> group_of_region;             ///< -1 = no plane explains the region
  std::vector<DisparityPlane> group_plane;      ///< per group
  std::vector<std::vector<int>> group_regions;  ///< per group, ascending labels
  std::vector<double> group_cost;               ///< mean SAD of the group's pixels
  std::vector<int> group_support;               ///< matched points behind each group's plane
  std::vector<bool> group_fixed;                ///< contains a fixed (ground) region
};

MergeResult MergePlanes(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                        const std::vector<RegionHypothesis>& regions,
                        const StereoCalibration& calib, const MergeOptions& merge_options,
                        const fit::FitOptions& fit_options);

}  // namespace stereoplanes::merge
