// Calibration of a rectified stereo pair (docs/CONVENTIONS.md).
//
// The left camera is the reference. Camera axes: x right, y down, z forward, metres. Image
// coordinates: pixel centres at integer (x, y), origin at the top-left pixel's centre.
// Disparity d = x_left - x_right in pixels; depth Z = fx * baseline / (d + doffs), where doffs is
// the difference of the principal points (cx_right - cx_left), as in Middlebury 2014 calib.txt.
#pragma once

#include <Eigen/Core>

namespace stereoplanes {

struct StereoCalibration {
  double fx = 0;          ///< focal length along x, pixels; > 0
  double fy = 0;          ///< focal length along y, pixels; > 0
  double cx = 0;          ///< principal point x of the left camera, pixels
  double cy = 0;          ///< principal point y, pixels
  double baseline_m = 0;  ///< distance between the optical centres, metres; > 0
  double doffs_px = 0;    ///< cx_right - cx_left, pixels (0 for most rectifications)
  int width = 0;          ///< image width in pixels, 0 = not known
  int height = 0;         ///< image height in pixels, 0 = not known
  int ndisp = 0;          ///< disparity search range hint (Middlebury ndisp), 0 = not known

  /// Throws Error(kBadInput) naming the field when a value is non-finite, a focal length or the
  /// baseline is not positive, or the size is negative. `source` names the input in the message.
  void Check(const char* source = "calibration") const;

  /// Depth in metres of a disparity in pixels; +inf when d + doffs <= 0 (at or beyond infinity).
  double DepthFromDisparity(double disparity_px) const;
  /// Disparity in pixels of a depth in metres (> 0).
  double DisparityFromDepth(double depth_m) const;
  /// The camera-frame point at pixel (x, y) and depth Z.
  Eigen::Vector3d BackProject(double x_px, double y_px, double depth_m) const;
  /// Direction of the viewing ray through pixel (x, y), scaled so that its z is 1.
  Eigen::Vector3d Ray(double x_px, double y_px) const;
  /// Pixel of a camera-frame point (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const;
  /// Intrinsic matrix of the left camera.
  Eigen::Matrix3d K() const;
};

}  // namespace stereoplanes
