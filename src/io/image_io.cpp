#include "stereoplanes/io/image_io.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"

namespace stereoplanes::io {
namespace {

std::vector<unsigned char> ReadPrefix(const std::string& path, std::size_t n) {
  std::ifstream f(path, std::ios::binary);
  if (!f) ThrowBadInput(path + ": cannot be read");
  std::vector<unsigned char> buf(n);
  f.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(n));
  buf.resize(static_cast<std::size_t>(f.gcount()));
  return buf;
}

std::vector<unsigned char> ReadSuffix(const std::string& path, std::size_t n) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) ThrowBadInput(path + ": cannot be read");
  const std::streamoff size = f.tellg();
  const std::streamoff start = std::max<std::streamoff>(0, size - static_cast<std::streamoff>(n));
  f.seekg(start);
  std::vector<unsigned char> buf(static_cast<std::size_t>(size - start));
  f.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  buf.resize(static_cast<std::size_t>(f.gcount()));
  return buf;
}

// A PNG ends with its IEND chunk, a JPEG with its end-of-image marker. A file cut short (an
// interrupted copy) has neither: libpng then prints its own error on the terminal, and libjpeg
// warns and returns the image with its missing rows grey — a wrong image, not an error. Both are
// refused here, before decoding. (A few bytes after the end are allowed.)
void RequireComplete(const std::string& path, const std::vector<unsigned char>& head) {
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const bool png = head.size() >= 8 && std::memcmp(head.data(), kPng, 8) == 0;
  const bool jpeg = head.size() >= 3 && head[0] == 0xFF && head[1] == 0xD8;
  if (!png && !jpeg) return;
  const std::vector<unsigned char> tail = ReadSuffix(path, 64);
  const auto contains = [&](const unsigned char* pat, std::size_t n) {
    return std::search(tail.begin(), tail.end(), pat, pat + n) != tail.end();
  };
  static const unsigned char kIend[8] = {'I', 'E', 'N', 'D', 0xAE, 0x42, 0x60, 0x82};
  static const unsigned char kEoi[2] = {0xFF, 0xD9};
  if (png && !contains(kIend, 8))
    ThrowBadInput(path + ": truncated PNG (no IEND chunk at its end)");
  if (jpeg && !contains(kEoi, 2)) {
    ThrowBadInput(path + ": truncated JPEG (no end-of-image marker at its end)");
  }
}

// Parses whitespace-separated header tokens of a PNM/PFM file, skipping '#' comments.
bool NextToken(const std::vector<unsigned char>& b, std::size_t& i, std::string& tok) {
  tok.clear();
  while (i < b.size()) {
    if (b[i] == '#') {
      while (i < b.size() && b[i] != '\n') ++i;
    } else if (std::isspace(b[i])) {
      ++i;
    } else {
      break;
    }
  }
  while (i < b.size() && !std::isspace(b[i]) && b[i] != '#')
    tok.push_back(static_cast<char>(b[i++]));
  return !tok.empty();
}

int ParseDimension(const std::string& path, const std::string& tok) {
  char* end = nullptr;
  const long v = std::strtol(tok.c_str(), &end, 10);
  if (tok.empty() || *end != '\0' || v <= 0 || v > (1L << 24)) {
    ThrowBadInput(path + ": header has an invalid image dimension '" + tok + "'");
  }
  return static_cast<int>(v);
}

}  // namespace

std::optional<cv::Size> ProbeImageSize(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) ThrowBadInput(path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) ThrowBadInput(path + ": is a directory");
  const std::vector<unsigned char> b = ReadPrefix(path, 64 * 1024);
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() >= 8 && std::memcmp(b.data(), kPng, 8) == 0) {
    if (b.size() < 24) ThrowBadInput(path + ": truncated PNG header");
    auto be32 = [&](std::size_t o) {
      return (static_cast<std::uint32_t>(b[o]) << 24) |
             (static_cast<std::uint32_t>(b[o + 1]) << 16) |
             (static_cast<std::uint32_t>(b[o + 2]) << 8) | b[o + 3];
    };
    const std::uint32_t w = be32(16), h = be32(20);
    if (w == 0 || h == 0 || w > (1u << 24) || h > (1u << 24)) {
      ThrowBadInput(path + ": PNG header has an invalid size");
    }
    return cv::Size(static_cast<int>(w), static_cast<int>(h));
  }
  if (b.size() >= 2 && b[0] == 'P' &&
      ((b[1] >= '1' && b[1] <= '6') || b[1] == 'f' || b[1] == 'F') &&
      (b.size() < 3 || std::isspace(b[2]))) {
    std::size_t i = 2;
    std::string tw, th;
    if (!NextToken(b, i, tw) || !NextToken(b, i, th)) {
      ThrowBadInput(path + ": truncated PNM/PFM header");
    }
    return cv::Size(ParseDimension(path, tw), ParseDimension(path, th));
  }
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8) {
    // Walk the JPEG markers up to the first start-of-frame.
    std::size_t i = 2;
    while (i + 9 < b.size()) {
      if (b[i] != 0xFF) ThrowBadInput(path + ": malformed JPEG marker stream");
      const unsigned char m = b[i + 1];
      if (m == 0xFF) {
        ++i;
        continue;
      }
      const std::size_t len = (static_cast<std::size_t>(b[i + 2]) << 8) | b[i + 3];
      const bool sof = (m >= 0xC0 && m <= 0xCF) && m != 0xC4 && m != 0xC8 && m != 0xCC;
      if (sof) {
        const int h = (b[i + 5] << 8) | b[i + 6];
        const int w = (b[i + 7] << 8) | b[i + 8];
        if (w <= 0 || h <= 0) ThrowBadInput(path + ": JPEG header has an invalid size");
        return cv::Size(w, h);
      }
      i += 2 + len;
    }
    return std::nullopt;  // marker beyond the prefix: let the decoder decide
  }
  return std::nullopt;
}

cv::Mat ReadImage(const std::string& path, const ImageReadOptions& options) {
  if (const auto size = ProbeImageSize(path)) {
    const std::int64_t pixels = static_cast<std::int64_t>(size->width) * size->height;
    if (pixels > options.max_pixels) {
      ThrowBadInput(path + ": image is " + std::to_string(size->width) + "x" +
                    std::to_string(size->height) + " = " + std::to_string(pixels) +
                    " pixels, more than the limit of " + std::to_string(options.max_pixels));
    }
  }
  RequireComplete(path, ReadPrefix(path, 8));
  int flags = cv::IMREAD_COLOR;
  if (options.mode == ImageMode::kGrey) flags = cv::IMREAD_GRAYSCALE;
  if (options.mode == ImageMode::kUnchanged) flags = cv::IMREAD_UNCHANGED;
  cv::Mat img;
  try {
    img = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    ThrowBadInput(path + ": cannot be decoded as an image (" + e.err + ")");
  }
  if (img.empty()) ThrowBadInput(path + ": cannot be decoded as an image");
  if (static_cast<std::int64_t>(img.cols) * img.rows > options.max_pixels) {
    ThrowBadInput(path + ": image has more pixels than the limit of " +
                  std::to_string(options.max_pixels));
  }
  return img;
}

void WriteImage(const std::string& path, const cv::Mat& image) {
  if (image.empty()) ThrowRuntime(path + ": refusing to write an empty image");
  WriteAtomically(path, [&](const std::string& tmp) {
    bool ok = false;
    try {
      ok = cv::imwrite(tmp, image);
    } catch (const cv::Exception& e) {
      ThrowRuntime(path + ": cannot be written (" + e.err + ")");
    }
    if (!ok) ThrowRuntime(path + ": cannot be written");
  });
}

void WriteLabelImage(const std::string& path, const cv::Mat1i& labels) {
  cv::Mat1w out(labels.size());
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const int l = labels(y, x);
      if (l < -1 || l > 65534) {
        ThrowRuntime(path + ": label " + std::to_string(l) + " does not fit a 16-bit label image");
      }
      out(y, x) = static_cast<std::uint16_t>(l + 1);
    }
  }
  WriteImage(path, out);
}

cv::Mat1i ReadLabelImage(const std::string& path) {
  ImageReadOptions opt;
  opt.mode = ImageMode::kUnchanged;
  const cv::Mat img = ReadImage(path, opt);
  if (img.channels() != 1 || (img.depth() != CV_8U && img.depth() != CV_16U)) {
    ThrowBadInput(path + ": a label image must be 8- or 16-bit with one channel");
  }
  cv::Mat1i labels;
  img.convertTo(labels, CV_32S);
  labels -= 1;
  return labels;
}

}  // namespace stereoplanes::io
