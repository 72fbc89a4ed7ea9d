#include "stereoplanes/core/pose.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace stereoplanes {

Pose Pose::FromRotationTranslation(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  Pose p;
  p.rotation = Eigen::Quaterniond(r).normalized();
  p.translation = t;
  return p;
}

Pose Pose::FromMatrix3x4(const Eigen::Matrix<double, 3, 4>& m) {
  return FromRotationTranslation(m.leftCols<3>(), m.col(3));
}

Eigen::Matrix<double, 3, 4> Pose::Matrix3x4() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = RotationMatrix();
  m.col(3) = translation;
  return m;
}

Eigen::Matrix4d Pose::Matrix4() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRows<3>() = Matrix3x4();
  return m;
}

Pose Pose::Inverse() const {
  Pose p;
  p.rotation = rotation.conjugate();
  p.translation = -(p.rotation * translation);
  return p;
}

Pose Pose::operator*(const Pose& b_from_a) const {
  Pose p;
  p.rotation = (rotation * b_from_a.rotation).normalized();
  p.translation = rotation * b_from_a.translation + translation;
  return p;
}

double Pose::RotationAngleDeg() const {
  const double w = std::clamp(std::abs(rotation.normalized().w()), 0.0, 1.0);
  return 2.0 * std::acos(w) * 180.0 / std::numbers::pi;
}

bool Pose::IsApprox(const Pose& other, double tol_translation_m, double tol_rotation_deg) const {
  const Pose delta = Inverse() * other;
  return delta.translation.norm() <= tol_translation_m &&
         delta.RotationAngleDeg() <= tol_rotation_deg;
}

}  // namespace stereoplanes
