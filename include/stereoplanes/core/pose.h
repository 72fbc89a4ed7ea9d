// Rigid motions (SE(3)). Naming follows docs/CONVENTIONS.md: a Pose called `b_from_a` maps a point
// expressed in frame a to frame b, so `c_from_a = c_from_b * b_from_a`. A trajectory stores
// `world_from_cam` per frame (the camera's pose in the world, as TUM and KITTI files do).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace stereoplanes {

struct Pose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< unit quaternion
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();         ///< metres

  static Pose Identity() { return {}; }
  /// From a rotation matrix (orthonormalised through the quaternion) and a translation.
  static Pose FromRotationTranslation(const Eigen::Matrix3d& r, const Eigen::Vector3d& t);
  /// From the top 3x4 block of a homogeneous matrix [R | t].
  static Pose FromMatrix3x4(const Eigen::Matrix<double, 3, 4>& m);

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix<double, 3, 4> Matrix3x4() const;
  Eigen::Matrix4d Matrix4() const;

  Pose Inverse() const;
  /// Composition: (c_from_b * b_from_a) = c_from_a.
  Pose operator*(const Pose& b_from_a) const;
  /// Maps a point from the source frame to the target frame.
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }

  /// Rotation angle in degrees, in [0, 180].
  double RotationAngleDeg() const;
  bool IsApprox(const Pose& other, double tol_translation_m, double tol_rotation_deg) const;
};

}  // namespace stereoplanes
