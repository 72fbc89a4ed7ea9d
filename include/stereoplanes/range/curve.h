// Object ranging, range curves (seed 002, section 2.4 and step 8): distance as a function of
// disparity, fitted by least squares to calibration samples (disparity, measured distance), as
// the paper fits depth against disparity in Matlab. Models:
// - kInverse: Z = a / (d - d0) + b — the physically right one (a = f B, d0 = -doffs, b = 0 for
//   an ideal rectified pair), fitted by variable projection: (a, b) linear for each d0, d0 by a
//   bracketed golden-section search;
// - kPolynomial: Z = sum c_k t^k with t = (d - centre) / half-range, of a chosen degree;
// - kPowerLaw: Z = a d^p, a log-log fit refined by Gauss-Newton on the distances.
#pragma once

#include <span>
#include <string>
#include <vector>

namespace stereoplanes::range {

enum class CurveModel { kInverse, kPolynomial, kPowerLaw };

const char* ToString(CurveModel m);
/// "inverse", "polynomial" or "power"; Error(kInvalidArgument) otherwise.
CurveModel CurveModelFromString(const std::string& s);

struct RangeSample {
  double disparity_px = 0;
  double distance_m = 0;
};

struct CurveFitOptions {
  CurveModel model = CurveModel::kInverse;
  int degree = 3;  ///< polynomial degree, in [1, 8]

  void Check() const;
  /// Parameters the model has (the fewest samples it needs).
  int ParameterCount() const;
};

struct RangeCurve {
  CurveModel model = CurveModel::kInverse;
  int degree = 0;  ///< polynomial only
  /// inverse {a, d0, b}; polynomial {c0 .. c_degree}; power {a, p}.
  std::vector<double> parameters;
  double centre_px = 0, half_range_px = 1;  ///< polynomial variable t = (d - centre) / half_range
  double min_disparity_px = 0;              ///< the calibrated range
  double max_disparity_px = 0;
  int samples = 0;
  double rms_m = 0;              ///< residual RMS over the samples
  double max_error_percent = 0;  ///< largest |residual| / distance, percent
  double loo_rms_m = 0;          ///< leave-one-out prediction RMS (0 when too few samples)

  /// Distance at disparity d, metres (NaN where the model is undefined, e.g. d <= d0).
  double Evaluate(double disparity_px) const;
  /// dZ/dd at d, metres per pixel.
  double Slope(double disparity_px) const;
  /// d within [min_disparity_px, max_disparity_px].
  bool InCalibratedRange(double disparity_px) const;
  /// Error(kBadInput) naming `source` when the parameters do not fit the model (count, degree,
  /// polynomial scale).
  void Check(const std::string& source) const;
};

/// Fits a curve. Error(kBadInput) when there are fewer samples than the model has parameters, a
/// value is not finite or not positive, or the samples are not monotonic (the distance must fall
/// strictly as the disparity grows); the message names the offending samples (1-based, in the
/// given order). Error(kRuntime) when the fitted curve is not monotonic over the calibrated range
/// (e.g. a wiggling high-degree polynomial). Error(kInvalidArgument) for bad options.
RangeCurve FitRangeCurve(std::span<const RangeSample> samples, const CurveFitOptions& options);

/// Fits every model (inverse, power, polynomials of degree 1..3 that the samples allow) and
/// returns them ordered by leave-one-out RMS, best first: the data's own choice of model.
std::vector<RangeCurve> FitAllRangeCurves(std::span<const RangeSample> samples);

}  // namespace stereoplanes::range
