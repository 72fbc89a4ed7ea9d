// The plane type every stage uses (docs/CONVENTIONS.md, "Planes").
//
// A camera-frame plane is n . X + d = 0 with |n| = 1 and d >= 0: the normal points to the side of
// the plane the camera is on, and d is the camera's distance to the plane in metres.
// For a rectified pair the same plane is a linear function in disparity space,
// disp(x, y) = a x + b y + c (seed 000 fits planes in this space). Both conversions are exact:
//   with m = n / d,  a = -B m_x,  b = -fx B m_y / fy,
//                    c = -fx B (m_z - m_x cx / fx - m_y cy / fy) - doffs.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/pose.h"

namespace stereoplanes {

/// disp(x, y) = a x + b y + c, pixels.
struct DisparityPlane {
  double a = 0;
  double b = 0;
  double c = 0;
  double At(double x_px, double y_px) const { return a * x_px + b * y_px + c; }
};

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d(0, 0, -1);  ///< unit, towards the camera side
  double offset_m = 1;                                 ///< d >= 0, metres

  /// Normalises n and flips both so that d >= 0. Returns nullopt when |n| is ~0 or non-finite.
  static std::optional<Plane> FromNormalOffset(const Eigen::Vector3d& n, double d);
  /// The plane through three points; nullopt when they are (nearly) collinear.
  static std::optional<Plane> FromPoints(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                         const Eigen::Vector3d& p2);

  /// n . X + d: positive on the camera's side, metres.
  double SignedDistance(const Eigen::Vector3d& point) const { return normal.dot(point) + offset_m; }
  /// Depth (z) where the viewing ray of pixel (x, y) meets the plane; nullopt when the ray is
  /// parallel to the plane or meets it behind the camera.
  std::optional<double> DepthAtPixel(const StereoCalibration& calib, double x_px,
                                     double y_px) const;
  /// The same plane in frame b, given the motion b_from_a of points from frame a to frame b.
  Plane Transformed(const Pose& b_from_a) const;
  /// Angle between the normals in degrees, in [0, 180].
  double AngleToDeg(const Plane& other) const;
  bool IsApprox(const Plane& other, double tol_angle_deg, double tol_offset_m) const;
};

/// The disparity-space form of a camera-frame plane. nullopt when the plane passes through the
/// left optical centre (d = 0): it is seen edge-on and has no disparity-space form.
std::optional<DisparityPlane> ToDisparityPlane(const Plane& plane, const StereoCalibration& calib);
/// The camera-frame form of a disparity-space plane. nullopt when (a, b, c + doffs) is zero, a
/// plane at infinity.
std::optional<Plane> PlaneFromDisparityPlane(const DisparityPlane& plane,
                                             const StereoCalibration& calib);

/// Running sufficient statistics of weighted 3D points (CAPE's moment sums): fitting a plane is
/// an eigen-decomposition of the 3x3 scatter matrix and merging two sets adds their sums.
class PlaneMoments {
 public:
  /// From sums gathered elsewhere (e.g. a vectorised pass over an organised cloud): `count`
  /// points of total weight `weight`, sum of weight * p and of weight * p p^T.
  static PlaneMoments FromSums(long count, double weight, const Eigen::Vector3d& sum,
                               const Eigen::Matrix3d& sum_outer);
  void Add(const Eigen::Vector3d& point, double weight = 1.0);
  void Merge(const PlaneMoments& other);
  double weight() const { return weight_; }
  long count() const { return count_; }
  Eigen::Vector3d Mean() const;

  struct Fit {
    Plane plane;
    double rms_m = 0;      ///< weighted RMS point-to-plane distance
    double curvature = 0;  ///< smallest eigenvalue / trace, 0 for a perfect plane
    /// Standard uncertainty (1 sigma) of the normal's direction, radians: the residual over the
    /// points' spread along the plane, sqrt(l0 / n (1 / l1 + 1 / l2)) for the scatter matrix's
    /// eigenvalues l0 <= l1 <= l2 and n points.
    double normal_sigma_rad = 0;
  };
  /// How FitPlane decomposes the scatter matrix: Eigen's iterative solver, or its closed form
  /// (several times faster, less accurate for nearly degenerate sets; for many small fits).
  enum class Solver { kIterative, kClosedForm };
  /// Total-least-squares plane; nullopt with fewer than 3 points or a degenerate (line) set.
  std::optional<Fit> FitPlane(Solver solver = Solver::kIterative) const;
  /// Weighted mean squared distance of the points to `plane`, from the sums alone.
  double MeanSquaredDistance(const Plane& plane) const;

 private:
  double weight_ = 0;
  long count_ = 0;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer_ = Eigen::Matrix3d::Zero();
};

}  // namespace stereoplanes
