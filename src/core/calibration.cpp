#include "stereoplanes/core/calibration.h"

#include <cmath>
#include <limits>
#include <string>

#include "stereoplanes/core/error.h"

namespace stereoplanes {
namespace {

void RequireFinite(double v, const char* source, const char* field) {
  if (!std::isfinite(v)) {
    ThrowBadInput(std::string(source) + ": " + field + " is not a finite number");
  }
}

}  // namespace

void StereoCalibration::Check(const char* source) const {
  RequireFinite(fx, source, "fx");
  RequireFinite(fy, source, "fy");
  RequireFinite(cx, source, "cx");
  RequireFinite(cy, source, "cy");
  RequireFinite(baseline_m, source, "baseline");
  RequireFinite(doffs_px, source, "doffs");
  const std::string src(source);
  if (fx <= 0) ThrowBadInput(src + ": focal length fx = " + std::to_string(fx) + " must be > 0");
  if (fy <= 0) ThrowBadInput(src + ": focal length fy = " + std::to_string(fy) + " must be > 0");
  if (baseline_m <= 0) {
    ThrowBadInput(src + ": baseline = " + std::to_string(baseline_m) + " m must be > 0");
  }
  if (width < 0 || height < 0) {
    ThrowBadInput(src + ": image size " + std::to_string(width) + "x" + std::to_string(height) +
                  " must not be negative");
  }
  if (ndisp < 0) ThrowBadInput(src + ": ndisp = " + std::to_string(ndisp) + " must be >= 0");
}

double StereoCalibration::DepthFromDisparity(double disparity_px) const {
  const double denom = disparity_px + doffs_px;
  if (!(denom > 0)) return std::numeric_limits<double>::infinity();
  return fx * baseline_m / denom;
}

double StereoCalibration::DisparityFromDepth(double depth_m) const {
  return fx * baseline_m / depth_m - doffs_px;
}

Eigen::Vector3d StereoCalibration::BackProject(double x_px, double y_px, double depth_m) const {
  return Ray(x_px, y_px) * depth_m;
}

Eigen::Vector3d StereoCalibration::Ray(double x_px, double y_px) const {
  return {(x_px - cx) / fx, (y_px - cy) / fy, 1.0};
}

Eigen::Vector2d StereoCalibration::Project(const Eigen::Vector3d& p) const {
  return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
}

Eigen::Matrix3d StereoCalibration::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

}  // namespace stereoplanes
