// Stage 5 (seed 000, step 3 and eq. 7): a plane per region by RANSAC in which every reliable
// point votes e^(1/C) tickets (capped), then weighted least squares on the inliers. Planes are
// fitted in disparity space, disp = a x + b y + c, where the matching error is homoscedastic;
// the camera-frame plane follows exactly (core/plane.h).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"

namespace stereoplanes::fit {

/// A matched point in disparity space with its RANSAC weight.
struct DisparityPoint {
  double x_px = 0, y_px = 0, disparity_px = 0;
  double weight = 1;  ///< tickets, e^(1/C) capped
};

struct FitOptions {
  double inlier_threshold_px = 0.6;  ///< |disp - plane(x, y)| for an inlier, pixels, > 0
  int iterations = 200;              ///< RANSAC samples, >= 1
  double max_tickets = 50;           ///< cap of e^(1/C), >= 1
  int min_inliers = 6;               ///< a plane needs this many inliers, >= 3
  /// of the total weight, in [0, 1]; with the occlusion ordering on, of the weight not in front
  /// of the plane
  double min_inlier_weight_fraction = 0.5;
  /// Occlusion ordering: a region's boundary points lie on its plane (its own edges, creases)
  /// or in front of it (the edges of occluders, which move with the occluder), never behind it.
  /// A RANSAC hypothesis loses this many times the tickets of every point more than
  /// behind_margin_px behind it, >= 0 (0 = the paper's plain vote).
  double behind_penalty = 3.0;
  double behind_margin_px = 1.0;  ///< pixels, > 0
  /// A plane must keep its disparity within [min_disparity_px, max_disparity_px] over the
  /// bounding box of the region's points (RANSAC hypotheses that leave it are refused); the
  /// pipeline sets it to the search range with a margin. Unbounded by default.
  double min_disparity_px = -std::numeric_limits<double>::infinity();
  double max_disparity_px = std::numeric_limits<double>::infinity();
  /// The inliers must spread at least this far (the standard deviation of their image positions
  /// across their main direction, pixels, >= 0): points along a single line leave the plane free
  /// to turn about it.
  double min_spread_px = 0.0;
  std::uint64_t seed = 1;  ///< RANSAC is seeded: same input, same plane

  void Check() const;
};

/// The tickets of a match with confidence C = SAD1 / SAD2 (eq. 7), capped.
double Tickets(double confidence, double max_tickets);

/// Image spread of points: standard deviations along and across their main direction, pixels.
/// Points along one line (a region seen only along one edge) leave a plane free to turn about
/// that line, whatever their disparities: `across_px` is ~0.
struct ImageSpread {
  double along_px = 0, across_px = 0;
};
/// Over the points with `select[i]` (all when empty), each weighted by its tickets when
/// `weighted`, else by 1.
ImageSpread SpreadOf(const std::vector<DisparityPoint>& points, const std::vector<bool>& select,
                     bool weighted);

struct PlaneFit {
  bool success = false;
  DisparityPlane plane;
  int inliers = 0;
  double inlier_weight_fraction = 0;
  double rms_px = 0;            ///< RMS residual of the inliers
  double spread_px = 0;         ///< the inliers' image spread across their main direction
  std::vector<bool> is_inlier;  ///< per input point
};

/// Weighted RANSAC + least squares. `seed_salt` varies the random stream per region while
/// keeping it deterministic.
PlaneFit FitDisparityPlane(const std::vector<DisparityPoint>& points, const FitOptions& options,
                           std::uint64_t seed_salt = 0);

/// Weighted least-squares disparity plane through points (nullopt when degenerate).
std::optional<DisparityPlane> LeastSquaresPlane(const std::vector<DisparityPoint>& points,
                                                const std::vector<bool>* use = nullptr);

/// The standard uncertainty (1 sigma) of the 3D normal of `plane`, fitted by least squares on
/// `inliers` (unweighted), degrees: the covariance of (a, b, c), with the residual variance over
/// n - 3 degrees of freedom, carried to the unit camera-frame normal by a numeric Jacobian. 90
/// when the points leave the plane free to turn (fewer than 4, or along one line). Statistical
/// only: points that belong to another surface are an error it does not see.
double NormalSigmaDeg(const std::vector<DisparityPoint>& inliers, const DisparityPlane& plane,
                      const StereoCalibration& calib);

}  // namespace stereoplanes::fit

namespace stereoplanes::fit {

/// Beyond seed 000: at an occlusion boundary the image edge moves with the front surface, so the
/// boundary points of the region behind carry the occluder's disparity. A point of `region` is
/// dropped when a neighbouring region (a label within `radius_px`) has a plane that explains the
/// point's disparity within `tolerance_px` and lies in front of the region's own first fit
/// there by more than `tolerance_px`. Returns, per point, whether it is kept.
std::vector<bool> KeepPointsNotOwnedByOccluders(
    const std::vector<DisparityPoint>& points, int region, const cv::Mat1i& labels,
    const std::vector<std::optional<DisparityPlane>>& plane_of_region,
    const DisparityPlane& own_plane, int radius_px, double tolerance_px);

/// Beyond seed 000: a surface standing on the ground meets it along its bottom edge, whose
/// disparity the ground plane gives even where the edge is horizontal and so unmatched. Per
/// region (not ground) of `labels`, every `step_px` columns of its box, its lowest pixel of the
/// column when the pixel below it is of a ground region (`is_ground`, per label): a point at
/// the edge between them with the ground's disparity and `weight` tickets. The edge is half a
/// pixel below the pixel's centre, or, given the reference `image` (8-bit grey or BGR, the
/// labels' size), where the column's anti-aliasing puts it (SubPixelStep across the edge, when
/// both sides are uniform and differ by at least `min_edge_contrast`, and within a pixel of the
/// pixel edge): on the ground a row is about half a pixel of disparity. A region with fewer than 3
/// such points gets none. The points are a cue, not a measurement: an object in front of the
/// ground but not on it (a shelf, a box against a step) has such an edge too, and the fit's
/// RANSAC must weigh them against the matches.
std::vector<std::vector<DisparityPoint>> GroundContactPoints(
    const cv::Mat1i& labels, const std::vector<cv::Rect>& boxes, const std::vector<bool>& is_ground,
    const DisparityPlane& ground, double weight, int step_px, const cv::Mat& image = cv::Mat(),
    double min_edge_contrast = 12);

}  // namespace stereoplanes::fit
