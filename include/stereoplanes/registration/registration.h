// Registration of consecutive views by their planar patches (seed 001, section V; issue 4
// part 2). Given the planes of views a and b (from `planes` or `patches`):
// - candidate correspondences are pairs of planes with similar colour distributions;
// - with the ground known in both views the motion reduces to a rotation about the ground
//   normal and a translation in the ground plane (3 DOF), as the paper does; a hypothesis comes
//   from each pair of candidate pairs whose normals are not parallel;
// - beyond the paper, with no ground, full 6 DOF from triples of candidate pairs with
//   independent normals;
// - every hypothesis is scored by transforming all planes of a into b, projecting each patch's
//   centroid into camera b and counting the planes whose parameters agree there (at least
//   min_agreeing); the most voted motion wins and is refined by least squares over its agreeing
//   pairs;
// - a motion the agreeing planes leave unconstrained in some direction (a corridor of parallel
//   walls) is reported as a failure naming that direction, never returned as a pose;
// - the paper's registration error: the mean distance between each transformed patch and the
//   measured 3D points of b inside its counterpart.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/pose.h"
#include "stereoplanes/core/scene.h"
#include "stereoplanes/registration/photometric.h"

namespace stereoplanes::registration {

struct RegisterOptions {
  int histogram_bins = 6;  ///< colour histogram bins per channel, [2, 16]
  /// Candidate pairs: Hellinger distance of the colour distributions at most this, [0, 1].
  double max_colour_distance = 0.35;
  int min_plane_px = 400;          ///< planes smaller than this take no part, >= 1
  double max_rotation_deg = 30;    ///< between the views, (0, 180]
  double max_translation_m = 2;    ///< between the views, > 0
  double min_pair_angle_deg = 20;  ///< normals of the pairs behind a hypothesis differ this much
  /// A transformed plane of a agrees with the plane of b under most of it when their normals
  /// are within agree_angle_deg and they are close where they were seen: the mean distance of
  /// each patch centroid to the other plane within agree_offset_m + agree_offset_rel times the
  /// centroids' mean range from the camera.
  double agree_angle_deg = 3;
  double agree_offset_m = 0.03;
  double agree_offset_rel = 0.02;
  /// Where a plane of a lies in b: its plane at samples_per_patch pixels (>= 1) spread evenly
  /// over its region, taken from a grid of every sample_step_px-th pixel and row (>= 1); a region
  /// thinner than the grid is represented by its centroid.
  int samples_per_patch = 48;
  int sample_step_px = 4;
  /// Scale of the plane-pair refinement's robust (Geman-McClure) weights, > 0: metres of the
  /// planes' separation where they were seen (patch centroids), and radians of normal difference
  /// counted as metres (0.005 ~ 0.3 degrees).
  double pair_refine_scale_m = 0.005;
  /// The same for two views without range data (planes from stereo, `planes`; a view whose scene
  /// says its planes were measured from range, PlanarScene::measured_from, counts as range data
  /// even when its depth is not given), > 0: their
  /// planes disagree between frames by a degree or centimetres, and at a depth camera's scale
  /// every pair weighs as an outlier, so the motion stays with the pairs of its hypothesis (the
  /// bench's stereo room sequence, same planes: rotation error 0.69 -> 0.43 degrees a frame pair,
  /// drift 13.7 -> 4.3 %; docs/BENCHMARKS.md has the current figures).
  double pair_refine_scale_no_range_m = 0.02;
  int min_agreeing = 2;  ///< agreeing pairs a motion needs (the paper: more than two), >= 2
  /// A direction is unconstrained when the agreeing normals' scatter matrix has an eigenvalue
  /// below this share of its trace (in the ground plane for 3 DOF), (0, 1).
  double min_constraint = 0.02;
  /// Planes from stereo (neither view has range data, as above): a plane's offset is known within
  /// stereo_disparity_sigma_px (> 0) x Z x |offset| / (fx x baseline), Z its patch centroid's
  /// depth (a disparity error at the centroid, across the plane; the two views' in quadrature),
  /// and a direction along which the agreeing planes fix the translation only to a standard
  /// deviation above max_free_sigma_m (> 0) is unconstrained too: a direction fixed by far planes
  /// alone. (The stereo corridor's end wall 18 m away, 0.37 m apart in two frames, and a door
  /// 10 m away put the planes' motion along the corridor 0.5 m off, reported as a success. On the
  /// bench's stereo room and corridor the registered pairs' deviations are 0.5-25 mm, those two
  /// 140 and 190 mm.) The held refinement of such a motion leaves those planes out.
  double stereo_disparity_sigma_px = 0.05;
  double max_free_sigma_m = 0.06;
  /// Motions scored at most (in a deterministic order), >= 1: bounds the time of the 6 DOF
  /// search, whose triples of candidate pairs grow with the cube of their number.
  int max_hypotheses = 200000;
  int error_step_px = 2;  ///< pixel stride of the registration error, >= 1
  /// Point-to-plane refinement with the range data (beyond seed 001), after the plane-based
  /// motion: view a's measured points on its planes (every point_refine_step_px pixels, >= 1),
  /// moved into b, against the plane of b under them; Cauchy-weighted Gauss-Newton (scale
  /// point_refine_scale_m, > 0; points farther than point_refine_max_m, > 0, left out) over the
  /// motion's degrees of freedom, at most point_refine_iterations steps (0 = off, >= 0). The
  /// residual is along b's plane normal to b's measured point under the moved point (the planes'
  /// own fit errors stay out). Needs both views' depth; kept only when it lowers the paper's
  /// registration error.
  /// A step needs point_refine_min_points points (>= 1), else the refinement is not run. Points
  /// count on a patch when within max(2 cm, 2 % of their depth) of its plane (the rule of the
  /// registration error, RegistrationError).
  int point_refine_iterations = 10;
  int point_refine_step_px = 4;
  double point_refine_scale_m = 0.002;
  double point_refine_max_m = 0.02;
  long point_refine_min_points = 100;
  /// Photometric alignment (beyond seed 001, registration/photometric.h), after the plane-based
  /// motion and the point refinement, when both views have images: view b's image aligned to
  /// view a's under a's depth (its measured range, else its planes'; planes below min_plane_px
  /// give none), from two starts — the planes' motion and no motion (consecutive frames), and a
  /// third when RegisterViews is given a predicted motion — of which the one whose residuals end
  /// with the smaller robust scale is taken. A wrong plane
  /// pairing can put the planes' motion a degree or a decimetre off, and the image still pulls
  /// the second start to the right motion. `photometric.iterations` 0 turns it off. The aligned
  /// motion is kept when it lowers the photometric cost from its start, stays within
  /// max_rotation_deg and max_translation_m, and, with both views' range, raises the
  /// registration error by at most photometric_max_error_rise (a share, >= 0) when its last
  /// step used at least photometric_free_min_points pixels (else not at all): that error, a mean
  /// over noisy range points, barely moves with the motion (a simulated sensor's room: 5.6 mm of
  /// motion changed it by 0.3 %), and a strict comparison refused alignments the image had
  /// pinned far better than the range had; a textureless corridor's thousand pixels pin less. A
  /// motion the planes leave free along one direction (see
  /// RegisterResult::unconstrained) starts without its component along that direction, and
  /// registers when the image determines it: aligned from that start, from no motion and from
  /// starts photometric_free_probe_m (>= 0) either way along the direction, at least two runs
  /// converge (their residuals' robust scale within photometric_converged_ratio, >= 1, of the best
  /// run's) and all of those arrive at
  /// one motion — within photometric_max_sigma_m (> 0) along it and photometric_agree_deg (> 0) in
  /// rotation —, the best run's last step used at least photometric_free_min_points (>= 1)
  /// pixels, and its translation's standard deviation along it is at most
  /// photometric_max_sigma_m. (A textureless corridor seen by a depth sensor to 4.5 m shows little
  /// more than its creases, which run along the corridor, and about 1000 pixels: the runs
  /// disagree, or agree on a motion 0.3 degrees off, and the pair stays unconstrained.)
  PhotometricOptions photometric;
  double photometric_max_sigma_m = 0.005;
  double photometric_max_error_rise = 0.05;
  double photometric_free_probe_m = 0.02;
  double photometric_converged_ratio = 1.2;
  double photometric_agree_deg = 0.1;
  long photometric_free_min_points = 1500;
  void Check() const;
};

/// One view: its planes (with plane_labels and calibration), optionally its image (for colour
/// distributions; without it every pair of planes is a candidate), its measured depth (for the
/// registration error) and its ground plane (both views' grounds given = 3 DOF).
struct View {
  PlanarScene scene;
  cv::Mat image;      ///< 8-bit BGR or grey, the size of scene.plane_labels; may be empty
  cv::Mat1f depth_m;  ///< measured depth, metres (<= 0 or non-finite = none); may be empty
  std::optional<Plane> ground_in_cam;
};

struct PlanePair {
  int a = -1, b = -1;    ///< ScenePlane ids
  double angle_deg = 0;  ///< between the transformed plane of a and the plane of b
  double offset_m = 0;   ///< mean distance of each patch centroid to the other plane, metres
};

struct RegisterResult {
  bool success = false;
  std::string failure;           ///< why not, when !success
  int dof = 0;                   ///< 3 (ground known) or 6
  Pose b_from_a;                 ///< maps points of view a into view b
  int candidates = 0;            ///< candidate pairs by colour
  int hypotheses = 0;            ///< motions scored (max_hypotheses at most)
  int votes = 0;                 ///< agreeing pairs of the winning motion
  std::vector<PlanePair> pairs;  ///< the agreeing pairs after refinement
  /// Eigenvector of the weakest constraint (unit, camera a frame) and its share of the trace;
  /// when the registration fails for it, the direction the planes leave free.
  Eigen::Vector3d weakest_direction = Eigen::Vector3d::Zero();
  double weakest_share = 0;
  /// Planes from stereo: the translation's standard deviation along its least known direction,
  /// metres, from the planes' offsets' uncertainty (RegisterOptions::max_free_sigma_m); 0 when
  /// not computed (range data, or the share alone left a direction free).
  double weakest_sigma_m = 0;
  /// The failure is that direction alone: a motion was agreed by `votes` pairs and `b_from_a`
  /// holds it (e.g. a corridor's walls and floor fix all but the motion along it): its
  /// translation along the direction is the predicted motion's (0 without one), and the rest of
  /// the motion is solved with that component held, so it is right in every other direction.
  /// mapping::BuildMap takes that component from the trajectory's velocity.
  bool unconstrained = false;
  /// Mean distance between the transformed patches of a and b's measured points inside their
  /// counterparts, metres (NaN without b's depth); over `error_points` points.
  double registration_error_m = 0;
  long error_points = 0;
  /// Point-to-plane refinement: points of a used in its last step (0 = not run or not kept).
  long refine_points = 0;
  /// Photometric alignment: kept (b_from_a is the aligned motion); the chosen run's pixels in its
  /// last step and how far it moved from the planes' motion (degrees, metres: large when the
  /// planes' pairing was wrong), also when the registration error refused it (0 when no run was
  /// chosen); its translation's standard deviation along weakest_direction, metres (0 when not
  /// computed).
  bool photometric = false;
  long photometric_points = 0;
  double photometric_sigma_m = 0;
  double photometric_change_deg = 0, photometric_change_m = 0;
  /// The chosen run's brightness transfer (a's intensity = gain x b's + offset): 1 and 0 unless
  /// photometric.affine_brightness.
  double photometric_gain = 1, photometric_offset = 0;
};

/// Throws Error(kBadInput) when a view's plane_labels are missing or its image has another size;
/// Error(kInvalidArgument) for bad options. A motion that cannot be found or is not determined
/// is a result with success = false and a reason, not an exception.
/// `predicted` (optional): a motion b_from_a expected from elsewhere — the last step's under
/// constant velocity (mapping::BuildMap passes it), or wheel odometry. It is one more start of
/// the photometric alignment (none when another start lies within photometric_max_sigma_m and
/// photometric_agree_deg of it; in 3 DOF its turn about the ground's normal and its translation
/// across it); it never replaces a measurement: its run passes the same tests as the others'.
RegisterResult RegisterViews(const View& a, const View& b, const RegisterOptions& options,
                             const std::optional<Pose>& predicted = std::nullopt);

/// Whether a view's planes are known as well as range data makes them: it has range data, or its
/// scene says they were measured from range (a `patches` folder read without its depth) or are
/// exact (PlanarScene::measured_from). Otherwise they are planes from stereo.
bool RangeMeasured(const View& view);

/// Planes from stereo: the standard deviation, metres, of a plane's offset where it was seen
/// (`centroid`, camera frame) from a disparity error of `sigma_px` there: sigma_px Z |offset| /
/// (fx B), Z the centroid's depth (RegisterOptions::stereo_disparity_sigma_px). 0 without a
/// positive fx B.
double StereoOffsetSigmaM(const StereoCalibration& calibration, const Plane& plane,
                          const Eigen::Vector3d& centroid, double sigma_px);

/// The paper's registration error of a motion over given pairs (a-id, b-id): mean distance of
/// b's measured points inside plane b-id to plane a-id moved into b. Points of b's patch farther
/// than max(2 cm, 2 % of their depth) from b's own plane are not on the patch (its region took
/// them from another surface) and do not count. NaN when no point.
double RegistrationError(const View& a, const View& b, const Pose& b_from_a,
                         const std::vector<PlanePair>& pairs, int step_px, long* points = nullptr);

}  // namespace stereoplanes::registration
