// Range curves: exact recovery of each model, the error table's figures, and bad samples.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/range/curve.h"

namespace {

using namespace stereoplanes;
using namespace stereoplanes::range;

std::vector<RangeSample> From(double (*z)(double), double d0, double d1, int n) {
  std::vector<RangeSample> s;
  for (int k = 0; k < n; ++k) {
    const double d = d0 + (d1 - d0) * k / (n - 1);
    s.push_back({d, z(d)});
  }
  return s;
}

double Inverse(double d) { return 32.5 / (d + 0.4) + 0.01; }
double Power(double d) { return 30.0 * std::pow(d, -0.98); }
double Quadratic(double d) { return 2.0 - 0.03 * d + 0.0001 * d * d; }

ErrorKind KindOf(const std::function<void()>& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const Error& e) {
    if (message) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "no error";
  return ErrorKind::kRuntime;
}

TEST(Curve, InverseModelRecoversTheGeometry) {
  const auto s = From(Inverse, 30, 220, 24);
  const RangeCurve c = FitRangeCurve(s, {});
  ASSERT_EQ(c.parameters.size(), 3u);
  EXPECT_NEAR(c.parameters[0], 32.5, 1e-4);
  EXPECT_NEAR(c.parameters[1], -0.4, 1e-4);
  EXPECT_NEAR(c.parameters[2], 0.01, 1e-6);
  EXPECT_LT(c.rms_m, 1e-7);
  EXPECT_LT(c.max_error_percent, 1e-5);
  EXPECT_LT(c.loo_rms_m, 1e-6);
  EXPECT_DOUBLE_EQ(c.min_disparity_px, 30);
  EXPECT_DOUBLE_EQ(c.max_disparity_px, 220);
  EXPECT_NEAR(c.Evaluate(100), Inverse(100), 1e-7);
  EXPECT_NEAR(c.Slope(100), -32.5 / (100.4 * 100.4), 1e-7);
  EXPECT_TRUE(c.InCalibratedRange(100));
  EXPECT_FALSE(c.InCalibratedRange(20));
}

TEST(Curve, PolynomialAndPowerModels) {
  CurveFitOptions o;
  o.model = CurveModel::kPolynomial;
  o.degree = 2;
  const RangeCurve q = FitRangeCurve(From(Quadratic, 10, 80, 10), o);
  EXPECT_NEAR(q.Evaluate(55), Quadratic(55), 1e-9);
  EXPECT_NEAR(q.Slope(55), -0.03 + 0.0002 * 55, 1e-9);
  o.model = CurveModel::kPowerLaw;
  const RangeCurve p = FitRangeCurve(From(Power, 30, 220, 12), o);
  EXPECT_NEAR(p.parameters[0], 30, 1e-6);
  EXPECT_NEAR(p.parameters[1], -0.98, 1e-8);
}

TEST(Curve, TheDataChooseTheModel) {
  const std::vector<RangeCurve> all = FitAllRangeCurves(From(Inverse, 30, 220, 13));
  ASSERT_GE(all.size(), 3u);
  EXPECT_EQ(all.front().model, CurveModel::kInverse);
  for (std::size_t k = 1; k < all.size(); ++k) EXPECT_LE(all[k - 1].loo_rms_m, all[k].loo_rms_m);
}

TEST(Curve, FewerSamplesThanParameters) {
  std::string m;
  const auto s = From(Inverse, 30, 220, 2);
  EXPECT_EQ(KindOf([&] { FitRangeCurve(s, {}); }, &m), ErrorKind::kBadInput);
  EXPECT_NE(m.find("2 samples are fewer than the 3 parameters of the inverse model"),
            std::string::npos)
      << m;
  CurveFitOptions o;
  o.model = CurveModel::kPowerLaw;
  EXPECT_NO_THROW(FitRangeCurve(s, o));
}

TEST(Curve, NonMonotonicAndNonPositiveSamples) {
  std::string m;
  std::vector<RangeSample> s = {{30, 1.0}, {40, 0.8}, {50, 0.85}, {60, 0.5}};
  EXPECT_EQ(KindOf([&] { FitRangeCurve(s, {}); }, &m), ErrorKind::kBadInput);
  EXPECT_NE(m.find("not monotonic"), std::string::npos) << m;
  EXPECT_NE(m.find("sample 2"), std::string::npos) << m;
  s = {{30, 1.0}, {30, 0.8}, {50, 0.6}};
  EXPECT_EQ(KindOf([&] { FitRangeCurve(s, {}); }), ErrorKind::kBadInput);
  s = {{30, 1.0}, {-4, 0.8}, {50, 0.6}};
  EXPECT_EQ(KindOf([&] { FitRangeCurve(s, {}); }, &m), ErrorKind::kBadInput);
  EXPECT_NE(m.find("sample 2"), std::string::npos) << m;
}

TEST(Curve, AFitThatRisesIsRefused) {
  // A steep fall then a plateau: a cubic through these overshoots and rises at the end.
  const std::vector<RangeSample> s = {{10, 3.0}, {11, 1.0}, {12, 0.99}, {13, 0.98}, {40, 0.97}};
  CurveFitOptions o;
  o.model = CurveModel::kPolynomial;
  o.degree = 3;
  std::string m;
  EXPECT_EQ(KindOf([&] { FitRangeCurve(s, o); }, &m), ErrorKind::kRuntime);
  EXPECT_NE(m.find("not a falling"), std::string::npos) << m;
}

}  // namespace
