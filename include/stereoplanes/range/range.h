// Object ranging for pick-and-place (seed 002): objects by edge segmentation in both images of a
// rectified pair, paired one to one, centroid disparity, and a range from a fitted range curve or
// from the stereo geometry, with the 3D centroid and an uncertainty.
//
// Disparity. The paper's disparity is the Euclidean distance between the two centroids (eq. 5);
// for a rectified pair it equals the horizontal difference when the rows agree, and both are
// reported. The disparity used is the horizontal difference of the *mutually visible* centroids:
// each mask keeps only the pixels whose partner at the current disparity lies inside the other
// image and on the partner object, and the centroids are recomputed until the disparity settles.
// For an object fully seen in both views this is the plain centroid difference; for an object cut
// by the image border or partly hidden by a nearer one it removes the bias that the unequal
// visible parts put into the plain centroids. Binary masks move in whole pixels, so the centroid
// of an object with vertical sides is quantised to half pixels (1.6 % of range at 31 px); the
// sub-pixel positions of the silhouettes' sides (RangeOptions::subpixel_edges) recover the shift
// that the anti-aliased edges carry. Sides that touch another object or the image border do not
// vote, so an occluded or cut object is ranged from its clean sides.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/timing.h"
#include "stereoplanes/range/correspond.h"
#include "stereoplanes/range/curve.h"
#include "stereoplanes/range/objects.h"

namespace stereoplanes::range {

struct RangeOptions {
  ObjectSegmentOptions segment;
  CorrespondOptions correspond;
  /// Mutual-visibility refinements of the disparity, in [0, 20]; 0 = the plain centroid
  /// difference of the paper.
  int visibility_iterations = 4;
  /// Sub-pixel disparity from the silhouettes' sides: on every row both views share, each side's
  /// position from the anti-aliased colour transition (a pixel on the edge mixes the object's and
  /// the outside colour by the share it covers); the disparity is the robust mean of the per-row
  /// differences. Binary masks alone quantise a vertical side to whole pixels.
  bool subpixel_edges = true;
  /// Smallest colour difference (Euclidean, grey levels) across a side for it to vote, > 0.
  double min_edge_contrast = 12;
  /// Per-row side differences within this of their median make the sub-pixel disparity,
  /// pixels, > 0.
  double edge_consensus_px = 0.75;
  /// Boundary localisation error behind the disparity uncertainty, pixels, in (0, 5].
  double edge_sigma_px = 0.3;
  /// An object is `occluded` when more than this share of a mask has its partner pixel on
  /// another object, in (0, 1).
  double occlusion_fraction = 0.03;
  /// Rows of paired centroids differing by more than this give a rectification warning, pixels.
  double max_row_offset_px = 1.5;

  void Check() const;
};

struct RangeInput {
  cv::Mat left, right;                           ///< rectified, 8-bit BGR or grey, same size
  std::optional<StereoCalibration> calibration;  ///< for the geometric range and 3D positions
  std::optional<RangeCurve> curve;               ///< for the curve range
};

struct RangedObject {
  int id = 0;            ///< 1-based, in the order of the left objects
  int left_index = -1;   ///< into RangeResult::left.objects
  int right_index = -1;  ///< into RangeResult::right.objects
  double match_score = 0;
  Eigen::Vector2d centroid_left = Eigen::Vector2d::Zero();  ///< plain area centroids
  Eigen::Vector2d centroid_right = Eigen::Vector2d::Zero();
  double disparity_euclidean_px = 0;  ///< eq. 5
  double disparity_centroid_px = 0;   ///< x̄_l - x̄_r
  double row_offset_px = 0;           ///< ȳ_l - ȳ_r (0 for a perfect rectification)
  double disparity_mask_px = 0;       ///< of the mutually visible centroids
  int edge_rows = 0;  ///< sides that gave the sub-pixel disparity (0: the masks' estimate is used)
  double disparity_px = 0;  ///< the one ranged: from the sub-pixel edges, else disparity_mask_px
  Eigen::Vector2d visible_centroid_left = Eigen::Vector2d::Zero();
  double disparity_sigma_px = 0;     ///< standard error of disparity_px
  double visible_fraction_left = 1;  ///< share of each mask seen in both views
  double visible_fraction_right = 1;
  bool touches_border = false;  ///< a mask touches an image side
  bool occluded = false;        ///< partly hidden in one view by another object
  std::optional<double> range_curve_m, range_curve_sigma_m;
  bool extrapolated = false;  ///< the disparity is outside the curve's calibrated range
  std::optional<double> range_geometry_m, range_geometry_sigma_m;
  /// The range reported: from the curve when there is one, else from the geometry.
  std::optional<double> range_m, range_sigma_m;
  std::optional<Eigen::Vector3d> position_in_cam;  ///< 3D centroid, needs the calibration
};

struct RangeResult {
  ObjectSegmentation left, right;
  ObjectCorrespondence correspondence;
  std::vector<RangedObject> objects;
  std::vector<std::string> warnings;  ///< extrapolation, rectification, objects at infinity
  std::vector<StageTime> timings;     ///< segment_left, segment_right, correspond, range
};

/// Error(kBadInput) for empty images, different sizes or types, a bad calibration or curve;
/// Error(kInvalidArgument) for bad options.
RangeResult MeasureRanges(const RangeInput& input, const RangeOptions& options);

}  // namespace stereoplanes::range
