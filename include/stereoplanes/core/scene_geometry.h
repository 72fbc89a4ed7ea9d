// Geometry that turns planes and a plane-label image into the scene description a robot plans
// with: per plane its class, visible area, centroid, distance and boundary polygon; per pair of
// adjacent planes the dihedral angle, the intersection line and the kind of transition. Used for
// the synthetic ground truth and by the scene stage of the planar pipeline alike.
#pragma once

#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/scene.h"

namespace stereoplanes {

struct SceneGeometryOptions {
  /// A plane is floor / ceiling when its normal is within this angle of up / down, and a wall
  /// when within this angle of horizontal; otherwise slanted. Degrees, in (0, 45).
  double class_tolerance_deg = 15.0;
  /// Two adjacent planes form an occlusion step when, at their shared image boundary, their
  /// disparities differ by more than occlusion_min_disparity_px and their depths by more than
  /// occlusion_min_step_m (medians along the boundary), or when they are parallel within
  /// parallel_tolerance_deg (parallel planes cannot meet at an edge). Otherwise they meet at an
  /// edge, concave or convex. Disparity decides because it is what the image resolves: two planes
  /// that meet differ there by at most about half a pixel times their slope difference.
  double occlusion_min_disparity_px = 1.0;  ///< pixels, >= 0
  double occlusion_min_step_m = 0.01;       ///< metres, >= 0
  double parallel_tolerance_deg = 2.0;      ///< degrees, in [0, 45)
  /// Douglas-Peucker tolerance of the boundary polygons, pixels, > 0.
  double polygon_tolerance_px = 1.5;
  /// A hole in a plane's largest piece gets its polygon (ScenePlane::holes_px) when its area is
  /// at least this, pixels, >= 1.
  int min_hole_area_px = 100;
  /// Adjacent planes need at least this many shared boundary pixel pairs to be related, >= 1.
  int min_shared_boundary_px = 8;

  void Check() const;
};

/// Classifies a camera-frame plane against the up direction (unit, camera frame).
PlaneClass ClassifyPlane(const Plane& plane, const Eigen::Vector3d& up_in_cam,
                         double tolerance_deg);

/// The line where two planes meet: a point (the one closest to the camera centre) and a unit
/// direction. nullopt when they are parallel within 1e-9.
struct Line3 {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
};
std::optional<Line3> IntersectPlanes(const Plane& a, const Plane& b);

/// Fills everything of `scene` that follows from its planes (plane_in_cam set, ids matching
/// `scene.plane_labels`), the label image and the calibration: disparity planes, classes, areas,
/// centroids, distances, boundary polygons, and `scene.relations` (recomputed). Planes with no
/// pixels keep area 0 and no boundary.
void DescribeScene(const SceneGeometryOptions& options, PlanarScene& scene);

}  // namespace stereoplanes
