// Planes from a dense range map alone (issue 4: plane extraction at a depth camera's frame rate).
// The approach is CAPE's (Proenca & Gao 2018), written here from its description:
// 1. the organised point cloud is cut into square cells; one pass over the pixels gives each
//    cell's moment sums (PlaneMoments);
// 2. a cell is planar when it has enough range and its points' RMS about their own plane is
//    within a few standard deviations of the sensor's depth noise at its depth (the noise model
//    sigma(z) = noise_abs_m + noise_quad_per_m * z^2, Kinect-like by default), isolated
//    speckles left out of its statistics;
// 3. regions grow from the most planar cells over 4-neighbour cells whose points lie on the
//    region's plane (RMS about it within the noise) with a close normal, refitted as they grow;
// 4. adjacent regions whose planes agree are merged, until nothing merges;
// 5. pixels are labelled one by one: each pixel of a cell and of its neighbour cells takes the
//    nearest of the planes around it (depth along its ray) when within the noise band, so plane
//    boundaries are pixel-accurate and not cell-shaped; a plane left with under half of its own
//    cells' points (a chamfer along a crease) is dropped and the pixels labelled again; the
//    final planes are refitted on their inlier pixels. Every fit weighs a point by its inverse
//    noise variance (far points count less, as they should), and every planarity test is a
//    chi-square test of the residuals over sigma.
// No image is needed; EstimatePatches uses this with PlaneSource::kRange and describes the scene
// and fills holes as with the image's segmentation.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/timing.h"

namespace stereoplanes::patches {

struct RangePlanesOptions {
  /// Cell side, pixels, in [4, 64].
  int cell_px = 20;
  /// A cell needs this share of its pixels with range to be tested, in (0, 1].
  double min_cell_valid = 0.5;
  /// Depth noise sigma(z) = noise_abs_m + noise_quad_per_m * z^2 (metres; > 0 and >= 0). The
  /// defaults are near a structured-light sensor's (Nguyen, Izadi & Lovell 2012, Kinect v1).
  double noise_abs_m = 0.0015;
  double noise_quad_per_m = 0.0019;
  /// A cell is planar when its RMS about its own plane is at most this many sigma, > 0, and its
  /// plane is seen at most max_incidence_deg from its mean viewing ray, in (0, 90): the points of
  /// a cell of noise lie along its rays, on a plane through the camera centre.
  double cell_rms_factor = 2;
  double max_incidence_deg = 85;
  /// Speckles: a pixel counts in its cell's statistics only when its depth is within this many
  /// sigma of its left or right neighbour's, or of the line through both in inverse depth (an
  /// isolated outlier ruins a cell's fit), >= 0; 0 = every pixel counts. The pixels are
  /// labelled from the raw range either way.
  double speckle_factor = 4;
  /// A cell joins a region when its points' RMS about the region's plane is at most this many
  /// sigma and its normal is within grow_angle_deg of the region's; > 0 and in (0, 90).
  double grow_rms_factor = 2;
  double grow_angle_deg = 10;
  /// Adjacent regions merge when their normals are within merge_angle_deg (in (0, 90)) and the
  /// merged plane raises the residuals' sum of squares, in units of sigma^2, by at most
  /// merge_max_extra a point of the smaller region (>= 0): two pieces of one wall merge, a door
  /// 3 cm proud of it does not once the noise is below that.
  double merge_angle_deg = 5;
  double merge_max_extra = 1;
  /// Regions of fewer cells are dropped, >= 1.
  int min_plane_cells = 3;
  /// A plane whose inliers are fewer than this share of its own cells' ranged pixels is dropped
  /// and the pixels labelled again without it, in [0, 1]: a line of cells along a crease, each
  /// with points of both surfaces, fits a chamfer whose pixels go to the two surfaces.
  double min_own_share = 0.5;
  /// A pixel is on a plane when its depth is within this many sigma of the plane's depth along
  /// its ray (the sensor's axial noise; a perpendicular band would take pixels far along rays
  /// that graze the plane), > 0.
  double inlier_factor = 3;
  /// Planes with fewer inlier pixels are dropped, >= 3.
  int min_plane_inliers = 200;
  /// Use the AVX2 pixel kernel when the CPU has it. The results are the same either way (the
  /// portable kernel does the same operations in the same order); for tests and comparisons.
  bool use_simd = true;

  void Check() const;
  /// sigma(z), metres.
  double Sigma(double depth_m) const { return noise_abs_m + noise_quad_per_m * depth_m * depth_m; }
};

struct RangePlane {
  Plane plane;        ///< least squares on the inlier pixels' points, weighted by 1 / sigma(z)^2
  int cells = 0;      ///< grid cells grown into it
  int inliers = 0;    ///< pixels with range within the noise band, labelled with it
  int area_px = 0;    ///< labelled pixels (inliers, holes and outliers inside its cells)
  int ranged_px = 0;  ///< labelled pixels with range (inliers and outliers)
  double rms_m = 0;   ///< RMS distance of the inliers to the plane, with the same weights
  double normal_sigma_deg = 0;  ///< 1-sigma uncertainty of the normal (PlaneMoments::Fit)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< weighted mean inlier, camera frame
};

struct RangePlanesResult {
  cv::Mat1i labels;                ///< plane index per pixel, -1 = none
  std::vector<RangePlane> planes;  ///< by inliers, descending
  int planar_cells = 0;            ///< cells that passed the planarity test
  int cells = 0;                   ///< cells in the grid
  long ranged_px = 0;              ///< pixels with range in the map
  std::vector<StageTime> timings;  ///< cells, grow, merge, pixels
};

/// Error(kBadInput) for an empty depth map or a bad calibration; Error(kInvalidArgument) for bad
/// options. Depth <= 0, NaN or inf is no range.
RangePlanesResult ExtractRangePlanes(const cv::Mat1f& depth_m, const StereoCalibration& calib,
                                     const RangePlanesOptions& options);

}  // namespace stereoplanes::patches
