// Stages 3 and 4 (seed 000, section IV.B).
// - Global match with the ground-plane cue: a region below the horizon is warped into the right
//   image by the homography the known ground plane induces, H = K (R - t n^T / d) K^-1, which for
//   a rectified pair is the disparity plane of the ground (eq. 1); the region is ground when the
//   mean SAD (eq. 2) is under a threshold. Border points do not vote.
// - Local match of interest points: the natural matching primitive, a window shaped by the region
//   mask dilated across the boundary and sized by the region (eq. 3), colour SAD over the
//   disparity range (eq. 4), confidence C = SAD1 / SAD2 (eq. 5), sub-pixel refinement and a
//   left-right cross-check.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/boundary/boundary.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/segmentation.h"

namespace stereoplanes::match {

struct MatchOptions {
  int min_disparity_px = 0;   ///< search range start, pixels
  int max_disparity_px = 64;  ///< search range end (inclusive), > min_disparity_px
  int window_min_px = 7;      ///< natural window size bounds (odd, >= 3)
  int window_max_px = 21;
  int mask_dilation_px = 2;  ///< pixels across the region boundary included, [0, 5]
  /// A match is reliable when C = SAD1 / SAD2 is at most this and the cross-check passes, (0, 1].
  double max_confidence_ratio = 0.85;
  double cross_check_tolerance_px = 1.0;  ///< >= 0
  /// Ground: a region is ground when its mean SAD per pixel and channel under the ground plane is
  /// at most this (grey levels), > 0, and at least min_ground_fraction of it is below the horizon.
  double ground_max_mean_sad = 9.0;
  double min_ground_fraction = 0.9;
  int ground_sample_step_px = 2;  ///< pixel stride of the region sampling, >= 1
  /// Pixel stride when the right camera's response is estimated under every region's plane
  /// (EstimateGainBiasUnderPlanes in the pipeline), >= 1: sparser than on the ground alone, as
  /// many pairs (every 2nd pixel cost 5 ms there, every 4th 1.5 ms).
  int gain_planes_sample_step_px = 4;
  /// With a ground plane, the pipeline maps the right image into the left camera's response
  /// (EstimateGainBias on the ground regions, CompensateGainBias) before the local matching;
  /// without one (or with too few ground pixels), from the regions' first planes
  /// (EstimateGainBiasUnderPlanes) before the re-match.
  bool compensate_gain = true;
  /// Ground pixels used for the gain: those whose 4 neighbours differ from them by at most this
  /// (sum over channels, grey levels, >= 0), at least gain_min_pixels of them (>= 10), with a
  /// Huber threshold of gain_huber_grey (grey levels, > 0) on the residuals of the fit.
  double gain_max_edge_contrast = 24;
  int gain_min_pixels = 500;
  double gain_huber_grey = 3;
  /// Re-matching along a plane (RematchAlongPlanes): the window is slanted by the plane's
  /// disparity gradient and searched this far either side of the plane's disparity, pixels, > 0,
  double rematch_radius_px = 2.0;
  /// in steps of this, pixels, in (0, rematch_radius_px].
  double rematch_step_px = 0.5;
  /// The re-match's sub-pixel offset: from the equiangular (V) line through the three costs
  /// around the minimum when true, else from the parabola through them. A window that follows
  /// the surface gives a SAD curve with a V-shaped minimum, which the parabola pulls towards the
  /// nearest step: a box edge matched 0.12 px far became 0.05 px (over eight layouts of the bench
  /// scenes within 125 -> 129 of 235). The first match keeps the parabola: its fronto-parallel
  /// windows round the curve on slanted surfaces (with the V there the arm's table top went
  /// 0.8 -> 9.6 degrees in one layout).
  bool rematch_equiangular = true;
  /// Memory per worker thread for the rows of SAD costs the local match reads, MiB (>= 0): a
  /// ring of window_max_px + 1 image rows, fewer when that exceeds this; fewer rows only means
  /// rows computed again (same result).
  int cost_cache_mib = 128;

  void Check() const;
};

/// The right camera's response relative to the left, per channel (B, G, R): right = gain * left
/// + bias. Real pairs differ by a few percent (exposure, vignetting, auto-gain), and on shaded
/// textureless surfaces such a difference is matched as a shift of a pixel or more.
struct GainBias {
  double gain[3] = {1, 1, 1};
  double bias[3] = {0, 0, 0};
  long pixels = 0;  ///< pixel pairs behind the estimate; 0 = none (identity)
};

/// Estimated from pixel pairs whose correspondence is known: the pixels of the ground regions
/// (`is_ground`, per label) paired with the right image under the ground's disparity plane
/// (bilinear), every ground_sample_step_px pixels; per channel a Huber-weighted line right =
/// g left + o, Deming's (both images equally noisy, the right samples' noise reduced by the
/// interpolation: a least-squares line would flatten g by the left image's noise). Pixels next to a
/// colour edge are left out (a sub-pixel misalignment there is not a response difference). Identity
/// when fewer than gain_min_pixels pairs, a spread below 10 grey levels or a gain outside [0.5, 2].
GainBias EstimateGainBias(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                          const std::vector<bool>& is_ground, const DisparityPlane& ground,
                          const MatchOptions& options);
/// The same from every region with a plane (`plane`, per label; regions without one are not
/// sampled), each region's pixels paired under its own plane, every `sample_step_px` pixels
/// (>= 1): without a ground plane, the regions' first planes. A wrong plane on a uniform region
/// still pairs its colour with itself; on a textured one it gives scattered pairs, which the
/// Huber weights discount.
GainBias EstimateGainBiasUnderPlanes(const cv::Mat3b& left, const cv::Mat3b& right,
                                     const Segmentation& seg,
                                     const std::vector<std::optional<DisparityPlane>>& plane,
                                     int sample_step_px, const MatchOptions& options);

/// The right image mapped into the left camera's response: (right - bias) / gain, rounded.
cv::Mat3b CompensateGainBias(const cv::Mat3b& right, const GainBias& gb);

/// Where the ground plane is: per region, whether it is ground and its mean SAD.
struct GroundMatch {
  std::vector<bool> is_ground;   ///< per region label
  std::vector<double> mean_sad;  ///< grey levels; +inf for regions not tested
};

/// Mean colour SAD per pixel and channel of `region` warped by a disparity plane (bilinear in the
/// right image), sampled with `step`; pixels whose match leaves the image are skipped. +inf when
/// no pixel can be compared.
double RegionPlaneCost(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                       int region, const DisparityPlane& plane, int step);

/// Per image row, the span (lo, hi) that the pixels of some regions cover in the right image
/// under their plane (+inf, -inf on rows without them).
struct RightSpan {
  std::vector<double> lo, hi;
  DisparityPlane plane;
};
RightSpan RightImageSpan(const Segmentation& seg, const std::vector<int>& regions,
                         const DisparityPlane& plane);

/// RegionPlaneCost without the pixels that `plane` hides in the right image behind a nearer
/// occluder: those whose match falls within the occluder's span on their row (1 px margin) where
/// the occluder's plane is nearer.
double RegionPlaneCostNotOccluded(const cv::Mat3b& left, const cv::Mat3b& right,
                                  const Segmentation& seg, int region, const DisparityPlane& plane,
                                  const RightSpan& occluder, int step);

/// Per region, the mean absolute horizontal colour difference between the left and right
/// neighbours of its pixels, halved (grey levels per channel, summed over channels), over the
/// pixels whose two neighbours are in the region too; 0 for regions without such pixels. How
/// much a shift along the epipolar line changes the region: near the noise level on a uniform
/// face, where the global match's SAD test holds under any plane.
std::vector<double> HorizontalTexture(const cv::Mat3b& left, const Segmentation& seg);

GroundMatch MatchGround(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                        const boundary::Boundaries& boundaries, const DisparityPlane& ground,
                        const MatchOptions& options);

struct PointMatch {
  int point = -1;           ///< index into Boundaries::points
  double disparity_px = 0;  ///< sub-pixel
  double confidence = 1;    ///< C = SAD1 / SAD2 in [0, 1]; smaller is better
  bool reliable = false;    ///< cross-checked and C <= max_confidence_ratio
};

/// Matches the interest points of every region not in `skip_region` (e.g. ground regions).
std::vector<PointMatch> MatchPoints(const cv::Mat3b& left, const cv::Mat3b& right,
                                    const Segmentation& seg, const boundary::Boundaries& boundaries,
                                    const std::vector<bool>& skip_region,
                                    const MatchOptions& options);

/// Beyond seed 000: the interest points of every region that has a plane hypothesis matched
/// again with their natural window slanted by the plane's disparity gradient (a fronto-parallel
/// window smears a receding surface's edge over several disparities), searched within
/// rematch_radius_px of the plane. A minimum at the end of that interval (an occluder's edge, a
/// plane too far off) leaves the point unmatched; the confidence is the minimum over the larger
/// end cost. Points of regions without a plane, and border points, stay unmatched.
std::vector<PointMatch> RematchAlongPlanes(const cv::Mat3b& left, const cv::Mat3b& right,
                                           const Segmentation& seg,
                                           const boundary::Boundaries& boundaries,
                                           const std::vector<std::optional<DisparityPlane>>& plane,
                                           const MatchOptions& options);

}  // namespace stereoplanes::match
