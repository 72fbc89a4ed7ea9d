// Beyond seed 000: the ground plane estimated from the regions' first planes when none is given.
// The seed's global match needs the ground (the camera's height and attitude); a robot that does
// not know its attitude, or an image from elsewhere, has none. The largest surface below the
// camera whose orientation is near the camera's assumed up is taken as the ground, and the
// pipeline then runs its ground stages with it (ground regions, the right camera's response,
// contact points, gravity) as if it had been given.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/segmentation.h"
#include "stereoplanes/fit/fit.h"

namespace stereoplanes::fit {

struct GroundEstimateOptions {
  /// Estimate the ground when none is given (the pipeline; false = run without one).
  bool enabled = true;
  /// The ground's normal is within this of the camera's assumed up (0, -1, 0), degrees, in
  /// (0, 90): a robot's camera looks roughly level.
  double max_tilt_deg = 30;
  /// The regions that agree with the ground cover at least this fraction of the image, (0, 1].
  double min_area_fraction = 0.05;
  /// A region agrees with a candidate ground when at least this fraction of its points' tickets
  /// lies within the fit's inlier threshold of it, (0, 1].
  double min_region_agreement = 0.6;
  /// The refitted ground stands on at least this many points, >= 3, ...
  int min_points = 20;
  /// ... and the standard uncertainty of its normal (NormalSigmaDeg) is at most this, degrees,
  /// > 0: the ground regions take it as their plane, and a tilt of 0.25 degrees is 17 mm of
  /// height 4 m away. A ground seen only along its far edge fixes its tilt about that edge
  /// poorly (0.6 degrees from 40 points in a band 2 px high); on the synthetic rooms and
  /// corridors the estimates are within 0.01 degrees.
  double max_normal_sigma_deg = 0.25;
  void Check() const;
};

struct GroundEstimate {
  Plane plane_in_cam;
  DisparityPlane plane;
  std::vector<int> regions;  ///< the regions that agree with it, ascending
  int points = 0;            ///< the refit's inliers
  /// The normal's standard uncertainty, degrees: the larger of the refit's statistical one
  /// (its residuals, as if independent) and the jackknife over its regions (the refit's inliers
  /// refitted by least squares without each region in turn), which sees what the regions
  /// disagree on: a floor that is not quite flat, a bias of some regions' matches. On the real
  /// Motorcycle the statistical one is 0.02 degrees where the estimate is 0.42 degrees off the
  /// plane fitted to the true points of its pixels. max_normal_sigma_deg gates the statistical one.
  double normal_sigma_deg = 90;
  double statistical_normal_sigma_deg = 90;  ///< the refit's alone
};

/// Whether a disparity plane's camera-frame normal is within `max_tilt_deg` of the camera's
/// assumed up (0, -1, 0): a ground candidate.
bool NearUp(const DisparityPlane& plane, const StereoCalibration& calib, double max_tilt_deg);

/// The ground from the regions' first planes (`plane_of_region`) and their matched points
/// (`points`, per region), `area_px` per region and `image_px` the image's size: every region
/// whose plane is near the assumed up and below the camera seeds a candidate; a candidate's
/// support is the area of the regions whose points agree with it (min_region_agreement); the
/// best supported one (ties: the lower label) is refitted by `fit` (RANSAC, seeded) on the
/// agreeing regions' points. nullopt when no candidate passes min_area_fraction, min_points,
/// max_normal_sigma_deg and max_tilt_deg after the refit. Deterministic.
std::optional<GroundEstimate> EstimateGround(
    const std::vector<std::optional<DisparityPlane>>& plane_of_region,
    const std::vector<std::vector<DisparityPoint>>& points, const std::vector<int>& area_px,
    long image_px, const StereoCalibration& calib, const FitOptions& fit,
    const GroundEstimateOptions& options);

/// Beyond seed 000: the global match's test (a region's mean SAD under the ground, stage 3) passes
/// for a uniform region under any plane, so a box's uniform face seen from above is labelled
/// table. Its own edges tell it apart: they lie in front of the ground, where nothing beside them
/// explains them, while the ground's edges lie on it (creases with the walls, contacts of what
/// stands on it) or carry the disparity of an occluder in front of it, which the occluder's own
/// plane explains (a table leg before the floor).
struct GroundCheckOptions {
  bool enabled = true;
  /// Only the ground regions with at most this horizontal texture (match::HorizontalTexture,
  /// grey levels summed over channels, >= 0) are checked, their points matched for it: on a
  /// textured region the SAD test under the ground holds for the ground alone. Uniform faces
  /// under an image noise of 1 grey level measure mostly 1.4-2.6 (a shading band of one 3.6),
  /// the fragments of a textured floor 2-11 (6 of 129 below 3).
  double max_texture = 3.0;
  /// ... and those not of the ground's colour (OffGroundColour) up to this one (>= 0; when
  /// below max_texture, max_texture holds for them too). The largest ground region's colour is
  /// the floor's or the table's, and a face of another colour with some texture of its own may
  /// still pass the SAD test under the ground (the bench's arm scene given its table, layout 8's
  /// object2.front: 3.25; docs/BENCHMARKS.md session 33). Regions of the ground's colour, the
  /// floor's fragments, are not matched for it.
  double max_texture_off_colour = 6.0;
  /// A point of a ground region within this of the ground agrees with it, pixels, > 0.
  double agree_px = 1.0;
  /// A point at least this far in front of the ground (a larger disparity), pixels, >= agree_px,
  /// contradicts it unless a neighbouring region's plane explains it: ...
  double front_px = 1.5;
  /// ... a region not labelled ground, with a pixel within radius_px of the point, whose plane
  /// passes within explain_px of its disparity there, in front of the ground: the occluder owns
  /// that edge.
  int radius_px = 3;        ///< pixels, >= 1
  double explain_px = 1.0;  ///< pixels, > 0
  /// A region stops being ground when a plane fitted on its contradicting points (RANSAC, the
  /// fit's options) stands on at least min_points of them, holds at least min_share of its
  /// points that agree or contradict, (0, 1] (an agreeing point it holds counts: a face's contact
  /// line with the ground lies on both), and, when some points agree, its inliers spread over
  /// the region: their image spread (standard deviations along and across their main
  /// direction) at least min_coverage of the region's pixels' own, >= 0. That is the surface the
  /// region is, seen along its edges all round; the edges of occluders that one plane of the
  /// region's points happens to hold lie in a corner of a floor. Or when the plane of a
  /// neighbour that explains some of its points does the same with the explained points counted
  /// in front, spread over the region always: a band of a face that shading split, beside
  /// another band of it, not an occluder along one edge.
  /// Or, when nothing explains some of its points in front and a neighbour's plane the others,
  /// when the plane of all of them does the same, spread over the region: a box front on a
  /// table, whose convex edges with its sides and top lie on their planes too (the bench's arm
  /// scene given its table: 5 box fronts and 2 tops of its 60 planes taken for the table, 2 and
  /// 1 with it, docs/BENCHMARKS.md session 27). Background seen past occluders has every point in
  /// front explained; it stays ground.
  bool fit_with_explained = true;
  /// ... and, when that plane does not stand, the plane of those points with the ones that agree
  /// with the ground, under the same test: a face's contact line lies on its plane too, and its
  /// edges in front may be matched off it (a box front's right edge 0.5-6 px behind where the
  /// right camera sees past it), which tilts the plane of the points in front alone off the
  /// contact line (the bench's arm scene given its table, layout 7's object5.front: 90 -> 2.1
  /// degrees, mean bad1 over its eight layouts 4.26 -> 3.92 %; docs/BENCHMARKS.md session 31).
  bool fit_with_agreeing = true;
  /// Or when at least min_points of its points stand in front of the ground and a neighbour's
  /// plane explains them, while the region has that neighbour's colour and not the ground's:
  /// its mean chromaticity (B, G, R over their sum) within explainer_max_chroma (L1, >= 0; 0 =
  /// off) of the explaining neighbour's and at least ground_min_chroma (L1, >= 0) from the
  /// largest ground region's. Shading scales a surface's channels alike, so the faces of one
  /// box share their chromaticity under any light: a box front whose only edges in view are its
  /// convex creases with its own sides (the rest cut by the image border or horizontal) has
  /// every point in front explained, as the background seen past an occluder has, but the
  /// background keeps the ground's colour (the bench's arm scene given its table, layout 5's
  /// object1.front, docs/BENCHMARKS.md session 33). An occluder of the ground's own colour
  /// leaves the region ground, as before.
  double explainer_max_chroma = 0.03;
  double ground_min_chroma = 0.1;
  int min_points = 8;  ///< >= 3
  double min_share = 0.67;
  double min_coverage = 0.5;
  void Check() const;
};

/// The L1 distance between two regions' mean chromaticities (Chromaticity).
double ChromaticityL1(const Segmentation& seg, int a, int b);

/// The largest region labelled ground, whose colour is the ground's; -1 when none is.
int LargestGroundRegion(const Segmentation& seg, const std::vector<bool>& ground_regions);

/// Whether `region` is not of the ground's colour: its chromaticity at least
/// options.ground_min_chroma from the largest ground region's (false when that is `region` or
/// there is none).
bool OffGroundColour(const Segmentation& seg, int region, int largest_ground,
                     const GroundCheckOptions& options);

/// The ground regions' points in front of the ground by front_px (reliable matches, `points` per
/// region): at least min_points of them in a region is needed before CheckGroundRegions can
/// contradict it, which then needs the planes of the regions around it. Per region.
std::vector<bool> GroundRegionsInDoubt(const std::vector<std::vector<DisparityPoint>>& points,
                                       const std::vector<bool>& ground_regions,
                                       const DisparityPlane& ground,
                                       const GroundCheckOptions& options);

struct GroundCheck {
  std::vector<bool> contradicted;  ///< per region: labelled ground, and its edges say otherwise
  std::vector<int> agreeing, contradicting;  ///< per region, its points' counts
};

/// The rule above on every region of `ground_regions`, with `points` their reliable matches
/// (per region; a ground region without points is not contradicted), `seg` the segmentation and
/// `plane_of_region` the other regions' planes (those of ground regions are not read); `fit`
/// fits the contradicting points (seeded per region). Deterministic.
GroundCheck CheckGroundRegions(const std::vector<std::vector<DisparityPoint>>& points,
                               const Segmentation& seg, const std::vector<bool>& ground_regions,
                               const DisparityPlane& ground,
                               const std::vector<std::optional<DisparityPlane>>& plane_of_region,
                               const FitOptions& fit, const GroundCheckOptions& options);

}  // namespace stereoplanes::fit
