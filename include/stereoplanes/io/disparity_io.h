// Disparity and depth maps. Inside the library both are CV_32F in pixels / metres, and an invalid
// pixel is any value that is not finite and > 0 (IsValidDisparity): the Middlebury convention,
// shared with ../shared/tools/mbeval.py. Writers store invalid pixels as +inf in PFM and as 0 in
// the integer formats. Scale factors live only in these adapters (docs/CONVENTIONS.md).
#pragma once

#include <cmath>
#include <string>

#include <opencv2/core.hpp>

namespace stereoplanes {

inline bool IsValidDisparity(float d) { return std::isfinite(d) && d > 0; }
inline bool IsValidDepth(float z) { return std::isfinite(z) && z > 0; }

namespace io {

/// Portable float map (Middlebury 2014 disparity): "Pf" (grey) or "PF" (colour: the first channel
/// is returned), negative scale = little-endian, rows stored bottom to top. Throws
/// Error(kBadInput) for a bad header or a truncated body.
cv::Mat1f ReadPfm(const std::string& path);
/// Writes a grey little-endian PFM atomically.
void WritePfm(const std::string& path, const cv::Mat1f& map);

/// An 8- or 16-bit disparity image (Middlebury 2001-2006 PGM/PNG) divided by `scale`;
/// 0 = invalid. scale > 0.
cv::Mat1f ReadScaledDisparity(const std::string& path, double scale);
/// Writes round(d * scale) as 16-bit PNG/PGM (8-bit when every value fits and `force_8bit`);
/// invalid -> 0. Throws Error(kRuntime) when a value does not fit in 16 bits.
void WriteScaledDisparity(const std::string& path, const cv::Mat1f& disparity, double scale,
                          bool force_8bit = false);

/// KITTI disparity: 16-bit PNG, value / 256, 0 = invalid.
cv::Mat1f ReadKittiDisparity(const std::string& path);
void WriteKittiDisparity(const std::string& path, const cv::Mat1f& disparity);

/// Depth in millimetres in a 16-bit PNG (7-Scenes), 0 = invalid; returns metres. Values of 65535
/// are treated as invalid (7-Scenes marks missing depth so).
cv::Mat1f ReadDepthPngMm(const std::string& path);
/// The same with `units_per_m` units a metre (1000 = mm; TUM RGB-D: 5000), > 0.
cv::Mat1f ReadDepthPng(const std::string& path, double units_per_m);
/// Writes depth in metres as 16-bit millimetres; invalid or beyond 65.534 m -> 0.
void WriteDepthPngMm(const std::string& path, const cv::Mat1f& depth_m);

/// Reads any disparity map by its extension: .pfm as floats, otherwise an integer image divided
/// by `scale` (use 256 for KITTI).
cv::Mat1f ReadDisparity(const std::string& path, double scale = 1.0);

}  // namespace io
}  // namespace stereoplanes
