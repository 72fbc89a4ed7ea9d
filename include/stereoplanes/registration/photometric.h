// Direct (photometric) alignment of two views of one camera (beyond seed 001): the motion that
// makes view b's image, sampled where view a's pixels land under a's depth, look like view a's
// image. Gauss-Newton on the motion's twist with Huber weights over a's pixels of strong
// gradient, coarse to fine over an image pyramid (the dense visual odometry of Kerl, Sturm &
// Cremers 2013, with a's depth from its planes or its range data).
//
// Registration from planes fixes a motion only as well as the planes are known (a degree and a
// few centimetres from stereo planes) and not at all along a direction no plane faces (a
// corridor's length); the image's edges fix both: a door's edge moves in the image when the
// camera moves along the corridor. The result carries the covariance of the estimate, so a
// caller can tell whether a direction the planes left free is now determined.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/pose.h"

namespace stereoplanes::registration {

struct PhotometricOptions {
  /// Gauss-Newton steps per pyramid level, >= 0 (0 = no alignment).
  int iterations = 20;
  int levels = 4;         ///< pyramid levels (each half the size), [1, 6]
  int max_points = 6000;  ///< pixels of a used per level (evenly thinned), >= min_points
  /// A level, and a step, needs this many of a's pixels (landing in b), >= 3.
  long min_points = 50;
  /// A pixel is used only when the depth under its gradient's 3x3 support varies by at most this
  /// factor (max / min, >= 1): no occluding edge under it.
  double max_depth_ratio = 1.05;
  double min_gradient = 6.0;  ///< grey levels per pixel at the level, >= 0
  double huber_k = 1.345;     ///< Huber threshold in robust sigmas, > 0
  double min_sigma = 1.0;     ///< floor of the residuals' robust scale, grey levels, > 0
  /// Estimate the brightness transfer between the images (a's intensity = gain x b's + offset,
  /// two more unknowns of the Gauss-Newton step; both start at 1 and 0), for a camera whose
  /// exposure or gain changes between frames (auto-exposure). Off by default: brightness
  /// constancy, which the synthetic sequences hold and where the two more unknowns cost accuracy
  /// (docs/BENCHMARKS.md: the textureless corridor's drift 0.41 -> 1.5 %).
  bool affine_brightness = false;
  /// Its gain stays within [1 / this, this] (> 1): a step beyond ends the level.
  double max_brightness_gain = 4;
  /// A level stops when a step moves less than this (metres, and radians counted as metres).
  double min_step = 1e-5;  ///< > 0
  void Check() const;
};

struct PhotometricInput {
  cv::Mat image_a, image_b;  ///< 8-bit grey or BGR, same size
  /// Depth of view a, metres (<= 0 or non-finite = none), the images' size.
  cv::Mat1f depth_a;
  StereoCalibration calibration;  ///< of the (left) camera that took both images
  Pose b_from_a;                  ///< the start, e.g. the motion from the planes
  /// When set (unit, view b's camera frame), the motion is kept to a rotation about this
  /// direction and a translation across it: a camera at a fixed height over its ground (3 DOF).
  std::optional<Eigen::Vector3d> ground_normal_in_b;
};

struct PhotometricResult {
  bool success = false;
  std::string failure;  ///< why not, when !success
  Pose b_from_a;        ///< the aligned motion (the start when !success)
  long points = 0;      ///< pixels of a in the finest level's last step
  /// Robust (Huber) mean cost of the finest level's pixels at the start and at the result, grey
  /// levels squared; the same pixels and scale for both, a pixel that does not land in b counted
  /// as a moderate outlier (a residual of 1.5 Huber thresholds).
  double initial_cost = 0, final_cost = 0;
  double residual_sigma = 0;  ///< robust scale of the final residuals, grey levels
  /// The brightness transfer found (PhotometricOptions::affine_brightness): a's intensity =
  /// brightness_gain x b's + brightness_offset (grey levels); 1 and 0 when not estimated.
  double brightness_gain = 1, brightness_offset = 0;
  /// Covariance of the result's twist (translation, then rotation; left perturbation in b's
  /// frame), from the finest level's Gauss-Newton Hessian and the residual scale (the brightness
  /// transfer marginalised out); in 3 DOF the
  /// directions outside the motion's have zero variance. A direction the image leaves free (its
  /// edges all run along it) has a variance of 1e12 and was not moved from the start.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  /// Standard deviation of the translation along `direction_in_b` (unit): sqrt(d^T C_tt d).
  double TranslationSigma(const Eigen::Vector3d& direction_in_b) const;
};

/// Throws Error(kBadInput) for images of other sizes or types, Error(kInvalidArgument) for bad
/// options or a bad calibration. A start from which nothing can be aligned (no textured pixel of a
/// with depth lands in b) is a result with success = false.
PhotometricResult AlignPhotometric(const PhotometricInput& input,
                                   const PhotometricOptions& options);
/// The same from each of `starts` (input.b_from_a is not used), one result each: the pyramid and
/// the pixels of a are built once. Each start runs coarse to fine; a coarse level's motion is
/// kept only when it fits the next finer level at least as well as the motion it started from.
std::vector<PhotometricResult> AlignPhotometricFrom(const PhotometricInput& input,
                                                    const std::vector<Pose>& starts,
                                                    const PhotometricOptions& options);

}  // namespace stereoplanes::registration
