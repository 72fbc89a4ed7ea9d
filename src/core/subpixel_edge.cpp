#include "stereoplanes/core/subpixel_edge.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

namespace stereoplanes {
namespace {

Eigen::Vector3d Colour(const cv::Mat& img, int y, int x) {
  if (img.channels() == 3) {
    const cv::Vec3b& v = img.at<cv::Vec3b>(y, x);
    return {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
  }
  return Eigen::Vector3d::Constant(img.at<unsigned char>(y, x));
}

}  // namespace

double SubPixelStep(const cv::Mat& img, int y, int first, int dir, double min_contrast) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const int out_a = first - 5 * dir, out_b = first - 4 * dir;
  const int in_a = first + 3 * dir, in_b = first + 4 * dir;
  if (y < 0 || y >= img.rows || std::min(out_a, in_b) < 0 || std::max(out_a, in_b) >= img.cols) {
    return kNaN;
  }
  const Eigen::Vector3d o1 = Colour(img, y, out_a), o2 = Colour(img, y, out_b);
  const Eigen::Vector3d i1 = Colour(img, y, in_a), i2 = Colour(img, y, in_b);
  const Eigen::Vector3d out = 0.5 * (o1 + o2), in = 0.5 * (i1 + i2);
  const Eigen::Vector3d step = in - out;
  const double contrast = step.norm();
  if (contrast < min_contrast || (o1 - o2).norm() > 0.2 * contrast ||
      (i1 - i2).norm() > 0.2 * contrast) {
    return kNaN;
  }
  double covered = 0;  // summed coverage of the six window pixels
  for (int k = -3; k <= 2; ++k) {
    const double a = (Colour(img, y, first + k * dir) - out).dot(step) / (contrast * contrast);
    covered += std::clamp(a, 0.0, 1.0);
  }
  // Six pixels from first - 3 dir: the inside covers `covered` of them, at the inner end.
  const double outer_end = first - 3 * dir - 0.5 * dir;  // the window's outer boundary
  return outer_end + dir * (6 - covered);
}

}  // namespace stereoplanes
