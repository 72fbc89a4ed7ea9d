// The planar stereo pipeline (seed 000): composes the stages segment -> boundary -> match -> fit
// -> merge -> scene on a rectified pair. It holds no algorithm of its own.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/boundary/boundary.h"
#include "stereoplanes/core/scene.h"
#include "stereoplanes/core/scene_geometry.h"
#include "stereoplanes/core/timing.h"
#include "stereoplanes/fit/fit.h"
#include "stereoplanes/fit/ground.h"
#include "stereoplanes/fit/refine.h"
#include "stereoplanes/fit/silhouette.h"
#include "stereoplanes/fit/split.h"
#include "stereoplanes/match/detail.h"
#include "stereoplanes/match/match.h"
#include "stereoplanes/merge/merge.h"
#include "stereoplanes/segment/segment.h"

namespace stereoplanes::planes {

struct PlanesOptions {
  segment::SegmentOptions segment;
  boundary::BoundaryOptions boundary;
  match::MatchOptions match;
  fit::FitOptions fit;
  /// After the regions' first planes (split.enabled): a region with a second
  /// surface beside its plane (a table leg and the underside above it, one colour) is split in
  /// two (fit::FindSecondSurface, fit::SplitRegion), and both parts fitted again on their points
  /// (those at the pixels of the region's points keep their matches; the new ones along the cut
  /// are matched by the re-match along the parts' planes). The second parts take new labels after
  /// the segmenter's.
  fit::SplitOptions split;
  merge::MergeOptions merge;
  merge::LinePriorOptions line_prior;
  fit::RefineOptions refine;
  SceneGeometryOptions scene;
  /// Without a given ground: the ground from the regions' first planes (fit::EstimateGround),
  /// then the global match, the right camera's response, the local match and the first fits
  /// again under it, as with a given one.
  fit::GroundEstimateOptions ground_estimate;
  /// With a ground (given or estimated), the regions the global match labels ground that have
  /// little horizontal texture (ground_check.max_texture) are matched like the others too, and
  /// one whose own edges stand in front of the ground is not ground (fit::CheckGroundRegions):
  /// a uniform box face seen from above passes the global match's SAD test under any plane.
  fit::GroundCheckOptions ground_check;
  /// Planes smaller than this many pixels are dropped from the scene (their pixels stay
  /// without depth), >= 1 ...
  int min_plane_px = 150;
  /// ... unless (join_small_planes) a plane of at least min_plane_px adjacent to them explains
  /// their pixels within merge.max_region_cost (the area-weighted mean SAD of their regions under
  /// it): they join the one that explains them best. A spot of a patterned backdrop fits a plane
  /// of its own from its few points, a few degrees off the backdrop's and so not merged, and is
  /// too small to be kept. Measured (docs/BENCHMARKS.md, session 37): bad1 on Aloe (third size,
  /// nonocc) 20.2 -> 17.2 %, on the Motorcycle 20.7 -> 20.0 %, on the synthetic rooms 4.1 / 5.2 /
  /// 3.2 -> 3.6 / 5.2 / 2.5 %; no synthetic plane moves.
  bool join_small_planes = true;
  /// Planes whose disparity from infinity (d + doffs) at the centroid of their pixels is below
  /// this, pixels, are beyond the depth the pair resolves and are dropped from the scene too (their
  /// pixels stay without depth), >= 0; 0 = keep every plane in front of the camera. At 1 px the
  /// depth is fx times the baseline (60 m for a 12 cm baseline at fx 500), and a matching error
  /// of 0.1 px is 10 % of it; nearer 0 a plane's depth, extent and area are noise (a pair of one
  /// image twice had given planes 16 km away with areas of 10^11 m^2 and confidence 1).
  double min_plane_disparity_px = 1.0;
  /// Before the regions' second fit, their boundary points whose edge belongs to an occluding
  /// neighbour are left out (fit::KeepPointsNotOwnedByOccluders; radius_px 0 = off). Over eight
  /// layouts of the bench scenes with right_view_tolerance_px: within 124 -> 125 of 235, box
  /// fronts behind table legs 51-66 -> 2.7-17 degrees, mean bad1 of the room scenes 8.0 -> 7.6 %.
  fit::OwnershipOptions ownership;
  /// After the regions' first fits and after each re-match's refit (not the level parts'), the
  /// points along a region's right silhouette that match a side face's far edge behind it are
  /// left out and its plane refitted on the others (fit::RefitWithoutPointsPastRightSilhouette;
  /// enabled = false: off).
  fit::SilhouetteOptions silhouette;
  /// ... and so are the points a nearer neighbour's first plane hides from the right camera by
  /// at least this (fit::KeepPointsVisibleInRightView), pixels, >= 0; 0 = off.
  double right_view_tolerance_px = 1.0;
  /// With a ground plane, each region's bottom edge above a ground region joins its fit as points
  /// at the ground's disparity (fit::GroundContactPoints, every ground_contact_step_px columns)
  /// with this many tickets each, >= 0, 0 = off: a box standing on the floor is fixed by one
  /// vertical edge and its contact line where its bottom edge, horizontal, matches nothing (over
  /// four layouts of the bench scenes within 57 -> 58 of 118, mean bad1 9.9 -> 7.7 %). Not for
  /// regions whose own matches lie along one line: their orientation is the line prior's
  /// (merge::ApplyLinePrior).
  double ground_contact_weight = 4.0;
  int ground_contact_step_px = 3;  ///< columns between those points, >= 1
  /// A contact goes when one of the region's own matches within ground_contact_radius_px of it
  /// lies at least this far in front of it (fit::ContactsNotContradicted), pixels, >= 0; 0 = keep
  /// every contact. Seen from above (an arm over a table), the ground shows below a box's side
  /// edges too, and contacts there, up to 13 px behind the box's plane, turned its fit to the
  /// table's. At 1.5 or 3 px the arm gains as much, but the stereo corridor sequence loses more
  /// contacts at its far end (map drift 0.13 -> 0.24 and 0.20 %; 0.17 % at 5 px).
  double ground_contact_max_front_px = 5;
  double ground_contact_radius_px = 3;  ///< pixels, >= 0
  /// Where each contact sits on its column: at the sub-pixel row of the colour edge when both
  /// sides are uniform and differ by at least this (grey levels, Euclidean), else half a pixel
  /// below the region's lowest pixel; >= 0, 0 = always the pixel edge. On the ground a row is
  /// about half a pixel of disparity (over eight layouts within 114 -> 117 of 235).
  double ground_contact_edge_contrast = 12;
  /// ... and within this of the pixel edge, pixels, >= 0: a blurred edge leaves a strip of mixed
  /// pixels, often labelled ground, with the edge in its middle (over eight layouts within
  /// 129 -> 132 of 235 with 1.5 against 1: a door's contacts on a 3 px strip were a row high).
  double ground_contact_max_edge_shift_px = 1.5;
  /// ... or, on a textured ground, where the colour edge's model of two uniform (or shaded) sides
  /// fails or strays, at the peak of the column's colour steps (sub-pixel, the parabola through
  /// it), when that peak is within ground_contact_max_edge_shift_px of the pixel edge: the colour
  /// edge is kept where it lies within this many pixels of the peak, else the peak; >= 0, 0 = off
  /// (the colour edge alone). Over eight layouts of the bench rooms the faces' contacts are off
  /// the true edge by a median 0.41 -> 0.20 px (90th percentile 1.47 -> 0.95) on the textured
  /// floors, as before (0.046 px) on the textureless one; planes within 177 -> 179 of 235
  /// (`bench_planes --contacts 1`, docs/BENCHMARKS.md, session 34).
  double ground_contact_peak_agreement_px = 0.5;
  /// Passes of slanted re-matching of each region's points along its plane and refitting
  /// (match::RematchAlongPlanes), [0, 5]; 0 = off.
  int rematch_passes = 1;
  /// Fitted planes must stay within the search range widened by this over the bounding box of
  /// their region's points (fit::FitOptions::min/max_disparity_px), pixels, >= 0.
  double fit_range_margin_px = 4.0;
  /// A pixel of a plane's regions takes the plane's depth only where that depth is at most
  /// this times the farthest of the plane's supporting points, >= 1 (0 = no limit): farther, the
  /// plane is extrapolated along rays that graze it (a plane seen nearly edge-on reached depths
  /// of hundreds of metres and an area of 10^5 m² at the edge of its region). Those pixels stay
  /// without depth. Not applied to the given ground plane.
  double max_extrapolation_depth_ratio = 2.0;
  /// A left image whose grey-level standard deviation (summed over channels) is below this is
  /// refused as uniform, grey levels, >= 0.
  double min_image_stddev = 0.5;
  /// The reported normal uncertainty (ScenePlane::fit_normal_sigma_deg, fit::NormalSigmaDeg)
  /// takes the residual noise of the matches as at least this, and that of the ground contacts
  /// as at least normal_sigma_min_contact_px, pixels, >= 0: a few points that happen to agree
  /// to 0.01 px do not make a plane more certain than the matcher's sub-pixel precision and
  /// the edge localisation of a contact allow. Over the bench's eight layouts the share of
  /// estimated planes whose normal error is within twice the stated sigma goes 61 -> 70 %
  /// (within 3 sigma 71 -> 79 %; docs/BENCHMARKS.md, session 36): it stays overconfident, the
  /// rest being systematic errors (points of another surface, biased contacts) that no statistic
  /// of the fit sees. Of the pipeline's decisions only the map's test of whether two planes of a
  /// frame are distinct reads it (the bench's stereo sequences: the same maps).
  double normal_sigma_min_match_px = 0.1;
  double normal_sigma_min_contact_px = 0.5;
  /// Stage 8: per-pixel detail along the planes (match::RefineAlongPlanes) for the dense
  /// disparity and depth; the planes themselves are not changed by it.
  /// Stage 8a, before the detail: the pixels of a plane that explains them poorly may take an
  /// adjacent plane that explains them better (match::ChoosePlanePerPixel; the dense maps only:
  /// plane_labels and the planes keep the regions' planes).
  match::PlaneChoiceOptions plane_choice;
  /// ... within the disparities of the adjacent plane's own pixels, widened by this fraction of
  /// their disparity from infinity, >= 0: a plane extrapolated far from its pixels (the given
  /// floor above its horizon) reaches any depth (a room's pixel took 50 m without it). At 0 Aloe*
  /// loses 1.2 points, at 0.1-0.5 nothing (docs/BENCHMARKS.md, session 38).
  double plane_choice_reach = 0.25;
  match::DetailOptions detail;
  /// ... and a pixel keeps a move only within this fraction of its plane's disparity from
  /// infinity (d + doffs), (0, 1]: within about that share of its plane's depth. A few pixels
  /// of disparity are metres on a distant plane.
  double detail_max_relative_offset = 0.2;
  /// Pixels of no plane (in no planar region, or past a plane's extrapolation limit) are given
  /// the smaller disparity of the nearest plane pixels left and right along their row, the
  /// farther surface (PlanesResult::filled marks them; their plane_labels stay -1), and the detail
  /// searches around it, each hole region as a plane of its own. Measured (docs/BENCHMARKS.md,
  /// session 38): bad1 on Aloe* 13.9 -> 11.6 %, on the Motorcycle 17.1 -> 13.4 %, on the
  /// synthetic room 3.7 -> 3.3 %.
  bool fill_holes = true;
  void Check() const;
};

/// The ground plane in the camera frame from the camera's height above it and its attitude:
/// up_in_cam = Rz(roll) Rx(pitch) (0, -1, 0), so pitch > 0 looks down and roll > 0 turns the
/// image clockwise. Heights in metres (> 0), angles in degrees.
Plane GroundPlaneFromAttitude(double height_m, double pitch_deg, double roll_deg);

struct PlanesInput {
  cv::Mat left, right;  ///< rectified, 8-bit BGR or grey, same size
  StereoCalibration calibration;
  /// Enables the global match (stage 3); without it the ground is estimated
  /// (PlanesOptions::ground_estimate).
  std::optional<Plane> ground_in_cam;
};

using stereoplanes::StageTime;

struct PlanesResult {
  PlanarScene scene;  ///< planes, relations, plane_labels
  Segmentation segmentation;
  boundary::Boundaries boundaries;
  std::vector<match::PointMatch> matches;
  std::vector<bool> ground_regions;    ///< per region: labelled ground by the global match
  std::optional<Plane> ground_in_cam;  ///< the ground used: given, estimated, or none
  bool ground_estimated = false;       ///< ground_in_cam was estimated
  /// The estimated ground's regions and the standard uncertainty of its normal, degrees
  /// (fit::GroundEstimate::normal_sigma_deg: its refit's, or the jackknife over its regions').
  std::vector<int> ground_estimate_regions;
  double ground_normal_sigma_deg = 0;
  /// The right camera's response, compensated: estimated on the ground before the local match,
  /// or, when no ground gave it, under the regions' first planes before the re-match (identity
  /// when neither could: compensate_gain off, too few pixels).
  match::GainBias gain_bias;
  /// gain_bias came from the regions' first planes, not from the ground.
  bool gain_bias_from_planes = false;
  /// Dense disparity and depth: the planes', with the per-pixel detail (options.detail) where
  /// it was found, and the holes filled (options.fill_holes, `filled`); +inf where no plane and
  /// none filled.
  cv::Mat1f disparity_px;
  cv::Mat1f depth_m;
  cv::Mat1f plane_disparity_px;  ///< the planes' own disparity, +inf where no plane
  cv::Mat1b detail_moved;        ///< 255 where the detail moved a pixel off its plane
  cv::Mat1b filled;              ///< 255 where a pixel of no plane was filled (fill_holes)
  cv::Mat1b other_plane;         ///< 255 where a pixel took an adjacent plane (plane_choice)
  std::vector<StageTime> timings;
  int reliable_matches = 0;
};

/// Throws Error(kBadInput) for images that are empty, of different sizes or types, and for a bad
/// calibration; Error(kInvalidArgument) for bad options.
PlanesResult EstimatePlanes(const PlanesInput& input, const PlanesOptions& options);

}  // namespace stereoplanes::planes
