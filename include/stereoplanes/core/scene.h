// The planar scene model: what `stereoplanes planes` and `patches` produce and what the synthetic
// renderer writes as ground truth (same type, same JSON schema: docs/SCHEMA.md).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"

namespace stereoplanes {

/// Orientation class relative to gravity.
enum class PlaneClass { kUnknown, kFloor, kCeiling, kWall, kSlanted };
/// How two adjacent planes meet, seen from the camera.
enum class TransitionType { kUnknown, kConcave, kConvex, kOcclusion };
/// Where a plane's orientation comes from. A plane seen along one image line only is free to
/// turn about it; its orientation is then taken from the scene (merge::ApplyLinePrior).
enum class OrientationSource {
  kMeasured,       ///< its matched points constrain it
  kParallel,       ///< parallel to another plane (ScenePlane::orientation_reference)
  kPerpendicular,  ///< perpendicular to another plane (ScenePlane::orientation_reference)
  kGravity,        ///< horizontal, or vertical, with respect to up_in_cam
  kContact,        ///< through its matched line and its edge on the ground (ground contacts)
};

/// What a scene's planes were measured from: registration judges how well a plane is known by it
/// (a stereo plane's offset degrades with the square of its depth, a range sensor's does not).
enum class MeasuredFrom {
  kUnknown,  ///< not said (a file written before 2026-12-24)
  kStereo,   ///< a stereo pair's matches (`planes`)
  kRange,    ///< range data (`patches`)
  kTruth,    ///< exact (`synth`'s ground truth)
};

const char* ToString(PlaneClass c);
const char* ToString(TransitionType t);
const char* ToString(OrientationSource s);
const char* ToString(MeasuredFrom m);
/// Parses the names ToString gives; throws Error(kBadInput) on anything else.
PlaneClass PlaneClassFromString(const std::string& s);
TransitionType TransitionTypeFromString(const std::string& s);
OrientationSource OrientationSourceFromString(const std::string& s);
MeasuredFrom MeasuredFromFromString(const std::string& s);

struct ScenePlane {
  int id = -1;               ///< the value of this plane in PlanarScene::plane_labels
  std::string name;          ///< optional ("floor", "wall_north", "box1.top"), may be empty
  Plane plane_in_cam;        ///< camera-frame plane
  DisparityPlane disparity;  ///< the same plane in disparity space
  PlaneClass plane_class = PlaneClass::kUnknown;
  Eigen::Vector3d centroid_in_cam = Eigen::Vector3d::Zero();  ///< of the visible patch, metres
  double distance_m = 0;  ///< camera centre to the patch centroid, metres
  double area_m2 = 0;     ///< visible area, square metres
  int area_px = 0;        ///< visible area, pixels
  /// in [0, 1]; `planes`: 1 - the mean colour SAD of its pixels under it over the largest that
  /// explains them (merge::MergeOptions::max_region_cost); 0 when they cost more (a plane its
  /// regions kept on their own matches: MergeOptions::max_own_region_cost)
  double confidence = 0;
  OrientationSource orientation = OrientationSource::kMeasured;
  int orientation_reference = -1;  ///< the plane id behind kParallel / kPerpendicular, else -1
  /// The fit behind the plane: the measurements it was fitted on (`planes`: the matched interest
  /// points of its regions; `patches`: their range pixels), how many lie within the fit's inlier
  /// band, and the RMS distance of those inliers to the plane in 3D, metres. All 0 when the
  /// plane was not fitted (ground truth, a given ground plane).
  int fit_points = 0;
  int fit_inliers = 0;
  double fit_rms_m = 0;
  /// Standard uncertainty (1 sigma) of the normal's direction from that fit, degrees: how well
  /// the inliers' spread and residual pin the orientation (large for points along one line; for
  /// an orientation taken from the scene, OrientationSource, it says why). 0 when not fitted.
  double fit_normal_sigma_deg = 0;
  std::vector<int> regions;                      ///< segmentation labels that make up the plane
  std::vector<Eigen::Vector2d> boundary_px;      ///< outer boundary polygon in the image
  std::vector<Eigen::Vector3d> boundary_in_cam;  ///< the same polygon on the plane, metres
  /// The holes in that piece (what stands on a table top, a door or a window in a wall): each a
  /// polygon in the image and the same on the plane, metres; those of at least
  /// SceneGeometryOptions::min_hole_area_px, largest first.
  std::vector<std::vector<Eigen::Vector2d>> holes_px;
  std::vector<std::vector<Eigen::Vector3d>> holes_in_cam;
};

/// The patch centroid moved onto its plane (a description may leave it a hair off); the foot of
/// the camera's perpendicular on the plane when the centroid is unset (zero: a scene read from a
/// file without centroids). Where registration and mapping compare planes: where they were seen.
Eigen::Vector3d CentroidOnPlane(const ScenePlane& plane);

struct PlaneRelation {
  int plane_a = -1;  ///< ScenePlane::id, plane_a < plane_b
  int plane_b = -1;
  int shared_boundary_px = 0;  ///< length of the shared image boundary
  double dihedral_deg = 0;     ///< angle between the surfaces: 90 for a floor-wall corner
  TransitionType transition = TransitionType::kUnknown;
  double step_m = 0;  ///< depth jump across the boundary (occlusion steps), metres
  Eigen::Vector3d line_point_in_cam = Eigen::Vector3d::Zero();      ///< intersection line point
  Eigen::Vector3d line_direction_in_cam = Eigen::Vector3d::Zero();  ///< unit, 0 when parallel
};

struct PlanarScene {
  StereoCalibration calibration;
  std::vector<ScenePlane> planes;
  std::vector<PlaneRelation> relations;
  /// ScenePlane::id per pixel, -1 = no plane. May be empty when not computed.
  cv::Mat1i plane_labels;
  /// Gravity "up" direction in the camera frame (unit), used for plane classes.
  Eigen::Vector3d up_in_cam = Eigen::Vector3d(0, -1, 0);
  /// The ground plane the scene was computed with (given or estimated), when there was one.
  std::optional<Plane> ground_in_cam;
  bool ground_estimated = false;  ///< ground_in_cam was estimated, not given
  MeasuredFrom measured_from = MeasuredFrom::kUnknown;

  /// The plane with this id, or nullptr.
  const ScenePlane* FindPlane(int id) const;
};

}  // namespace stereoplanes
