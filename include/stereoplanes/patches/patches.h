// Planar patches from an image and a sparse, noisy range map (seed 001, Kim, Medioni & Lee,
// section 3; issue 4 part 1). The image is segmented; each region's valid 3D points get a plane:
// - every region: a robust 3D plane (seeded RANSAC, then total least squares on the inliers),
//   which also covers floors, ceilings, tables and slanted surfaces (the paper handles vertical
//   planes only);
// - regions whose plane is near vertical, when the ground is known: the paper's model — the
//   points projected onto the ground plane and a Hough transform for the 2D line with the most
//   support, refined by least squares; it is rejected when its points lie only at the ends of
//   the patch (the paper's Fig. 5), and preferred when it explains nearly as many points;
// - regions that fit no plane are non-planar and keep their measured points.
// Adjacent regions with the same plane are merged and refitted. Holes are filled: each pixel of
// a planar region without valid range (or with a range far off the plane: an outlier) gets the
// depth where its viewing ray meets the plane.
//
// With PlaneSource::kRange the regions come from the range map alone (range_planes.h: cell-wise
// planes grown and merged, CAPE's approach), a dense depth camera's fast path: no image is
// needed, the vertical-plane model and the image-region merge are not used, and the scene and
// the filled depth are built the same way.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/scene.h"
#include "stereoplanes/core/scene_geometry.h"
#include "stereoplanes/core/segmentation.h"
#include "stereoplanes/core/timing.h"
#include "stereoplanes/patches/range_planes.h"
#include "stereoplanes/segment/segment.h"

namespace stereoplanes::patches {

/// Where the regions that get planes come from.
enum class PlaneSource {
  kImage,  ///< the image's colour segmentation (the paper's way; sparse range is enough)
  kRange,  ///< the range map alone (dense range; several times faster)
};

struct PatchesOptions {
  PlaneSource planes_from = PlaneSource::kImage;
  segment::SegmentOptions segment;  ///< kImage
  RangePlanesOptions range;         ///< kRange
  /// A region needs this many valid range points to get a plane, >= 3.
  int min_points = 20;
  /// Inlier distance to a plane: max(inlier_abs_m, inlier_rel * depth), metres; > 0, >= 0.
  double inlier_abs_m = 0.01;
  double inlier_rel = 0.01;
  /// RANSAC samples per region, >= 1, and the seed (deterministic results).
  int ransac_iterations = 200;
  std::uint64_t seed = 1;
  /// A region is planar when at least this share of its points are inliers, in (0, 1].
  double min_inlier_fraction = 0.6;
  /// Planes within this of vertical (degrees) also try the paper's ground-projection Hough
  /// model, in [0, 45]; 0 = never.
  double vertical_tolerance_deg = 10;
  /// The Hough model is kept when it explains at least this share of the free fit's inliers,
  /// in (0, 1].
  double vertical_model_share = 0.9;
  /// A measured range farther from its region's plane than this many inlier distances is an
  /// outlier and replaced by the plane's depth, >= 1.
  double outlier_factor = 3;
  /// Hough bins: angle (degrees) and distance (metres), > 0.
  double hough_angle_step_deg = 0.5;
  double hough_distance_step_m = 0.01;
  /// Fig. 5 check of vertical patches: share of the cells along the image columns the inliers
  /// span that hold one (cells of 4 px, or three mean point spacings when the points are
  /// sparser), in [0, 1].
  double min_line_coverage = 0.5;
  /// Adjacent planar regions merge when their planes differ by less than this angle (degrees)
  /// and offset share, > 0.
  double merge_angle_deg = 2;
  double merge_offset_rel = 0.02;
  /// A region's plane seen at more than this angle from its mean viewing ray is refused (degrees,
  /// in (0, 90)): a thin region's points lie on a plane through the camera centre whatever their
  /// depths, and grazing surfaces are not measured.
  double max_incidence_deg = 85;
  /// A pixel of a planar region takes its plane (and, without range or with an outlier, the
  /// plane's depth) only where that depth is at most this times the farthest measured point on
  /// the plane, >= 1: farther, the plane would be extrapolated along rays that graze it.
  double max_fill_depth_ratio = 1.25;
  /// Planes smaller than this (pixels) are left out of the scene, >= 1.
  int min_plane_px = 200;
  /// Ground estimation when none is given: the plane with the most points among those whose
  /// normal is within this of the camera's up (0, -1, 0) and that pass below the camera, degrees
  /// in (0, 90); 0 = do not estimate.
  double ground_search_deg = 30;
  /// ... and that holds at least this share of all range points, in (0, 1].
  double min_ground_fraction = 0.1;
  SceneGeometryOptions scene;

  void Check() const;
};

struct PatchesInput {
  cv::Mat image;                       ///< 8-bit BGR or grey; may be empty with kRange
  cv::Mat1f depth_m;                   ///< same size; <= 0, NaN or inf = no range
  StereoCalibration calibration;       ///< intrinsics (and baseline, for disparity-space forms)
  std::optional<Plane> ground_in_cam;  ///< given ground; else estimated (ground_search_deg)
};

struct RegionFit {
  bool planar = false;          ///< always, with kRange (each region is a plane's pixels)
  bool vertical_model = false;  ///< the plane came from the ground-projection Hough model
  Plane plane;
  int points = 0;  ///< valid range points in the region
  int inliers = 0;
  double rms_m = 0;  ///< of the inliers
};

struct PatchesResult {
  Segmentation segmentation;
  std::vector<RegionFit> regions;  ///< per segmentation label
  PlanarScene scene;               ///< merged planes, relations, plane_labels
  std::optional<Plane> ground_in_cam;
  bool ground_estimated = false;
  cv::Mat1f filled_depth_m;  ///< the input depth with holes and outliers of planar regions filled
  cv::Mat1b filled_mask;     ///< 0 measured (or none), 1 filled hole, 2 replaced outlier
  std::vector<StageTime> timings;
};

/// Error(kBadInput) for an empty image (kImage), a depth map of another size, a bad calibration;
/// Error(kInvalidArgument) for bad options.
PatchesResult EstimatePatches(const PatchesInput& input, const PatchesOptions& options);

}  // namespace stereoplanes::patches
