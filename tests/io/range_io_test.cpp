// Ranging files: the samples CSV and the curve JSON.
#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/range_io.h"
#include "test_util.h"

namespace {

using namespace stereoplanes;
using stereoplanes::testing::TempDir;

std::string MessageOf(const std::string& text) {
  try {
    io::ParseRangeSamples(text, "s.csv");
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    return e.what();
  }
  return "";
}

TEST(RangeIo, SamplesParseAndRoundTrip) {
  const auto s =
      io::ParseRangeSamples("# rig A\ndisparity_px, distance_m\n216.7,0.15\n\n31.0,1.05\r\n", "x");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s[0].disparity_px, 216.7);
  EXPECT_DOUBLE_EQ(s[1].distance_m, 1.05);
  TempDir dir;
  io::WriteRangeSamples(dir / "s.csv", s);
  const auto back = io::ReadRangeSamples(dir / "s.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[1].disparity_px, 31.0);
}

TEST(RangeIo, SampleErrorsNameTheLine) {
  EXPECT_NE(MessageOf("d,z\n1,2\n").find("s.csv:1: the header must be"), std::string::npos);
  EXPECT_NE(MessageOf("disparity_px,distance_m\n1,2\n3;4\n").find("s.csv:3"), std::string::npos);
  EXPECT_NE(MessageOf("disparity_px,distance_m\n1,x\n").find("s.csv:2"), std::string::npos);
  EXPECT_NE(MessageOf("disparity_px,distance_m\n1,2,3\n").find("s.csv:2"), std::string::npos);
  EXPECT_NE(MessageOf("").find("empty"), std::string::npos);
}

TEST(RangeIo, CurveRoundTripsAndBadDocumentsAreRefused) {
  std::vector<range::RangeSample> s;
  for (double d = 30; d <= 200; d += 10) s.push_back({d, 32.5 / (d + 0.2)});
  const range::RangeCurve c = range::FitRangeCurve(s, {});
  const nlohmann::json j = io::RangeCurveToJson(c);
  const range::RangeCurve back = io::RangeCurveFromJson(j, "c.json");
  EXPECT_EQ(back.model, c.model);
  EXPECT_EQ(back.parameters, c.parameters);
  EXPECT_DOUBLE_EQ(back.Evaluate(77), c.Evaluate(77));
  EXPECT_DOUBLE_EQ(back.max_disparity_px, 200);
  nlohmann::json bad = j;
  bad["parameters"] = {1.0, 2.0};
  EXPECT_THROW(io::RangeCurveFromJson(bad, "c.json"), Error);
  bad = j;
  bad["schema"] = "stereoplanes.scene";
  EXPECT_THROW(io::RangeCurveFromJson(bad, "c.json"), Error);
  bad = j;
  bad["model"] = "spline";
  try {
    io::RangeCurveFromJson(bad, "c.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("c.json"), std::string::npos);
  }
}

}  // namespace
