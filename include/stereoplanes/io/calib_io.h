// Stereo calibration files: Middlebury 2014 calib.txt, KITTI calib.txt (P0..P3) and
// calib_cam_to_cam.txt (P_rect_0X), OpenCV FileStorage YAML/XML (K1 D1 K2 D2 R T and/or P1 P2 Q).
// An unrectified rig is rectified through OpenCV (stereoRectify + initUndistortRectifyMap).
#pragma once

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"

namespace stereoplanes::io {

/// An unrectified (or rectified-but-described-by-projections) stereo rig, in OpenCV's terms:
/// x_right = R x_left + T (OpenCV stereoCalibrate convention), T in metres.
struct StereoRig {
  cv::Matx33d K1 = cv::Matx33d::eye(), K2 = cv::Matx33d::eye();
  cv::Mat D1, D2;  ///< distortion coefficients (may be empty)
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d T = cv::Vec3d(0, 0, 0);  ///< metres
  cv::Size image_size;               ///< may be 0x0 when the file has none
};

/// What a calibration file holds: a rectified calibration, or a rig to rectify first.
struct CalibrationFile {
  std::string format;                          ///< "middlebury", "kitti", "kitti_raw", "opencv"
  std::optional<StereoCalibration> rectified;  ///< set when the pair is already rectified
  std::optional<StereoRig> rig;                ///< set when rectification is needed
};

struct CalibReadOptions {
  /// KITTI: left camera of the pair, 0 (P0/P1, grey) or 2 (P2/P3, colour). -1 = 0 for calib.txt
  /// and 2 for calib_cam_to_cam.txt.
  int kitti_left_camera = -1;
  /// OpenCV files: metres per unit of T (1 for metres, 0.001 when T is in millimetres).
  double opencv_translation_unit_m = 1.0;
};

/// Reads any of the supported formats, detected from the content. Throws Error(kBadInput) naming
/// the file and the field for unknown formats, missing or malformed entries.
CalibrationFile ReadCalibrationFile(const std::string& path, const CalibReadOptions& options = {});

StereoCalibration ReadMiddleburyCalib(const std::string& path);
void WriteMiddleburyCalib(const std::string& path, const StereoCalibration& calib);
StereoCalibration ReadKittiCalib(const std::string& path, int left_camera = -1);
/// Writes P0..P3 lines (P0 = P2 = left, P1 = P3 = right) that ReadKittiCalib reads back.
void WriteKittiCalib(const std::string& path, const StereoCalibration& calib);
CalibrationFile ReadOpenCvStereo(const std::string& path, double translation_unit_m = 1.0);
/// Writes the rectified calibration as K1 K2 (pinhole, no distortion), R = I, T, P1, P2, Q.
void WriteOpenCvStereo(const std::string& path, const StereoCalibration& calib);

/// The rectifying maps of a rig for its image size, and the resulting rectified calibration.
struct Rectification {
  StereoCalibration calibration;
  cv::Mat map_left_x, map_left_y, map_right_x, map_right_y;  ///< CV_32F remap tables
  cv::Matx33d R1, R2;  ///< rectified_from_original rotations (cv::stereoRectify)
  cv::Matx34d P1, P2;  ///< projections of the rectified left-camera frame
};
/// Computes the rectification of `rig` for images of `size` (alpha 0, zero disparity at
/// infinity). Throws Error(kBadInput) when the rig is degenerate (T = 0).
Rectification RectifyRig(const StereoRig& rig, cv::Size size);
/// Rectifies a pair with the maps (bilinear).
void RectifyPair(const Rectification& rect, const cv::Mat& left, const cv::Mat& right,
                 cv::Mat& left_rect, cv::Mat& right_rect);

}  // namespace stereoplanes::io
