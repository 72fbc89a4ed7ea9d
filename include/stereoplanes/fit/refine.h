// Beyond seed 000: photometric refinement of a region's disparity plane. Gauss-Newton on all the
// region's pixels minimises sum rho(R(x - d(x, y), y) - (g L(x, y) + o)) over the plane (a, b, c)
// and a gain g and offset o between the cameras (robust Huber weights rho). Textured pixels and
// the region's non-horizontal edges constrain the plane; textureless interior pixels add nothing
// and cost nothing. It turns a plane fitted to a few dozen interest points into one fitted to
// every pixel that carries information.
#pragma once

#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"

namespace stereoplanes::fit {

struct RefineOptions {
  /// Gauss-Newton steps, >= 0. Off (0) by default: on textureless planes the photometric cost
  /// is flat and the refinement drifts (docs/BENCHMARKS.md); enable with --refine-iterations.
  int iterations = 0;
  double huber_grey = 6.0;    ///< Huber threshold of the residuals, grey levels, > 0
  double min_gradient = 2.0;  ///< pixels with |dR/dx| below this are skipped, >= 0
  int sample_step_px = 1;     ///< pixel stride, >= 1
  double max_step_px = 2.0;   ///< a step may move the plane by at most this anywhere, > 0
  void Check() const;
};

struct RefineResult {
  bool success = false;  ///< converged with enough constraining pixels
  DisparityPlane plane;
  double gain = 1, offset = 0;
  int pixels = 0;       ///< pixels that constrained the last step
  double rms_grey = 0;  ///< robust RMS residual
};

/// `mask` selects the region's pixels (255) in the left image; `left_grey`, `right_grey` are
/// CV_32F grey images and `right_grad_x` the horizontal derivative of the right image (CV_32F).
RefineResult RefinePlanePhotometric(const cv::Mat1f& left_grey, const cv::Mat1f& right_grey,
                                    const cv::Mat1f& right_grad_x, const cv::Mat1b& mask,
                                    const cv::Rect& box, const DisparityPlane& initial,
                                    const RefineOptions& options);

}  // namespace stereoplanes::fit
