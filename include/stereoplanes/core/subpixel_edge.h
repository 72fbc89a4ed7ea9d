// Sub-pixel position of a step edge on an image row, from anti-aliasing: a pixel the edge crosses
// is the mix of the two sides' colours in proportion to the length each covers, so the summed
// coverage of a window across the edge says where it is. Used for the sides of ranged objects
// (range) and for boundary points of uniform regions (match).
#pragma once

#include <opencv2/core.hpp>

namespace stereoplanes {

/// How SubPixelStep models the two sides of the edge.
enum class StepSides {
  kUniform,  ///< each side one colour: two samples, the outside at first - 5 dir and - 4 dir,
             ///< the inside at + 3 dir and + 4 dir
  kShaded,   ///< each side a line through four samples (first - 7 dir .. - 4 dir outside, + 3 dir
             ///< .. + 6 dir inside), its slope shrunk by its uncertainty: a shaded surface
};

/// Row y of an 8-bit grey or BGR image: the edge near pixel `first`, the first pixel of the
/// inside going in direction `dir` (+1: inside to the right, -1: to the left). The window is
/// first - 3 dir .. first + 2 dir, each side's colour in it read from samples beyond it
/// (`sides`). Returns the edge's x (pixel centres at integers), or NaN when the samples leave the
/// image, the colours differ by less than `min_contrast` (Euclidean, grey levels), or either side
/// is not clean (kUniform: its two samples differ by over a fifth of the step; kShaded: their RMS
/// scatter about the line does).
double SubPixelStep(const cv::Mat& image, int y, int first, int dir, double min_contrast,
                    StepSides sides = StepSides::kUniform);

}  // namespace stereoplanes
