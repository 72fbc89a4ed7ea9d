#include "stereoplanes/io/disparity_io.h"

#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/image_io.h"

namespace stereoplanes::io {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

cv::Mat ReadIntegerImage(const std::string& path) {
  ImageReadOptions opt;
  opt.mode = ImageMode::kUnchanged;
  cv::Mat img = ReadImage(path, opt);
  if (img.channels() == 3 || img.channels() == 4) {
    // Some tools save disparity as an RGB image with equal channels: take the first.
    cv::Mat first;
    cv::extractChannel(img, first, 0);
    img = first;
  }
  if (img.channels() != 1 || (img.depth() != CV_8U && img.depth() != CV_16U)) {
    ThrowBadInput(path + ": expected an 8- or 16-bit single-channel image");
  }
  return img;
}

cv::Mat1f Scaled(const cv::Mat& img, double scale, bool treat_65535_invalid) {
  cv::Mat1f out(img.size());
  for (int y = 0; y < img.rows; ++y) {
    float* o = out[y];
    for (int x = 0; x < img.cols; ++x) {
      const double v = img.depth() == CV_8U ? img.at<uchar>(y, x) : img.at<std::uint16_t>(y, x);
      const bool invalid = v == 0 || (treat_65535_invalid && v == 65535);
      o[x] = invalid ? kInf : static_cast<float>(v / scale);
    }
  }
  return out;
}

cv::Mat EncodeScaled(const std::string& path, const cv::Mat1f& map, double scale, int depth) {
  const double max_value = depth == CV_8U ? 255.0 : 65535.0;
  cv::Mat out(map.size(), CV_MAKETYPE(depth, 1));
  for (int y = 0; y < map.rows; ++y) {
    for (int x = 0; x < map.cols; ++x) {
      const float d = map(y, x);
      double v = 0;
      if (IsValidDisparity(d)) {
        v = std::round(static_cast<double>(d) * scale);
        if (v > max_value) {
          std::ostringstream s;
          s << path << ": value " << d << " at (" << x << ", " << y << ") times scale " << scale
            << " does not fit in " << (depth == CV_8U ? 8 : 16) << " bits";
          ThrowRuntime(s.str());
        }
        if (v < 1) v = 1;  // keep a valid pixel distinguishable from "invalid"
      }
      if (depth == CV_8U) {
        out.at<uchar>(y, x) = static_cast<uchar>(v);
      } else {
        out.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(v);
      }
    }
  }
  return out;
}

}  // namespace

cv::Mat1f ReadPfm(const std::string& path) {
  const std::string bytes = ReadFile(path);
  std::size_t i = 0;
  auto token = [&]() {
    while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
    std::string t;
    while (i < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[i]))) t += bytes[i++];
    return t;
  };
  const std::string magic = token();
  if (magic != "Pf" && magic != "PF") ThrowBadInput(path + ": not a PFM file (no Pf/PF magic)");
  const int channels = magic == "PF" ? 3 : 1;
  const std::string tw = token(), th = token(), ts = token();
  char* end = nullptr;
  const long w = std::strtol(tw.c_str(), &end, 10);
  const bool w_ok = !tw.empty() && *end == '\0';
  const long h = std::strtol(th.c_str(), &end, 10);
  const bool h_ok = !th.empty() && *end == '\0';
  const double scale = std::strtod(ts.c_str(), &end);
  const bool s_ok = !ts.empty() && *end == '\0';
  if (!w_ok || !h_ok || !s_ok || w <= 0 || h <= 0 || w > (1L << 20) || h > (1L << 20) ||
      !std::isfinite(scale) || scale == 0) {
    ThrowBadInput(path + ": malformed PFM header");
  }
  if (i >= bytes.size()) ThrowBadInput(path + ": truncated PFM (no data)");
  ++i;  // the single whitespace character that ends the header
  const std::size_t need = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * channels * 4;
  if (bytes.size() - i < need) {
    ThrowBadInput(path + ": truncated PFM: " + std::to_string(bytes.size() - i) + " data bytes, " +
                  std::to_string(need) + " expected for " + tw + "x" + th);
  }
  const bool little = scale < 0;
  const bool swap = little != (std::endian::native == std::endian::little);
  cv::Mat1f out(static_cast<int>(h), static_cast<int>(w));
  const char* data = bytes.data() + i;
  for (int y = 0; y < out.rows; ++y) {
    float* row = out[out.rows - 1 - y];  // PFM rows run bottom to top
    for (int x = 0; x < out.cols; ++x) {
      std::uint32_t u;
      std::memcpy(&u, data + ((static_cast<std::size_t>(y) * w + x) * channels) * 4, 4);
      if (swap) u = __builtin_bswap32(u);
      std::memcpy(&row[x], &u, 4);
    }
  }
  return out;
}

void WritePfm(const std::string& path, const cv::Mat1f& map) {
  std::string bytes = "Pf\n" + std::to_string(map.cols) + " " + std::to_string(map.rows) + "\n-1\n";
  const std::size_t header = bytes.size();
  bytes.resize(header + static_cast<std::size_t>(map.cols) * map.rows * 4);
  for (int y = 0; y < map.rows; ++y) {
    const float* row = map[map.rows - 1 - y];
    for (int x = 0; x < map.cols; ++x) {
      std::uint32_t u;
      std::memcpy(&u, &row[x], 4);
      if constexpr (std::endian::native != std::endian::little) u = __builtin_bswap32(u);
      std::memcpy(&bytes[header + (static_cast<std::size_t>(y) * map.cols + x) * 4], &u, 4);
    }
  }
  WriteFileAtomically(path, bytes);
}

cv::Mat1f ReadScaledDisparity(const std::string& path, double scale) {
  if (!(scale > 0) || !std::isfinite(scale)) {
    ThrowInvalidArgument(path + ": disparity scale " + std::to_string(scale) + " must be > 0");
  }
  return Scaled(ReadIntegerImage(path), scale, false);
}

void WriteScaledDisparity(const std::string& path, const cv::Mat1f& disparity, double scale,
                          bool force_8bit) {
  const cv::Mat img = EncodeScaled(path, disparity, scale, force_8bit ? CV_8U : CV_16U);
  WriteImage(path, img);
}

cv::Mat1f ReadKittiDisparity(const std::string& path) {
  return Scaled(ReadIntegerImage(path), 256.0, false);
}

void WriteKittiDisparity(const std::string& path, const cv::Mat1f& disparity) {
  WriteScaledDisparity(path, disparity, 256.0);
}

cv::Mat1f ReadDepthPngMm(const std::string& path) { return ReadDepthPng(path, 1000.0); }

cv::Mat1f ReadDepthPng(const std::string& path, double units_per_m) {
  if (!(units_per_m > 0)) ThrowInvalidArgument(path + ": depth units per metre must be > 0");
  const cv::Mat img = ReadIntegerImage(path);
  if (img.depth() != CV_16U || img.channels() != 1) {
    ThrowBadInput(path + ": a depth PNG must be 16-bit, one channel");
  }
  return Scaled(img, units_per_m, true);
}

void WriteDepthPngMm(const std::string& path, const cv::Mat1f& depth_m) {
  cv::Mat1f clipped = depth_m.clone();
  for (float& z : clipped) {
    if (!IsValidDepth(z) || z * 1000.0f > 65534.0f) z = kInf;
  }
  WriteScaledDisparity(path, clipped, 1000.0);
}

cv::Mat1f ReadDisparity(const std::string& path, double scale) {
  if (LowerExtension(path) == "pfm") return ReadPfm(path);
  return ReadScaledDisparity(path, scale);
}

}  // namespace stereoplanes::io
