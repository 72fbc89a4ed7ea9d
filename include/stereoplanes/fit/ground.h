// Beyond seed 000: the ground plane estimated from the regions' first planes when none is given.
// The seed's global match needs the ground (the camera's height and attitude); a robot that does
// not know its attitude, or an image from elsewhere, has none. The largest surface below the
// camera whose orientation is near the camera's assumed up is taken as the ground, and the
// pipeline then runs its ground stages with it (ground regions, the right camera's response,
// contact points, gravity) as if it had been given.
#pragma once

#include <optional>
#include <vector>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/fit/fit.h"

namespace stereoplanes::fit {

struct GroundEstimateOptions {
  /// Estimate the ground when none is given (the pipeline; false = run without one).
  bool enabled = true;
  /// The ground's normal is within this of the camera's assumed up (0, -1, 0), degrees, in
  /// (0, 90): a robot's camera looks roughly level.
  double max_tilt_deg = 30;
  /// The regions that agree with the ground cover at least this fraction of the image, (0, 1].
  double min_area_fraction = 0.05;
  /// A region agrees with a candidate ground when at least this fraction of its points' tickets
  /// lies within the fit's inlier threshold of it, (0, 1].
  double min_region_agreement = 0.6;
  /// The refitted ground stands on at least this many points, >= 3, ...
  int min_points = 20;
  /// ... and the standard uncertainty of its normal (NormalSigmaDeg) is at most this, degrees,
  /// > 0: the ground regions take it as their plane, and a tilt of 0.25 degrees is 17 mm of
  /// height 4 m away. A ground seen only along its far edge fixes its tilt about that edge
  /// poorly (0.6 degrees from 40 points in a band 2 px high); on the synthetic rooms and
  /// corridors the estimates are within 0.01 degrees.
  double max_normal_sigma_deg = 0.25;
  void Check() const;
};

struct GroundEstimate {
  Plane plane_in_cam;
  DisparityPlane plane;
  std::vector<int> regions;  ///< the regions that agree with it, ascending
  int points = 0;            ///< the refit's inliers
  double normal_sigma_deg = 90;
};

/// Whether a disparity plane's camera-frame normal is within `max_tilt_deg` of the camera's
/// assumed up (0, -1, 0): a ground candidate.
bool NearUp(const DisparityPlane& plane, const StereoCalibration& calib, double max_tilt_deg);

/// The ground from the regions' first planes (`plane_of_region`) and their matched points
/// (`points`, per region), `area_px` per region and `image_px` the image's size: every region
/// whose plane is near the assumed up and below the camera seeds a candidate; a candidate's
/// support is the area of the regions whose points agree with it (min_region_agreement); the
/// best supported one (ties: the lower label) is refitted by `fit` (RANSAC, seeded) on the
/// agreeing regions' points. nullopt when no candidate passes min_area_fraction, min_points,
/// max_normal_sigma_deg and max_tilt_deg after the refit. Deterministic.
std::optional<GroundEstimate> EstimateGround(
    const std::vector<std::optional<DisparityPlane>>& plane_of_region,
    const std::vector<std::vector<DisparityPoint>>& points, const std::vector<int>& area_px,
    long image_px, const StereoCalibration& calib, const FitOptions& fit,
    const GroundEstimateOptions& options);

}  // namespace stereoplanes::fit
