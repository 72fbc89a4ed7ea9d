// Sub-pixel position of a step edge on an image row, from anti-aliasing: a pixel the edge crosses
// is the mix of the two sides' colours in proportion to the length each covers, so the summed
// coverage of a window across the edge says where it is. Used for the sides of ranged objects
// (range) and for boundary points of uniform regions (match).
#pragma once

#include <opencv2/core.hpp>

namespace stereoplanes {

/// Row y of an 8-bit grey or BGR image: the edge near pixel `first`, the first pixel of the
/// inside going in direction `dir` (+1: inside to the right, -1: to the left). The window is
/// first - 3 dir .. first + 2 dir; the outside colour is read at first - 5 dir and - 4 dir, the
/// inside at + 3 dir and + 4 dir. Returns the edge's x (pixel centres at integers), or NaN when
/// the window leaves the image, the colours differ by less than `min_contrast` (Euclidean, grey
/// levels), or either side is not uniform (its two samples differ by over a fifth of the step).
double SubPixelStep(const cv::Mat& image, int y, int first, int dir, double min_contrast);

}  // namespace stereoplanes
