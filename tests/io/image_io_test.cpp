#include "stereoplanes/io/image_io.h"

#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;

cv::Mat3b Pattern(int w, int h) {
  cv::Mat3b img(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      img(y, x) = cv::Vec3b(static_cast<uchar>(x * 7), static_cast<uchar>(y * 5),
                            static_cast<uchar>((x + y) * 3));
    }
  }
  return img;
}

TEST(ImageIo, LosslessFormatsRoundTripColourAndGrey) {
  TempDir dir;
  const cv::Mat3b colour = Pattern(37, 23);
  cv::Mat1b grey(23, 37);
  for (int i = 0; i < static_cast<int>(grey.total()); ++i) grey(i) = static_cast<uchar>(i * 13);
  for (const char* ext : {"png", "ppm"}) {
    const std::string p = dir / (std::string("c.") + ext);
    WriteImage(p, colour);
    EXPECT_EQ(cv::norm(ReadImage(p), colour, cv::NORM_INF), 0) << ext;
    EXPECT_EQ(ProbeImageSize(p), cv::Size(37, 23));
  }
  for (const char* ext : {"png", "pgm"}) {
    const std::string p = dir / (std::string("g.") + ext);
    WriteImage(p, grey);
    ImageReadOptions o;
    o.mode = ImageMode::kGrey;
    EXPECT_EQ(cv::norm(ReadImage(p, o), grey, cv::NORM_INF), 0) << ext;
  }
  cv::Mat1w wide(5, 4, std::uint16_t{40000});
  WriteImage(dir / "w.png", wide);
  ImageReadOptions o;
  o.mode = ImageMode::kUnchanged;
  const cv::Mat back = ReadImage(dir / "w.png", o);
  EXPECT_EQ(back.depth(), CV_16U);
  EXPECT_EQ(cv::norm(back, wide, cv::NORM_INF), 0);
}

TEST(ImageIo, JpegRoundTripsWithinCompressionError) {
  TempDir dir;
  cv::Mat3b smooth(64, 80);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 80; ++x) smooth(y, x) = cv::Vec3b(x * 3, y * 3, 128);
  }
  WriteImage(dir / "a.jpg", smooth);
  EXPECT_EQ(ProbeImageSize(dir / "a.jpg"), cv::Size(80, 64));
  const cv::Mat back = ReadImage(dir / "a.jpg");
  EXPECT_LT(cv::norm(back, smooth, cv::NORM_L1) / smooth.total() / 3, 3.0);
}

TEST(ImageIo, RefusesMissingUndecodableAndTooLargeImages) {
  TempDir dir;
  EXPECT_THROW(ReadImage(dir / "none.png"), Error);
  {
    std::ofstream f(dir / "junk.png");
    f << "not an image";
  }
  EXPECT_THROW(ReadImage(dir / "junk.png"), Error);
  // A PGM header that claims 100000 x 100000 pixels is refused before decoding.
  {
    std::ofstream f(dir / "huge.pgm", std::ios::binary);
    f << "P5\n100000 100000\n255\n" << std::string(16, '\0');
  }
  try {
    ReadImage(dir / "huge.pgm");
    FAIL() << "huge image accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("more than the limit"), std::string::npos) << e.what();
  }
  // A truncated PNG signature + header.
  {
    std::ofstream f(dir / "trunc.png", std::ios::binary);
    f << "\x89PNG\r\n\x1a\n\0\0";
  }
  EXPECT_THROW(ReadImage(dir / "trunc.png"), Error);
}

// A file cut short (an interrupted copy) is an error naming the file, not an image with grey
// rows (libjpeg) nor a message of the decoder's own on the terminal (libpng); a complete file
// with a few bytes after its end still reads.
TEST(ImageIo, RefusesImagesCutShort) {
  TempDir dir;
  cv::Mat3b img(60, 80);
  cv::randu(img, 0, 255);
  for (const std::string ext : {"png", "jpg"}) {
    const std::string full = dir / ("full." + ext), cut = dir / ("cut." + ext),
                      padded = dir / ("padded." + ext);
    WriteImage(full, img);
    std::ifstream in(full, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 200u);
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
    std::ofstream(padded, std::ios::binary) << bytes << std::string(5, '\0');
    try {
      ReadImage(cut);
      FAIL() << ext << ": a file cut short was read";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(cut), std::string::npos) << e.what();
    }
    EXPECT_EQ(ReadImage(padded).size(), img.size()) << ext;
  }
}

TEST(ImageIo, LabelImagesRoundTripWithNone) {
  TempDir dir;
  cv::Mat1i labels(4, 5, -1);
  labels(1, 2) = 0;
  labels(3, 4) = 65534;
  WriteLabelImage(dir / "l.png", labels);
  EXPECT_EQ(cv::countNonZero(ReadLabelImage(dir / "l.png") != labels), 0);
  labels(0, 0) = 70000;
  EXPECT_THROW(WriteLabelImage(dir / "bad.png", labels), Error);
  EXPECT_EQ(dir.Count(), 1u);  // nothing partial of the failed write
}

}  // namespace
}  // namespace stereoplanes::io
