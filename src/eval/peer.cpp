#include "stereoplanes/eval/peer.h"

#include <limits>

#include <opencv2/calib3d.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::eval {

cv::Mat1f PeerSgbmDisparity(const cv::Mat& left, const cv::Mat& right, int ndisp) {
  if (left.empty() || left.size() != right.size() || left.type() != right.type()) {
    ThrowBadInput("StereoSGBM peer: the images must be non-empty, of one size and one type");
  }
  if (ndisp < 1) ThrowBadInput("StereoSGBM peer: ndisp must be >= 1");
  const int n = (ndisp + 15) / 16 * 16;
  auto sgbm = cv::StereoSGBM::create(0, n, 5, 8 * 3 * 25, 32 * 3 * 25, 1, 0, 10, 100, 2,
                                     cv::StereoSGBM::MODE_SGBM);
  cv::Mat d16;
  sgbm->compute(left, right, d16);
  cv::Mat1f d;
  d16.convertTo(d, CV_32F, 1.0 / 16);
  for (float& v : d) {
    if (v <= 0) v = std::numeric_limits<float>::infinity();
  }
  return d;
}

}  // namespace stereoplanes::eval
