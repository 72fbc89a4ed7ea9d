// Stage 8 (beyond seed 000): per-pixel detail along the planes. A planar model gives every pixel
// of a plane the plane's disparity; a curved leaf, a rounded pot or a surface whose plane is a
// pixel off keeps that error. Here each pixel searches a narrow band of offsets from its own
// plane's disparity, with a matching cost aggregated over the pixels of its own plane and
// semi-global smoothing (Hirschmüller 2008) in offset space along four scan directions, reset
// where the plane changes. The search is relative to the plane, so a slanted plane's pixels
// compare like slanted windows. A pixel moves only where the move lowers its aggregated cost
// clearly (textureless pixels, whose costs are flat, keep their plane's disparity).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"

namespace stereoplanes::match {

/// The per-pixel matching cost of the detail and the plane choice: (1 - w) min(sum over channels
/// of |left - right|, color_truncation) + w min(|horizontal gradient difference|,
/// gradient_truncation), the right image sampled linearly; w in [0, 1], truncations in grey
/// levels, > 0. The gradient term is insensitive to a gain or offset between the cameras.
struct PixelCostOptions {
  double gradient_weight = 0.9;
  double color_truncation = 30;
  double gradient_truncation = 10;

  void Check() const;
};

struct DetailOptions {
  /// Off: every pixel keeps its plane's disparity.
  bool enabled = true;
  /// Offsets searched either side of the plane's disparity, whole pixels, [1, 7].
  int radius_px = 5;
  /// Side of the square window over which a pixel's costs are averaged (only over pixels of its
  /// own plane), odd, [1, 15].
  int window_px = 5;
  PixelCostOptions cost;
  /// Semi-global smoothing penalties, for a change of one offset and of more, >= 0, p2 >= p1.
  double p1 = 8;
  double p2 = 32;
  /// Added to a pixel's smoothed cost per pixel of offset from its plane, >= 0: the plane is
  /// the prior.
  double offset_penalty = 2;
  /// A pixel moves only when its aggregated cost at the chosen offset is at least this below
  /// its cost at its plane's disparity, > 0, and the offset is not at the band's end.
  double min_improvement = 1.5;
  /// Pixels whose window's mean absolute horizontal gradient (left image, central differences,
  /// grey levels) is below this take no part, >= 0 (0 = all): their costs are flat, and they
  /// break the smoothing paths. Image noise of 1 grey level gives about 1.1. At 2 the real
  /// scenes score as with every pixel and the stage takes 12 instead of 17 ms on the bench's
  /// room (docs/BENCHMARKS.md, session 38).
  double min_texture = 2;

  void Check() const;
};

struct DetailResult {
  cv::Mat1f disparity_px;  ///< the input disparity, moved where the detail was found
  cv::Mat1b moved;         ///< 255 where a pixel moved off its plane
  long moved_pixels = 0;
};

/// `left`, `right`: the rectified pair, 8-bit BGR, same size (the right compensated for the
/// cameras' response, when known). `plane_disparity_px`: each pixel's plane disparity, non-finite
/// where none; `plane_labels`: each pixel's plane, < 0 where none (same size). Pixels without a
/// plane stay as they are, and so do those whose band reaches past the right image's ends.
/// Memory: two volumes of 64 bytes a pixel, kept between calls (39 MB at 640x480). Throws
/// Error(kInvalidArgument) for bad options and Error(kBadInput) for inputs of different sizes or
/// types.
DetailResult RefineAlongPlanes(const cv::Mat3b& left, const cv::Mat3b& right,
                               const cv::Mat1f& plane_disparity_px, const cv::Mat1i& plane_labels,
                               const DetailOptions& options);

/// Per-pixel choice among a plane and its neighbours: a region's plane is one fit (or a
/// neighbour's, adopted) for all its pixels, and where segmentation put pixels of two surfaces in
/// one region, or a curved surface's regions took planes that each fit part of it, a pixel's own
/// plane may be far off while an adjacent plane passes through it.
struct PlaneChoiceOptions {
  bool enabled = true;
  /// Only the pixels of planes whose confidence (ScenePlane::confidence: how well the plane
  /// explains its pixels, 0 = a fallback kept on its own matches) is below this choose, (0, 1];
  /// 1 = all but perfectly explained planes.
  double max_confidence = 0.5;
  /// Side of the square window of the costs compared (the detail's per-pixel cost, each window
  /// pixel under the candidate plane), odd, [1, 15].
  int window_px = 5;
  /// A pixel takes an adjacent plane when its window's mean cost under it is at least this
  /// below that under its own, > 0.
  double min_improvement = 1.0;
  PixelCostOptions cost;

  void Check() const;
};

/// `planes[i]`, `confidence[i]`: plane i's disparity form and confidence; `region_labels`: each
/// pixel's region (>= 0; a region's pixels with depth are of one plane); `plane_labels`: each
/// pixel's plane (< 0 none). Candidates of a pixel: its own plane and the planes of the pixels
/// 4-adjacent to its region. Returns each pixel's chosen plane (the input label where it keeps
/// its own or has none). Throws Error(kInvalidArgument) for bad options, Error(kBadInput) for
/// inputs of different sizes, planes and confidences of different counts, or labels beyond them.
cv::Mat1i ChoosePlanePerPixel(const cv::Mat3b& left, const cv::Mat3b& right,
                              const cv::Mat1i& region_labels, const cv::Mat1i& plane_labels,
                              const std::vector<DisparityPlane>& planes,
                              const std::vector<double>& confidence,
                              const PlaneChoiceOptions& options);

}  // namespace stereoplanes::match
