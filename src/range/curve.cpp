#include "stereoplanes/range/curve.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>

#include "stereoplanes/core/error.h"

namespace stereoplanes::range {

const char* ToString(CurveModel m) {
  switch (m) {
    case CurveModel::kInverse:
      return "inverse";
    case CurveModel::kPolynomial:
      return "polynomial";
    case CurveModel::kPowerLaw:
      return "power";
  }
  return "inverse";
}

CurveModel CurveModelFromString(const std::string& s) {
  for (auto m : {CurveModel::kInverse, CurveModel::kPolynomial, CurveModel::kPowerLaw}) {
    if (s == ToString(m)) return m;
  }
  ThrowInvalidArgument("curve model '" + s + "' is not one of inverse, polynomial, power");
}

void CurveFitOptions::Check() const {
  CheckOption(degree >= 1 && degree <= 8, "CurveFitOptions.degree", degree, "must be in [1, 8]");
}

int CurveFitOptions::ParameterCount() const {
  switch (model) {
    case CurveModel::kInverse:
      return 3;
    case CurveModel::kPolynomial:
      return degree + 1;
    case CurveModel::kPowerLaw:
      return 2;
  }
  return 3;
}

double RangeCurve::Evaluate(double d) const {
  const std::vector<double>& p = parameters;
  switch (model) {
    case CurveModel::kInverse:
      if (!(d > p[1])) return std::numeric_limits<double>::quiet_NaN();
      return p[0] / (d - p[1]) + p[2];
    case CurveModel::kPolynomial: {
      const double t = (d - centre_px) / half_range_px;
      double z = 0;
      for (int k = degree; k >= 0; --k) z = z * t + p[k];
      return z;
    }
    case CurveModel::kPowerLaw:
      if (!(d > 0)) return std::numeric_limits<double>::quiet_NaN();
      return p[0] * std::pow(d, p[1]);
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double RangeCurve::Slope(double d) const {
  const std::vector<double>& p = parameters;
  switch (model) {
    case CurveModel::kInverse:
      return -p[0] / ((d - p[1]) * (d - p[1]));
    case CurveModel::kPolynomial: {
      const double t = (d - centre_px) / half_range_px;
      double s = 0;
      for (int k = degree; k >= 1; --k) s = s * t + k * p[k];
      return s / half_range_px;
    }
    case CurveModel::kPowerLaw:
      return p[0] * p[1] * std::pow(d, p[1] - 1);
  }
  return std::numeric_limits<double>::quiet_NaN();
}

bool RangeCurve::InCalibratedRange(double d) const {
  return d >= min_disparity_px && d <= max_disparity_px;
}

void RangeCurve::Check(const std::string& source) const {
  if (model == CurveModel::kPolynomial && (degree < 1 || degree > 8)) {
    ThrowBadInput(source + ": a polynomial curve's degree must be in [1, 8]");
  }
  const CurveFitOptions o{model, model == CurveModel::kPolynomial ? degree : 3};
  if (static_cast<int>(parameters.size()) != o.ParameterCount()) {
    ThrowBadInput(source + ": the " + ToString(model) + " model needs " +
                  std::to_string(o.ParameterCount()) + " parameters, not " +
                  std::to_string(parameters.size()));
  }
  if (!(half_range_px > 0)) ThrowBadInput(source + ": the curve's half_range_px must be > 0");
}

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string SampleName(std::size_t i, const RangeSample& s) {
  std::ostringstream o;
  o << "sample " << i + 1 << " (" << s.disparity_px << " px, " << s.distance_m << " m)";
  return o.str();
}

// Validates the samples; returns their order by disparity.
std::vector<std::size_t> CheckSamples(std::span<const RangeSample> s, int parameters,
                                      CurveModel model) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s[i].disparity_px) || !(s[i].disparity_px > 0) ||
        !std::isfinite(s[i].distance_m) || !(s[i].distance_m > 0)) {
      ThrowBadInput(SampleName(i, s[i]) + ": disparity and distance must be finite and > 0");
    }
  }
  if (static_cast<int>(s.size()) < parameters) {
    ThrowBadInput(std::to_string(s.size()) + " samples are fewer than the " +
                  std::to_string(parameters) + " parameters of the " + ToString(model) + " model");
  }
  std::vector<std::size_t> order(s.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return s[a].disparity_px < s[b].disparity_px;
  });
  for (std::size_t k = 1; k < order.size(); ++k) {
    const RangeSample &a = s[order[k - 1]], &b = s[order[k]];
    if (!(b.distance_m < a.distance_m) || !(b.disparity_px > a.disparity_px)) {
      ThrowBadInput("samples are not monotonic: " + SampleName(order[k - 1], a) + " and " +
                    SampleName(order[k], b) +
                    " (the distance must fall strictly as the disparity grows)");
    }
  }
  return order;
}

// Least squares (a, b) of Z = a u + b; returns the residual sum of squares.
double InverseLinear(std::span<const RangeSample> s, double d0, double& a, double& b) {
  double su = 0, suu = 0, sz = 0, suz = 0;
  const double n = static_cast<double>(s.size());
  for (const RangeSample& x : s) {
    const double u = 1.0 / (x.disparity_px - d0);
    su += u;
    suu += u * u;
    sz += x.distance_m;
    suz += u * x.distance_m;
  }
  const double det = n * suu - su * su;
  if (!(std::abs(det) > 1e-300)) {
    a = 0;
    b = sz / n;
  } else {
    a = (n * suz - su * sz) / det;
    b = (sz - a * su) / n;
  }
  double rss = 0;
  for (const RangeSample& x : s) {
    const double r = a / (x.disparity_px - d0) + b - x.distance_m;
    rss += r * r;
  }
  return rss;
}

std::vector<double> FitInverse(std::span<const RangeSample> s) {
  double dmin = s[0].disparity_px, dmax = s[0].disparity_px;
  for (const RangeSample& x : s) {
    dmin = std::min(dmin, x.disparity_px);
    dmax = std::max(dmax, x.disparity_px);
  }
  const double span = std::max(dmax - dmin, 1e-3);
  // d0 = dmin - gap; search log(gap) on a grid, then golden section around the best.
  auto rss = [&](double log_gap) {
    double a, b;
    return InverseLinear(s, dmin - std::exp(log_gap), a, b);
  };
  const double lo = std::log(1e-3 * span), hi = std::log(1e3 * (span + dmax));
  const int grid = 200;
  int best = 0;
  double best_v = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= grid; ++k) {
    const double v = rss(lo + (hi - lo) * k / grid);
    if (v < best_v) {
      best_v = v;
      best = k;
    }
  }
  double a_ = lo + (hi - lo) * std::max(best - 1, 0) / grid;
  double b_ = lo + (hi - lo) * std::min(best + 1, grid) / grid;
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double c = b_ - g * (b_ - a_), d = a_ + g * (b_ - a_);
  double fc = rss(c), fd = rss(d);
  for (int it = 0; it < 100 && b_ - a_ > 1e-12; ++it) {
    if (fc < fd) {
      b_ = d;
      d = c;
      fd = fc;
      c = b_ - g * (b_ - a_);
      fc = rss(c);
    } else {
      a_ = c;
      c = d;
      fc = fd;
      d = a_ + g * (b_ - a_);
      fd = rss(d);
    }
  }
  const double d0 = dmin - std::exp(0.5 * (a_ + b_));
  double a, b;
  InverseLinear(s, d0, a, b);
  return {a, d0, b};
}

std::vector<double> FitPolynomial(std::span<const RangeSample> s, int degree, double centre,
                                  double half) {
  MatrixXd A(s.size(), degree + 1);
  VectorXd z(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double t = (s[i].disparity_px - centre) / half;
    double p = 1;
    for (int k = 0; k <= degree; ++k, p *= t) A(i, k) = p;
    z(i) = s[i].distance_m;
  }
  const VectorXd c = A.colPivHouseholderQr().solve(z);
  return std::vector<double>(c.data(), c.data() + c.size());
}

std::vector<double> FitPower(std::span<const RangeSample> s) {
  // log Z = log a + p log d, then Gauss-Newton on the distances themselves.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(s.size());
  for (const RangeSample& x : s) {
    const double lx = std::log(x.disparity_px), ly = std::log(x.distance_m);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  const double det = n * sxx - sx * sx;
  double p = std::abs(det) > 1e-300 ? (n * sxy - sx * sy) / det : -1.0;
  double la = (sy - p * sx) / n;
  auto rss = [&](double la_, double p_) {
    double r2 = 0;
    for (const RangeSample& x : s) {
      const double r = std::exp(la_) * std::pow(x.disparity_px, p_) - x.distance_m;
      r2 += r * r;
    }
    return r2;
  };
  double current = rss(la, p);
  for (int it = 0; it < 50; ++it) {
    Eigen::Matrix2d JtJ = Eigen::Matrix2d::Zero();
    Eigen::Vector2d Jtr = Eigen::Vector2d::Zero();
    for (const RangeSample& x : s) {
      const double f = std::exp(la) * std::pow(x.disparity_px, p);
      const Eigen::Vector2d J(f, f * std::log(x.disparity_px));
      JtJ += J * J.transpose();
      Jtr += J * (f - x.distance_m);
    }
    const Eigen::Vector2d step = JtJ.ldlt().solve(-Jtr);
    double t = 1;
    bool improved = false;
    for (int k = 0; k < 30; ++k, t *= 0.5) {
      const double v = rss(la + t * step(0), p + t * step(1));
      if (v < current) {
        la += t * step(0);
        p += t * step(1);
        improved = current - v > 1e-15 * (1 + current);
        current = v;
        break;
      }
    }
    if (!improved) break;
  }
  return {std::exp(la), p};
}

RangeCurve Fit(std::span<const RangeSample> s, const CurveFitOptions& o) {
  RangeCurve c;
  c.model = o.model;
  c.samples = static_cast<int>(s.size());
  c.min_disparity_px = s[0].disparity_px;
  c.max_disparity_px = s[0].disparity_px;
  for (const RangeSample& x : s) {
    c.min_disparity_px = std::min(c.min_disparity_px, x.disparity_px);
    c.max_disparity_px = std::max(c.max_disparity_px, x.disparity_px);
  }
  switch (o.model) {
    case CurveModel::kInverse:
      c.parameters = FitInverse(s);
      break;
    case CurveModel::kPolynomial:
      c.degree = o.degree;
      c.centre_px = 0.5 * (c.min_disparity_px + c.max_disparity_px);
      c.half_range_px = std::max(0.5 * (c.max_disparity_px - c.min_disparity_px), 1e-3);
      c.parameters = FitPolynomial(s, o.degree, c.centre_px, c.half_range_px);
      break;
    case CurveModel::kPowerLaw:
      c.parameters = FitPower(s);
      break;
  }
  double r2 = 0;
  for (const RangeSample& x : s) {
    const double r = c.Evaluate(x.disparity_px) - x.distance_m;
    r2 += r * r;
    c.max_error_percent = std::max(c.max_error_percent, 100.0 * std::abs(r) / x.distance_m);
  }
  c.rms_m = std::sqrt(r2 / static_cast<double>(s.size()));
  return c;
}

}  // namespace

RangeCurve FitRangeCurve(std::span<const RangeSample> samples, const CurveFitOptions& o) {
  o.Check();
  CheckSamples(samples, o.ParameterCount(), o.model);
  RangeCurve c = Fit(samples, o);
  for (double v : c.parameters) {
    if (!std::isfinite(v)) ThrowRuntime(std::string("the ") + ToString(o.model) + " fit failed");
  }
  // The curve must fall over the whole calibrated range, or a distance maps to two disparities.
  const int steps = 256;
  for (int k = 0; k <= steps; ++k) {
    const double d = c.min_disparity_px + (c.max_disparity_px - c.min_disparity_px) * k / steps;
    const double z = c.Evaluate(d), slope = c.Slope(d);
    if (!std::isfinite(z) || !(z > 0) || !(slope < 0)) {
      std::ostringstream m;
      m << "the fitted " << ToString(o.model);
      if (o.model == CurveModel::kPolynomial) m << " (degree " << o.degree << ")";
      m << " curve is not a falling, positive function of disparity over the calibrated range ["
        << c.min_disparity_px << ", " << c.max_disparity_px << "] px (at " << d
        << " px): choose a lower degree or the inverse model";
      ThrowRuntime(m.str());
    }
  }
  // Leave-one-out prediction error: how the curve does on a disparity it was not fitted to.
  if (static_cast<int>(samples.size()) > o.ParameterCount()) {
    double r2 = 0;
    int n = 0;
    std::vector<RangeSample> rest;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      rest.clear();
      for (std::size_t j = 0; j < samples.size(); ++j) {
        if (j != i) rest.push_back(samples[j]);
      }
      const double r = Fit(rest, o).Evaluate(samples[i].disparity_px) - samples[i].distance_m;
      if (std::isfinite(r)) {
        r2 += r * r;
        ++n;
      }
    }
    c.loo_rms_m = n ? std::sqrt(r2 / n) : 0;
  }
  return c;
}

std::vector<RangeCurve> FitAllRangeCurves(std::span<const RangeSample> samples) {
  std::vector<CurveFitOptions> candidates = {{CurveModel::kInverse, 3}, {CurveModel::kPowerLaw, 3}};
  for (int degree = 1; degree <= 3; ++degree)
    candidates.push_back({CurveModel::kPolynomial, degree});
  // The inverse model's sample and monotonicity checks apply to all; run them once so that a
  // bad file gets the same message whatever the model.
  CheckSamples(samples, 2, CurveModel::kPowerLaw);
  std::vector<RangeCurve> out;
  for (const CurveFitOptions& o : candidates) {
    if (static_cast<int>(samples.size()) <= o.ParameterCount()) continue;
    try {
      out.push_back(FitRangeCurve(samples, o));
    } catch (const Error& e) {
      if (e.kind() != ErrorKind::kRuntime) throw;  // a non-monotonic fit is just not a candidate
    }
  }
  if (out.empty()) {
    ThrowBadInput(std::to_string(samples.size()) +
                  " samples are too few to choose a model (each needs one more than its "
                  "parameters)");
  }
  std::stable_sort(out.begin(), out.end(), [](const RangeCurve& a, const RangeCurve& b) {
    return a.loo_rms_m < b.loo_rms_m;
  });
  return out;
}

}  // namespace stereoplanes::range
