#include "stereoplanes/io/disparity_io.h"

#include <cstring>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/image_io.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;
constexpr float kInf = std::numeric_limits<float>::infinity();

cv::Mat1f Ramp(int w, int h) {
  cv::Mat1f d(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) d(y, x) = 0.25f * x + 0.125f * y + 1.0f;
  }
  d(1, 2) = kInf;  // invalid
  return d;
}

bool SameMaps(const cv::Mat1f& a, const cv::Mat1f& b, float tol) {
  if (a.size() != b.size()) return false;
  for (int i = 0; i < static_cast<int>(a.total()); ++i) {
    const bool va = IsValidDisparity(a(i)), vb = IsValidDisparity(b(i));
    if (va != vb) return false;
    if (va && std::abs(a(i) - b(i)) > tol) return false;
  }
  return true;
}

TEST(DisparityIo, PfmRoundTripsExactlyWithInvalidPixels) {
  TempDir dir;
  const cv::Mat1f d = Ramp(13, 7);
  WritePfm(dir / "d.pfm", d);
  const cv::Mat1f back = ReadPfm(dir / "d.pfm");
  EXPECT_TRUE(SameMaps(d, back, 0));
  EXPECT_TRUE(std::isinf(back(1, 2)));
  // Rows are stored bottom to top: the first data float is the last row's first pixel.
  const std::string bytes = [&] {
    std::ifstream f(dir / "d.pfm", std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }();
  float first;
  std::memcpy(&first, bytes.data() + bytes.size() - 13 * 7 * 4, 4);
  EXPECT_EQ(first, d(6, 0));
}

TEST(DisparityIo, ReadsBigEndianAndColourPfm) {
  TempDir dir;
  {
    std::ofstream f(dir / "be.pfm", std::ios::binary);
    f << "Pf\n2 1\n1.0\n";
    const unsigned char v[8] = {0x3f, 0x80, 0, 0, 0x40, 0x00, 0, 0};  // 1.0f, 2.0f big-endian
    f.write(reinterpret_cast<const char*>(v), 8);
  }
  const cv::Mat1f be = ReadPfm(dir / "be.pfm");
  EXPECT_EQ(be(0, 0), 1.0f);
  EXPECT_EQ(be(0, 1), 2.0f);
  {
    std::ofstream f(dir / "c.pfm", std::ios::binary);
    f << "PF\n1 1\n-1\n";
    const float v[3] = {5.0f, 6.0f, 7.0f};
    f.write(reinterpret_cast<const char*>(v), 12);
  }
  EXPECT_EQ(ReadPfm(dir / "c.pfm")(0, 0), 5.0f);
}

TEST(DisparityIo, TruncatedOrMalformedPfmIsBadInput) {
  TempDir dir;
  {
    std::ofstream f(dir / "t.pfm", std::ios::binary);
    f << "Pf\n10 10\n-1\n" << std::string(40, '\0');
  }
  try {
    ReadPfm(dir / "t.pfm");
    FAIL() << "truncated PFM accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("truncated PFM"), std::string::npos);
  }
  {
    std::ofstream f(dir / "m.pfm", std::ios::binary);
    f << "Pf\nabc 10\n-1\n";
  }
  EXPECT_THROW(ReadPfm(dir / "m.pfm"), Error);
  EXPECT_THROW(ReadPfm(dir / "missing.pfm"), Error);
}

TEST(DisparityIo, ScaledKittiAndDepthRoundTripWithinQuantisation) {
  TempDir dir;
  const cv::Mat1f d = Ramp(21, 9);
  WriteScaledDisparity(dir / "s.png", d, 8.0);
  EXPECT_TRUE(SameMaps(d, ReadScaledDisparity(dir / "s.png", 8.0), 0.5f / 8));
  WriteScaledDisparity(dir / "s.pgm", d, 4.0, /*force_8bit=*/true);
  EXPECT_TRUE(SameMaps(d, ReadScaledDisparity(dir / "s.pgm", 4.0), 0.5f / 4));
  WriteKittiDisparity(dir / "k.png", d);
  EXPECT_TRUE(SameMaps(d, ReadKittiDisparity(dir / "k.png"), 0.5f / 256));
  cv::Mat1f depth = d * 0.5f;
  WriteDepthPngMm(dir / "z.png", depth);
  EXPECT_TRUE(SameMaps(depth, ReadDepthPngMm(dir / "z.png"), 0.0005f + 1e-6f));
  // Values that do not fit are refused, and no file is left behind.
  cv::Mat1f big(2, 2, 1000.0f);
  EXPECT_THROW(WriteScaledDisparity(dir / "big.png", big, 256.0), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "big.png"));
}

TEST(DisparityIo, SevenScenesMissingDepthIsInvalid) {
  TempDir dir;
  cv::Mat1w raw(2, 2, std::uint16_t{1500});
  raw(0, 0) = 65535;
  raw(0, 1) = 0;
  WriteImage(dir / "d.png", raw);
  const cv::Mat1f z = ReadDepthPngMm(dir / "d.png");
  EXPECT_FALSE(IsValidDepth(z(0, 0)));
  EXPECT_FALSE(IsValidDepth(z(0, 1)));
  EXPECT_FLOAT_EQ(z(1, 1), 1.5f);
}

}  // namespace
}  // namespace stereoplanes::io
