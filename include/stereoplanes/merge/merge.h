// Stage 6 (seed 000, section IV.C): plane merging and refinement. Regions whose own plane is
// missing or does not explain their pixels try their reliable neighbours' planes (the modified
// neighbouring plane hypothesis of Tao et al. 2001), accepted only when the matching cost under
// that plane is below a threshold; then adjacent regions with the same or very close planes are
// merged, recursively until nothing merges, and each merged plane is refitted on all its points.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/scene.h"
#include "stereoplanes/core/segmentation.h"
#include "stereoplanes/fit/fit.h"

namespace stereoplanes::merge {

struct MergeOptions {
  /// A plane explains a region when the region's mean colour SAD per pixel and channel under it
  /// is at most this, grey levels, > 0: a region keeps its own plane, or adopts the neighbour's
  /// plane that explains it best.
  double max_region_cost = 9.0;
  /// A region whose own plane costs more than max_region_cost, but at most this (or
  /// max_region_cost, the larger), grey levels, > 0, keeps that plane when no neighbour's plane
  /// explains it: its own matches vouch for the plane, where a neighbour's plane has only the
  /// cost. On real images texture, noise and the interpolation of a sub-pixel shift raise the
  /// cost of a right plane: on Middlebury 2014's Motorcycle (quarter size, scripts/real-data.sh)
  /// 95.6 % of the pixels of planes costing up to 5 are within 1 px, 85 % at 5-9, 70 % at 9-15,
  /// 59 % at 20-30 and 49 % at 30-50, and 9 alone left 30 % of the image without disparity.
  double max_own_region_cost = 30.0;
  /// ... when the plane is a clear minimum of the region's cost: shifted by own_plane_shift_px
  /// (> 0) towards and away from the camera, it costs at least own_plane_min_cost_rise (>= 1)
  /// times as much either way. A plane through an occluder's edge and the surface behind it,
  /// turned far from both, is kept out (it reached 10 m in a 6 m room). With both and the test
  /// for every fallback (session 35), bad1 on the Motorcycle 35.2 -> 25.6 % (without the shift
  /// test 20.6 %), the same planes within over the bench's eight layouts and the rooms' bad1
  /// 5.3-5.9 -> 4.4-5.5 % (docs/BENCHMARKS.md, session 35); the exemption below since.
  double own_plane_shift_px = 1.0;
  double own_plane_min_cost_rise = 1.1;
  /// ... or, without the shift test, when the plane's depth over the region's box varies by at
  /// most this factor (deepest corner over nearest, all in front of the camera), >= 1. A uniform
  /// region costs about the same under nearby shifts, so the test refuses the right planes of
  /// textureless surfaces too; the plane it is there for leans far from its points (through an
  /// occluder's edge at 22 px and the wall behind at 12-15 px, its box spanning 0-23 px) and
  /// varies far more. 2: the Motorcycle 25.6 -> 20.7 % (StereoSGBM 21.6 %), the rooms' bad1
  /// 4.4-5.5 -> 3.2-5.2 %, the same planes within (docs/BENCHMARKS.md, session 36); 1 = the test
  /// for every fallback but fronto-parallel ones.
  double own_plane_exempt_depth_ratio = 2.0;
  /// Two planes are "the same" when their disparities differ by at most this at the corners of
  /// both regions' boxes, pixels, > 0 ...
  double max_disparity_difference_px = 0.6;
  /// ... and their camera-frame normals by at most this, degrees, > 0.
  double max_angle_deg = 3.0;
  int cost_sample_step_px = 2;  ///< pixel stride of the cost, >= 1
  int max_passes = 8;           ///< adoption and merging passes, >= 1
  /// A fragment of its neighbour: two adjacent regions of one colour under shading (mean
  /// chromaticities, B G R over their sum, within fragment_max_chroma in L1, and mean brightnesses
  /// within fragment_max_brightness_ratio, >= 1) merge also when their planes differ away from
  /// their points, if the plane of the side with at least fragment_min_support_ratio (>= 1) times
  /// the other's matched points explains at least fragment_min_explained_share ([0, 1]) of the
  /// other's points within fragment_tolerance_px (> 0), and when they meet without an edge: the
  /// mean colour step across their shared boundary (4-neighbour pixel pairs, summed over the
  /// channels) at most fragment_edge_factor (>= 0) times the larger mean step between
  /// neighbouring pixels inside either, plus fragment_edge_slack (grey levels, >= 0) — two walls
  /// of one paint meet at a crease with a step in their shading. The segmentation cuts a shaded
  /// textureless surface into bands, and a band whose few points lie in one corner of it fits a
  /// plane that is right there and tens of degrees off across it (a table top 20 degrees off
  /// over 24000 px). fragment_max_chroma = 0 turns it off.
  double fragment_max_chroma = 0.03;
  double fragment_max_brightness_ratio = 1.15;
  double fragment_min_support_ratio = 2.0;
  double fragment_min_explained_share = 0.9;
  double fragment_tolerance_px = 1.0;
  double fragment_edge_factor = 1.5;
  double fragment_edge_slack = 2.0;
  /// The steps are measured within the smaller region's box grown by this, pixels, >= 0.
  int fragment_edge_window_px = 8;
  void Check() const;
};

/// What the earlier stages know about one region.
struct RegionHypothesis {
  std::optional<DisparityPlane> plane;       ///< its own fit, if any
  std::vector<fit::DisparityPoint> inliers;  ///< the points that support it
  /// Ground contacts (where its bottom edge meets the given ground) left out of its fit: those of
  /// a region seen along one line, whose orientation the line prior chooses.
  std::vector<fit::DisparityPoint> line_contacts;
  bool fixed = false;  ///< the plane is given (ground): never refitted
  /// Gravity set the plane's orientation (level: a region split off as level, stage 5b) and its
  /// points only placed it: the line prior leaves a group of such regions alone (kGravity).
  bool level = false;
};

struct MergeResult {
  std::vector<int> group_of_region;             ///< -1 = no plane explains the region
  std::vector<DisparityPlane> group_plane;      ///< per group
  std::vector<std::vector<int>> group_regions;  ///< per group, ascending labels
  std::vector<double> group_cost;               ///< mean SAD of the group's pixels
  std::vector<int> group_support;               ///< matched points behind each group's plane
  std::vector<bool> group_fixed;                ///< contains a fixed (ground) region
};

/// The region of `regions` whose level orientation (RegionHypothesis::level) a group of them
/// keeps: the first level one with a plane, when those hold more than half of the group's points
/// (inliers); -1 otherwise. A small region of another orientation merged into a level part (a
/// fragment of a table's underside with a plane of its own) does not turn it.
int LevelRegionOfGroup(const std::vector<int>& regions, const std::vector<RegionHypothesis>& hyp);

MergeResult MergePlanes(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                        const std::vector<RegionHypothesis>& regions,
                        const StereoCalibration& calib, const MergeOptions& merge_options,
                        const fit::FitOptions& fit_options);

/// Beyond seed 000: a plane seen along one image line only (a table top whose other edges leave
/// the image, a door with one free vertical edge, a box face whose other edges are occluded) is
/// free to turn about that line: its points fix a 3D line and nothing more, and the RANSAC fit's
/// tilt about it is noise. Such a group takes, among the planes that contain its line, one
/// parallel or perpendicular to a well-constrained plane of the scene, or horizontal or vertical
/// (gravity) — man-made scenes are mostly parallel and perpendicular surfaces: the candidate the
/// scene's planes support most (by area) that its own points do not contradict (chi-square) and
/// that puts none of its matched points behind it, when it explains its pixels as well as the
/// fit did. With the ground given, planes measured in two directions that are nearly vertical or
/// level are then made exactly so when their points allow it (the gravity snap below).
struct LinePriorOptions {
  bool enabled = true;
  /// A group is seen along a line when its points' image spread across their main direction is
  /// below this (pixels, > 0) ...
  double max_spread_px = 4.0;
  /// ... and twice their standard deviation along it at least this, pixels, > 0.
  double min_length_px = 30.0;
  /// A well-constrained plane (a reference) has at least this many points, >= 3, ...
  int min_reference_points = 12;
  /// ... spread at least this far across their main direction, pixels, > 0.
  double min_reference_spread_px = 12.0;
  /// A reference orientation is used only when it is within this of containing the line
  /// (degrees, in (0, 45]) ...
  double max_line_tilt_deg = 10.0;
  /// ... and the group turns by at most this about the line to take it, degrees, in (0, 90] ...
  double max_rotation_deg = 60.0;
  /// ... and, when its regions meet the ground (RegionHypothesis::line_contacts: a box face seen
  /// along its one free vertical edge, standing on the floor), keeps those contacts within this
  /// RMS disparity (pixels, > 0) or twice the RMS of the candidate that explains them best,
  /// whichever is larger. The contacts stay out of its fit (placed where the region's lowest
  /// pixels end, they are off by a row or two when a sliver of the floor's colour separates the
  /// region from the floor: a door 0.2 -> 3.2 degrees), but they rule out the orientations that
  /// would lift its bottom edge far off the floor (a box face turned 28 degrees about its edge).
  double max_contact_rms_px = 0.5;
  /// At least contact_fit_min_points (>= 3) such contacts measure the turn about the line: the
  /// plane through the line that fits them best (`contact` orientation) replaces the choice (or
  /// its absence) when the choice leaves them over contact_fit_min_rms_px (pixels, >= 0) and over
  /// contact_fit_factor (>= 1) times that plane's RMS, and that plane's RMS is within
  /// max_contact_rms_px. A box face turned about its edge, parallel to nothing in the scene, is
  /// fitted 0.02-0.05 px RMS by its contacts; the orientations of the other planes leave them
  /// 0.15-0.85 px off.
  int contact_fit_min_points = 5;
  double contact_fit_min_rms_px = 0.12;
  double contact_fit_factor = 3.0;
  /// ... and its points stay consistent with it: the rise of their squared disparity residuals
  /// is at most this many times their noise variance (chi-square, 1 degree of freedom), > 0.
  double max_chi2 = 9.0;
  double min_sigma_px = 0.2;  ///< floor of the points' disparity noise, pixels, > 0
  /// A point adds at most this to the chi-square (squared residual over the noise variance), > 0:
  /// matches have outliers (a corner's window straddles three surfaces), and one of them must
  /// not outweigh the line's other points.
  double max_point_chi2 = 4.0;
  /// The candidate with the best log(prior) - chi2 / 2 wins. Its prior is the area of the
  /// references parallel to it (within this angle, degrees, in (0, 20]) ...
  double same_direction_deg = 5.0;
  /// ... plus, for one perpendicular to a reference, this share of that reference's area, in
  /// [0, 1] ...
  double perpendicular_share = 0.1;
  /// ... plus, for a horizontal or vertical one when the ground is given, this, pixels, >= 0.
  double gravity_weight_px = 10000.0;
  /// Occlusion ordering: a candidate loses this (log units, >= 0) for every matched point of the
  /// group more than behind_margin_px (> 0) behind it, beyond those behind the fitted plane.
  double behind_penalty = 2.0;
  double behind_margin_px = 1.0;
  /// The new plane must explain the group's pixels about as well: mean cost at most this factor
  /// of the fit's (>= 1) ...
  double max_cost_factor = 1.1;
  double cost_slack = 0.5;  ///< ... plus this, grey levels, >= 0
  /// Neighbours' edges: a group drawn through two image lines, one its own edge and the other a
  /// neighbour's (the edge of a surface in front of it, whose matches move with that surface, or
  /// of a surface seen past its edge), is as free to turn about its own line as one seen along
  /// it, and the fit through both lines is wrong (a ceiling through a cabinet's edge 10 degrees
  /// and 73 % off). Such a group tries the candidates along its own line for which every one of
  /// the neighbour's edge points lies clearly in front or clearly behind, and takes the one that
  /// explains its pixels best when that is clearly better than the fit: in textureless regions
  /// the pixels cannot tell the two readings apart and the fit stays. The neighbour's edge: the
  /// group's points within occluder_radius_px (>= 0, 0 = off) of the neighbour's pixels that the
  /// neighbour's plane explains within occluder_tolerance_px (> 0), at least
  /// min_occluder_points (>= 1) of them; the group's own line: the rest, but for a quarter at
  /// most of stragglers off their main line; clearly: by more than occluder_min_step_px (> 0);
  /// better: a mean cost at most occluder_cost_factor (> 0) times the fit's, both without the
  /// pixels the plane hides behind the neighbour in the right image. With occluder_t_junction,
  /// where the neighbour's contour runs on straight past an end of the shared edge while the
  /// group's stops (a T-junction, the image's own sign of which surface is in front), a
  /// candidate with the neighbour in front need only explain the pixels about as well
  /// (max_cost_factor, cost_slack): a textureless box behind a table leg.
  int occluder_radius_px = 3;
  double occluder_tolerance_px = 1.0;
  int min_occluder_points = 3;
  double occluder_min_step_px = 2.0;
  double occluder_cost_factor = 0.9;
  bool occluder_t_junction = true;
  /// The group's own line may leave out at most this share of the points away from the
  /// neighbour (stragglers off its main line), in [0, 1).
  double occluder_max_straggler_share = 0.25;
  /// No candidate may put the group's box corners beyond this times the depth of its farthest
  /// point, >= 1 (PlanesOptions::max_extrapolation_depth_ratio's default).
  double occluder_max_depth_ratio = 2.0;
  /// Gravity snap (with the ground given; part of the line prior, off with it): a group whose
  /// points spread in two directions and whose normal is within this of vertical or of the
  /// ground's normal (degrees, [0, 20], 0 = off) takes the weighted least-squares plane of exactly
  /// that orientation (vertical: azimuth and offset refitted, the result within the same angle of
  /// the fit) when its points' chi-square (as above, each point capped) rises by at most
  /// gravity_snap_max_chi2 (> 0) and it explains its pixels about as well (max_cost_factor,
  /// cost_slack). Walls, doors, box sides stand vertical; floors, table tops, ceilings lie level.
  /// 8 since 2026-12-24 (5 before): a box front leaning back 5-8 degrees from its edges' bias
  /// snaps (bench 170 -> 171 of 235); the frames' planes that it also makes vertical far away
  /// no longer pass for a registration's constraint (RegisterOptions::max_free_sigma_m).
  double gravity_snap_deg = 8.0;
  double gravity_snap_max_chi2 = 9.0;
  /// ... or this many times the group's number of points, whichever is larger (>= 0): edges
  /// matched 0.1-0.45 px off along their length (occlusion bands, a crease's blur, the window's
  /// dilation into a side face) raise a level box top's chi-square by 24 over its 103 points,
  /// which the statistical test alone refuses. 1 (an RMS rise of about the noise floor,
  /// min_sigma_px) since 2026-12-24, 0.25 before: box tops 1.4-2.5 degrees off snap level (bench
  /// 172 -> 175 of 235, the arm with its table given 36 -> 40 of 60); the corridor's exact east
  /// wall is snapped upright up to a 1.3 degree lean (1.1 at 0.25).
  double gravity_snap_chi2_per_point = 1.0;
  /// Without a ground plane (up_in_cam nullopt), the largest well-constrained group, when it
  /// covers at least this share of the image (a table seen from above), stands in for gravity
  /// in the snap: groups within gravity_snap_deg of parallel or perpendicular to it are made
  /// exactly so under the same tests (kParallel or kPerpendicular, that group the reference).
  /// In [0, 1], 0 = off. Man-made things stand square on what supports them; the bench's arm
  /// scene without a ground: 31 -> 36 of 60 planes within with the per-point test (session 27).
  double support_min_share = 0.25;
  /// Then a vertical group within this of parallel or perpendicular to the largest vertical
  /// reference (degrees, [0, 20], 0 = off) takes that azimuth under the same tests. Off by
  /// default: a frame's planes come out closer to the truth (eight bench layouts within 124 -> 126
  /// of 235 at 3), but every snapped plane then carries the reference's azimuth error, and
  /// frame-to-frame registration of stereo planes gets worse (docs/BENCHMARKS.md, item 13).
  double manhattan_snap_deg = 0.0;
  void Check() const;
};

struct LinePriorResult {
  std::vector<DisparityPlane> group_plane;  ///< per group, changed where the prior applied
  std::vector<OrientationSource> source;    ///< per group
  std::vector<int> reference_group;         ///< per group, -1 unless kParallel or kPerpendicular
  std::vector<double> group_cost;           ///< MergeResult::group_cost under group_plane
};

/// `regions` are the hypotheses given to MergePlanes (their inliers are the points),
/// `region_points` every region's reliable matches, `up_in_cam` the gravity direction when known
/// (the ground's normal) else nullopt.
LinePriorResult ApplyLinePrior(const cv::Mat3b& left, const cv::Mat3b& right,
                               const Segmentation& seg,
                               const std::vector<RegionHypothesis>& regions,
                               const std::vector<std::vector<fit::DisparityPoint>>& region_points,
                               const MergeResult& merged, const StereoCalibration& calib,
                               const std::optional<Eigen::Vector3d>& up_in_cam,
                               const LinePriorOptions& options, int cost_sample_step_px);

}  // namespace stereoplanes::merge
