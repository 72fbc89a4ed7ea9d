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

double SubPixelStep(const cv::Mat& img, int y, int first, int dir, double min_contrast,
                    StepSides sides) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const bool shaded = sides == StepSides::kShaded;
  const int out_far = first - (shaded ? 7 : 5) * dir, in_far = first + (shaded ? 6 : 4) * dir;
  if (y < 0 || y >= img.rows || std::min(out_far, in_far) < 0 ||
      std::max(out_far, in_far) >= img.cols) {
    return kNaN;
  }
  // Each side's colour at offset k (in units of dir from `first`) and how far its samples stray
  // from that model, grey levels.
  struct Side {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), slope = Eigen::Vector3d::Zero();
    double centre = 0;   // offset of `mean`
    double scatter = 0;  // kUniform: |difference of the two samples|; kShaded: RMS off the line
    Eigen::Vector3d At(double k) const { return mean + (k - centre) * slope; }
  };
  // kUniform: the mean of two samples (offsets k0, k0 + 1). kShaded: a line through four (k0 ..
  // k0 + 3). A surface's shading changes its colour by a grey level or two per pixel, and a
  // constant colour read four pixels away puts that change into the coverage of the pixels next
  // to the edge (a quarter of a pixel on a shaded floor). The slope is shrunk by its own
  // uncertainty (the samples' scatter about the line), so that on a textured side it falls back
  // towards the constant: extrapolating a slope fitted to texture is worse than none.
  auto side = [&](int k0) {
    Side sd;
    if (!shaded) {
      const Eigen::Vector3d a = Colour(img, y, first + k0 * dir);
      const Eigen::Vector3d b = Colour(img, y, first + (k0 + 1) * dir);
      sd.mean = 0.5 * (a + b);
      sd.scatter = (a - b).norm();
      return sd;
    }
    Eigen::Vector3d v[4];
    for (int j = 0; j < 4; ++j) {
      v[j] = Colour(img, y, first + (k0 + j) * dir);
      sd.mean += v[j] / 4.0;
    }
    sd.centre = k0 + 1.5;
    for (int j = 0; j < 4; ++j) sd.slope += (j - 1.5) / 5.0 * v[j];  // sum (j - 1.5)^2 = 5
    double sq = 0;
    for (int j = 0; j < 4; ++j) sq += (v[j] - sd.mean - (j - 1.5) * sd.slope).squaredNorm();
    sd.scatter = std::sqrt(sq / 2.0);  // two degrees of freedom left
    const double slope_sq = sd.slope.squaredNorm(), slope_var = sq / 2.0 / 5.0;
    sd.slope *= slope_sq > slope_var ? 1.0 - slope_var / slope_sq : 0.0;
    return sd;
  };
  const Side out = side(shaded ? -7 : -5), in = side(3);
  const double contrast = (in.At(-0.5) - out.At(-0.5)).norm();
  // A clean step: enough contrast, and each side within a fifth of the step of its model (no
  // texture).
  if (contrast < min_contrast || out.scatter > 0.2 * contrast || in.scatter > 0.2 * contrast) {
    return kNaN;
  }
  double covered = 0;  // summed coverage of the six window pixels
  for (int k = -3; k <= 2; ++k) {
    const Eigen::Vector3d o = out.At(k), step = in.At(k) - o;
    const double sq = shaded ? step.squaredNorm() : contrast * contrast;
    if (!(sq > 0)) return kNaN;
    const double a = (Colour(img, y, first + k * dir) - o).dot(step) / sq;
    covered += std::clamp(a, 0.0, 1.0);
  }
  // Six pixels from first - 3 dir: the inside covers `covered` of them, at the inner end.
  const double outer_end = first - 3 * dir - 0.5 * dir;  // the window's outer boundary
  return outer_end + dir * (6 - covered);
}

}  // namespace stereoplanes
