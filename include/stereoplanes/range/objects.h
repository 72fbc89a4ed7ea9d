// Object ranging, stage 1 (seed 002, section 2.1 and steps 1-5): the objects of one image by edge
// segmentation — grey conversion (or, by default, the colour gradient), Canny edges, dilation, gap
// and hole filling, regrowth into the edge band, Gaussian smoothing, connected components — and
// their area moments (eqs. 1-4).
//
// Filling: the regions that the dilated edges enclose (they touch no image side) are holes and
// become objects. Beyond the paper, a region that touches exactly one image side and is not too
// large is an object cut by the image border and is kept too (flagged), so that a box half out of
// view is still found. Each edge pixel within dilate_px + 1 of a region joins the nearest one, so
// every object gets back the band the dilation took, edge lines that enclose nothing stay
// background, and two objects that touch stay two (the paper's filling would fuse them). Parts of
// one object are merged: a hole that no background touches (a label on a box) joins the largest
// hole around it, and adjacent holes of the same colour join.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace stereoplanes::range {

struct ObjectSegmentOptions {
  /// Canny hysteresis thresholds on the L2 norm of the 3x3 Sobel gradient of the grey image;
  /// 0 < low <= high.
  double canny_low = 40;
  double canny_high = 100;
  /// Edges of the colour gradient (the strongest channel's) instead of the grey image's: the
  /// paper works on grey, where a red and a blue box of equal brightness have no edge between
  /// them. Ignored for grey images.
  bool colour_edges = true;
  /// Dilation of the edge map, pixels (the paper's 3), in [0, 15]; closes gaps up to about twice
  /// this.
  int dilate_px = 3;
  /// Gaussian smoothing of the cleaned mask before it is thresholded at one half, pixels, in
  /// [0, 10]; 0 = none.
  double smooth_sigma_px = 1.0;
  /// Segment at 1 / downsample of the resolution (1, 2 or 4): edges, filling and growth cost
  /// downsample^2 less, the dilation is divided by it (at least 1 px), and the masks are brought
  /// back to full resolution, where moments and (downstream) the sub-pixel sides are measured.
  /// The default 2 ranges as well as 1 on the synthetic set-up at a third of the time
  /// (docs/BENCHMARKS.md); objects narrower than about 2 (dilate_px + 1) px vanish either way.
  int downsample = 2;
  /// Objects smaller than this are dropped, pixels (full resolution), >= 1.
  int min_area_px = 150;
  /// Objects larger than this share of the image are background, in (0, 1].
  double max_area_fraction = 0.3;
  /// Adjacent regions are parts of one object when their mean chromaticities (b, g, r) / sum
  /// differ by less than this (L1), >= 0 ...
  double merge_colour_tolerance = 0.04;
  /// ... and their brightnesses by less than this (|ln ratio|), >= 0.
  double merge_brightness_tolerance = 0.2;
  /// Keep objects cut by one image side (their centroids need the mutual-visibility correction
  /// of MeasureRanges).
  bool keep_border_objects = true;

  /// Error(kInvalidArgument) naming the field and the rule when a value is out of range.
  void Check() const;
};

/// Bits of ImageObject::border.
enum BorderSide : unsigned {
  kBorderLeft = 1,
  kBorderTop = 2,
  kBorderRight = 4,
  kBorderBottom = 8,
};

struct ImageObject {
  int label = 0;     ///< its value in ObjectSegmentation::labels (index + 1)
  long area_px = 0;  ///< A_T
  cv::Rect box;      ///< bounding box
  /// Area centroid (x̄, ȳ) of eqs. 2 and 4, pixels (pixel centres at integers).
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  std::array<double, 7> hu{};  ///< Hu's moment invariants of the mask
  Eigen::Vector3d mean_bgr = Eigen::Vector3d::Zero();
  unsigned border = 0;  ///< BorderSide bits of the image sides the mask touches
  /// How the centroid's x moves with the boundary: sqrt(sum over boundary pixels of
  /// (x - x̄)^2) / A. The centroid's standard error is this times the boundary's localisation
  /// error in pixels.
  double centroid_x_spread = 0;
};

struct ObjectSegmentation {
  cv::Mat1i labels;                  ///< 0 = background, k + 1 = objects[k]
  std::vector<ImageObject> objects;  ///< in raster order of each object's first pixel
};

/// Segments an 8-bit BGR or grey image. Error(kBadInput) for an empty image or another type;
/// Error(kInvalidArgument) for bad options. Deterministic.
ObjectSegmentation SegmentObjects(const cv::Mat& image, const ObjectSegmentOptions& options);

}  // namespace stereoplanes::range
