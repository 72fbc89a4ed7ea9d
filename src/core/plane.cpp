#include "stereoplanes/core/plane.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Eigenvalues>

namespace stereoplanes {

std::optional<Plane> Plane::FromNormalOffset(const Eigen::Vector3d& n, double d) {
  const double len = n.norm();
  if (!std::isfinite(len) || !std::isfinite(d) || len < 1e-12) return std::nullopt;
  Plane p;
  // A normal that is unit already is kept bit for bit (JSON round trips stay exact).
  const bool unit = std::abs(len - 1.0) <= 4 * std::numeric_limits<double>::epsilon();
  p.normal = unit ? n : Eigen::Vector3d(n / len);
  p.offset_m = unit ? d : d / len;
  if (p.offset_m < 0) {
    p.normal = -p.normal;
    p.offset_m = -p.offset_m;
  }
  return p;
}

std::optional<Plane> Plane::FromPoints(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                       const Eigen::Vector3d& p2) {
  const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
  const double scale = (p1 - p0).norm() * (p2 - p0).norm();
  if (!(n.norm() > 1e-9 * scale) || scale == 0) return std::nullopt;
  return FromNormalOffset(n, -n.dot(p0));
}

std::optional<double> Plane::DepthAtPixel(const StereoCalibration& calib, double x_px,
                                          double y_px) const {
  const Eigen::Vector3d ray = calib.Ray(x_px, y_px);
  const double denom = normal.dot(ray);
  if (std::abs(denom) < 1e-12) return std::nullopt;
  const double z = -offset_m / denom;
  if (!(z > 0)) return std::nullopt;
  return z;
}

Plane Plane::Transformed(const Pose& b_from_a) const {
  // n_b = R n_a; a point X_b = R X_a + t satisfies n_b . X_b + d_a - n_b . t = 0.
  const Eigen::Vector3d n_b = b_from_a.rotation * normal;
  const double d_b = offset_m - n_b.dot(b_from_a.translation);
  Plane p;
  p.normal = n_b;
  p.offset_m = d_b;
  if (p.offset_m < 0) {
    p.normal = -p.normal;
    p.offset_m = -p.offset_m;
  }
  return p;
}

double Plane::AngleToDeg(const Plane& other) const {
  // atan2 of sine and cosine stays exact near 0 and 180 degrees, where acos does not.
  return std::atan2(normal.cross(other.normal).norm(), normal.dot(other.normal)) * 180.0 /
         std::numbers::pi;
}

bool Plane::IsApprox(const Plane& other, double tol_angle_deg, double tol_offset_m) const {
  return AngleToDeg(other) <= tol_angle_deg && std::abs(offset_m - other.offset_m) <= tol_offset_m;
}

std::optional<DisparityPlane> ToDisparityPlane(const Plane& plane, const StereoCalibration& c) {
  if (!(std::abs(plane.offset_m) > 1e-12)) return std::nullopt;
  const Eigen::Vector3d m = plane.normal / plane.offset_m;
  const double fb = c.fx * c.baseline_m;
  DisparityPlane dp;
  dp.a = -c.baseline_m * m.x();
  dp.b = -fb * m.y() / c.fy;
  dp.c = -fb * (m.z() - m.x() * c.cx / c.fx - m.y() * c.cy / c.fy) - c.doffs_px;
  return dp;
}

std::optional<Plane> PlaneFromDisparityPlane(const DisparityPlane& dp, const StereoCalibration& c) {
  // Invert the map of ToDisparityPlane for m = n / d, then n = m / |m|, d = 1 / |m|.
  const double fb = c.fx * c.baseline_m;
  const double c_full = dp.c + c.doffs_px;
  Eigen::Vector3d m;
  m.x() = -dp.a / c.baseline_m;
  m.y() = -dp.b * c.fy / fb;
  m.z() = -c_full / fb + m.x() * c.cx / c.fx + m.y() * c.cy / c.fy;
  const double len = m.norm();
  if (!std::isfinite(len) || len < 1e-15) return std::nullopt;
  Plane p;
  p.normal = m / len;
  p.offset_m = 1.0 / len;
  return p;
}

PlaneMoments PlaneMoments::FromSums(long count, double weight, const Eigen::Vector3d& sum,
                                    const Eigen::Matrix3d& sum_outer) {
  PlaneMoments m;
  m.count_ = count;
  m.weight_ = weight;
  m.sum_ = sum;
  m.sum_outer_ = sum_outer;
  return m;
}

double PlaneMoments::MeanSquaredDistance(const Plane& plane) const {
  if (!(weight_ > 0)) return 0;
  const Eigen::Vector3d& n = plane.normal;
  const double d = plane.offset_m;
  // E[(n.p + d)^2] = n^T E[p p^T] n + 2 d n.E[p] + d^2.
  return std::max(0.0, n.dot(sum_outer_ * n) / weight_ + 2 * d * n.dot(sum_) / weight_ + d * d);
}

void PlaneMoments::Add(const Eigen::Vector3d& point, double weight) {
  weight_ += weight;
  ++count_;
  sum_ += weight * point;
  sum_outer_ += weight * point * point.transpose();
}

void PlaneMoments::Merge(const PlaneMoments& other) {
  weight_ += other.weight_;
  count_ += other.count_;
  sum_ += other.sum_;
  sum_outer_ += other.sum_outer_;
}

Eigen::Vector3d PlaneMoments::Mean() const {
  return weight_ > 0 ? Eigen::Vector3d(sum_ / weight_) : Eigen::Vector3d::Zero();
}

std::optional<PlaneMoments::Fit> PlaneMoments::FitPlane(Solver solver) const {
  if (count_ < 3 || !(weight_ > 0)) return std::nullopt;
  const Eigen::Vector3d mean = Mean();
  const Eigen::Matrix3d cov = sum_outer_ / weight_ - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  if (solver == Solver::kClosedForm) {
    es.computeDirect(cov);
  } else {
    es.compute(cov);
  }
  if (es.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  // A line (or a point) has two vanishing eigenvalues: no unique plane.
  if (!(ev(1) > 1e-12 * std::max(ev(2), 1e-300))) return std::nullopt;
  const auto plane =
      Plane::FromNormalOffset(es.eigenvectors().col(0), -es.eigenvectors().col(0).dot(mean));
  if (!plane) return std::nullopt;
  Fit fit;
  fit.plane = *plane;
  fit.rms_m = std::sqrt(ev(0));
  const double trace = ev.sum();
  fit.curvature = trace > 0 ? ev(0) / trace : 0.0;
  fit.normal_sigma_rad =
      std::sqrt(ev(0) / static_cast<double>(count_) * (1.0 / ev(1) + 1.0 / std::max(ev(2), ev(1))));
  return fit;
}

}  // namespace stereoplanes
