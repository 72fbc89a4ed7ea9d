// Beyond seed 000: a region's right-facing silhouette. Past the right edge of a surface in
// front of its background, the right camera (displaced to the right) sees more of the surface's
// side than the left one does: a box's side face, a sliver or nothing in the left image, shows as
// a strip in the right image. Where that side has the surface's colour, the edge the right image
// shows is the side's far edge, not the one the left image shows, and the region's points along
// that silhouette match it: behind the surface, by up to the side's depth (an arm's box front
// 0.6-8 px behind along its right edge). Confident and many, they outvote the region's other edges
// in the weighted RANSAC and tilt its plane (the box front turned 90 degrees, its pixels costing
// more than the merge allows). At the left silhouette it is the left camera that sees the side;
// when the side has the front's colour and joins its region, the side's far edge is the region's
// left boundary, hidden from the right camera, and its points match the background behind (a
// room's box, 38 degrees off). The same rule on that side fixed that box but its pixel test
// refused it (a uniform box: the pixels cost more under its true plane), and without the pixel
// test two other planes were lost (docs/BENCHMARKS.md, session 29): the rule is the right
// silhouette's only.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/fit/fit.h"

namespace stereoplanes::fit {

/// A point of the region is on its right silhouette when the other regions' pixels within
/// radius_px of it lie, on average, to its right (within 45 degrees of +x); it is past the
/// silhouette when it lies more than behind_px behind the plane of the region's other points
/// and the neighbour across it (the first other label on its row within radius_px + 2 px to its
/// right; none, or one without a plane: not past) lies more than farther_px behind that plane
/// too: the background the side face would stand in front of.
/// The other points' plane replaces the region's when they are at least min_others points
/// (ground contacts included) spread at least min_others_spread_px across their main direction,
/// its normal is known within max_normal_sigma_deg (NormalSigmaDeg over its inliers), at least
/// min_points of the silhouette's points and half of them are past it, it explains at least
/// min_gain_share of the other points' tickets that the region's plane does not (the two
/// readings disagree about the rest of the region, not only about the silhouette), it puts at
/// most max_behind_share of the other matches' tickets more than behind_px behind it beyond those
/// behind the region's plane (the occlusion ordering: a region's matches lie on its plane or in
/// front, on an occluder's edge), and it explains the region's pixels better (MeanPixelCost).
///
/// Over eight layouts of the bench scenes the default room's planes are unchanged; the arm's box
/// fronts whose right edge saw a side face went from no plane or 90 degrees to 0.08-0.51 degrees
/// (docs/BENCHMARKS.md, session 29). Each guard refused a false replacement on the bench: without
/// the normal's bound a far wall's plane from its other points (20 m, 3 px of disparity) was
/// taken; without the gain's, a door's plane through its left edge and the edges of a box in front
/// of it; without the ordering's (and without a ground), a textureless back wall's plane through
/// the edges of the furniture in front of it, 69 degrees off.
struct SilhouetteOptions {
  bool enabled = true;
  int radius_px = 2;                  ///< pixels, >= 1
  double behind_px = 1.0;             ///< pixels, > 0
  double farther_px = 1.0;            ///< pixels, > 0
  int min_points = 3;                 ///< >= 1
  int min_others = 8;                 ///< >= 4
  double min_others_spread_px = 8.0;  ///< pixels, >= 0
  double max_normal_sigma_deg = 1.0;  ///< degrees, > 0
  double min_gain_share = 0.2;        ///< in [0, 1]
  double max_behind_share = 0.05;     ///< in [0, 1]
  void Check() const;
};

/// The outcome for one region: whether the other points' plane replaced the region's, that
/// plane, and per point whether it is kept (the points past the silhouette are not).
struct SilhouetteRefit {
  bool applied = false;
  DisparityPlane plane;
  std::vector<bool> keep;
};

/// `points`: the region's matches (the first `n_matches`) and fixed points (ground contacts:
/// never on the silhouette); `plane`: the region's plane from all of them; `plane_of_region`:
/// every region's plane so far (per label of `labels`), for the neighbours across the
/// silhouette; `box`: the region's bounding box, for the pixel cost (`left`, `right`: the
/// rectified pair, the right image in the left's response). The other points' plane is fitted as
/// FitDisparityPlane does, with `fit` and `seed_salt`.
SilhouetteRefit RefitWithoutPointsPastRightSilhouette(
    const std::vector<DisparityPoint>& points, std::size_t n_matches, int region,
    const DisparityPlane& plane, const cv::Mat1i& labels, const cv::Rect& box,
    const std::vector<std::optional<DisparityPlane>>& plane_of_region, const cv::Mat3b& left,
    const cv::Mat3b& right, const StereoCalibration& calib, const FitOptions& fit,
    std::uint64_t seed_salt, const SilhouetteOptions& options);

}  // namespace stereoplanes::fit
