// The peer the issues' figures compare against, run the same way everywhere (bench, tests).
#pragma once

#include <opencv2/core.hpp>

namespace stereoplanes::eval {

/// OpenCV's StereoSGBM with the settings of ../shared/tools/peer_sgbm.py (5 px blocks,
/// P1 = 8 * 3 * 25, P2 = 32 * 3 * 25, disp12MaxDiff 1, uniqueness 10, speckle window 100 and
/// range 2, MODE_SGBM, no hole filling) over disparities [0, ndisp), ndisp rounded up to a
/// multiple of 16: its disparity in pixels, +inf where it gives none. Runs on OpenCV's threads
/// (cv::setNumThreads(1) for the issues' single-thread figures). Throws Error(kBadInput) for
/// images of different sizes or types, and for ndisp < 1.
cv::Mat1f PeerSgbmDisparity(const cv::Mat& left, const cv::Mat& right, int ndisp);

}  // namespace stereoplanes::eval
