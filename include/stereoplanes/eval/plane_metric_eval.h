// Planes against a ground-truth disparity map with a metric calibration (Middlebury 2014, KITTI,
// any rig with dense ground truth but no ground-truth planes). Each estimated plane is judged on
// the true 3D points of its own pixels: a plane is fitted to them (robustly, in disparity space,
// where the ground truth's error is homoscedastic), and the estimate is compared with that fit —
// normal and depth errors as `EvaluatePlanes` gives them against ground-truth planes — and with
// the points themselves (RMS distance in millimetres, share of pixels within 1 % in depth). A
// plane whose pixels are not planar in truth (a chair's seat and back in one region) says so
// rather than counting a fit through a curved surface.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/scene.h"

namespace stereoplanes::eval {

struct PlaneMetricEvalOptions {
  /// Planes smaller than this fraction of the image (in pixels with valid ground truth) are
  /// listed but not summarised.
  double min_area_fraction = 0.01;  ///< in [0, 1]
  /// A ground-truth pixel is an inlier of the plane fitted to its plane's pixels when its
  /// disparity is within this of the fit, pixels (Middlebury 2014's ground truth is good to
  /// about 0.2 px).
  double inlier_tolerance_px = 0.5;  ///< > 0
  /// The pixels are planar in truth when at least this share of them are inliers; only planar
  /// planes enter the summary's errors.
  double min_planar_fraction = 0.8;  ///< in (0, 1]
  /// Pixels left out at each image edge (mbeval.py's border), >= 0.
  int border_px = 10;
  /// Depth agreement for a pixel to count as right: |Z_est - Z_gt| <= this * Z_gt.
  double depth_tolerance_relative = 0.01;  ///< > 0
  /// "within": normal error below this, and the depth error at the centroid below
  /// depth_tolerance_relative.
  double max_normal_error_deg = 1.0;  ///< > 0
  void Check() const;
};

struct PlaneMetricMatch {
  int est_id = -1;
  int area_px = 0;          ///< pixels labelled with est_id
  int gt_pixels = 0;        ///< of those, with valid ground truth (in the mask, inside the border)
  bool summarised = false;  ///< planar in truth and large enough
  bool planar = false;      ///< inlier_fraction >= min_planar_fraction
  double inlier_fraction = 0;  ///< of gt_pixels, within inlier_tolerance_px of the truth's fit
  Plane gt_plane;              ///< fitted to the true points of the plane's pixels
  double gt_rms_mm = 0;        ///< RMS 3D distance of the inliers to gt_plane: the truth's flatness
  double normal_error_deg = 0;
  double depth_error_relative = 0;   ///< along the ray through the inliers' 3D centroid
  double rms_to_estimate_mm = 0;     ///< RMS 3D distance of the inliers to the estimated plane
  double within_depth_fraction = 0;  ///< of gt_pixels, depth within depth_tolerance_relative
  bool within = false;               ///< summarised, normal and depth errors under the limits
};

struct PlaneMetricReport {
  std::vector<PlaneMetricMatch> matches;  ///< one per estimated plane with pixels, by id
  int summarised = 0;
  int within = 0;  ///< of the summarised
  double mean_normal_error_deg = 0, median_normal_error_deg = 0, max_normal_error_deg = 0;
  double mean_depth_error_relative = 0, max_depth_error_relative = 0;
  double mean_rms_to_estimate_mm = 0;  ///< over the summarised planes, weighted by gt_pixels
  /// Over every pixel with valid ground truth and a plane label (planar in truth or not): the
  /// share whose depth from its plane is within depth_tolerance_relative.
  double within_depth_percent = 0;
  /// Share of the valid ground-truth pixels that carry a plane label.
  double labelled_percent = 0;
};

/// `estimate` needs plane_labels of the ground truth's size (Error(kBadInput) otherwise);
/// `gt_disparity` is valid where finite and > 0 (Middlebury 2014 writes inf where unknown);
/// `mask`, when not empty, is of the same size and selects pixels (non-zero = evaluated, e.g.
/// mask0nocc.png's 255). `calib` is the ground truth's metric calibration.
PlaneMetricReport EvaluatePlanesMetric(const PlanarScene& estimate, const cv::Mat1f& gt_disparity,
                                       const StereoCalibration& calib, const cv::Mat1b& mask,
                                       const PlaneMetricEvalOptions& options);

}  // namespace stereoplanes::eval
