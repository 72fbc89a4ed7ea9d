// Images through OpenCV (PNG, JPEG, PPM/PGM, and whatever else imgcodecs reads), with the size
// checked from the file header before anything is decoded.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace stereoplanes::io {

enum class ImageMode {
  kColor,      ///< 8-bit BGR
  kGrey,       ///< 8-bit single channel
  kUnchanged,  ///< as stored (16-bit PNGs stay 16-bit)
};

struct ImageReadOptions {
  ImageMode mode = ImageMode::kColor;
  /// Largest accepted image, in pixels (width x height); bigger images are refused before
  /// decoding. Default 150 Mpx: 150e6 * 3 channels of 8 bit is ~450 MB plus the pipeline's maps.
  std::int64_t max_pixels = 150'000'000;
};

/// Width and height from the header of a PNG, PNM (P1-P6), PFM or JPEG file; nullopt for other
/// formats. Throws Error(kBadInput) for a missing file or a header that claims to be one of these
/// formats but is truncated or malformed.
std::optional<cv::Size> ProbeImageSize(const std::string& path);

/// Reads an image. Throws Error(kBadInput) naming the path when the file is missing, cannot be
/// decoded, or is larger than max_pixels.
cv::Mat ReadImage(const std::string& path, const ImageReadOptions& options = {});
/// Writes an image atomically in the format its extension names. Throws on failure.
void WriteImage(const std::string& path, const cv::Mat& image);

/// Label images (plane or region ids, CV_32S, -1 = none) as 16-bit PNG storing id + 1, so that
/// 0 means "none". Ids must be in [-1, 65534]; Error(kRuntime) otherwise.
void WriteLabelImage(const std::string& path, const cv::Mat1i& labels);
/// Reads a label PNG written by WriteLabelImage (8- or 16-bit, value - 1).
cv::Mat1i ReadLabelImage(const std::string& path);

}  // namespace stereoplanes::io
