// Object ranging, stage 2 (seed 002, step 6): the objects of the left and right images paired one
// to one. A pair must lie in the same epipolar band (rows agree) with a disparity in the search
// range; its cost adds the differences of height and colour (strong cues) and of width, area and
// shape (Hu invariants; weak cues, as an occluder or the image border changes them in one view,
// so together they add at most 3), each difference divided by its tolerance. The assignment
// minimises the total cost (Hungarian method); a pair above max_cost is left unmatched and both
// objects are reported, never guessed.
#pragma once

#include <vector>

#include "stereoplanes/range/objects.h"

namespace stereoplanes::range {

struct CorrespondOptions {
  double min_disparity_px = 0;  ///< search range, pixels
  double max_disparity_px = 0;  ///< 0 = the image width
  /// Epipolar band: rows of the two objects (top, bottom or centroid) agree within
  /// max(row_tolerance_px, row_tolerance_rel * box height); > 0 and >= 0.
  double row_tolerance_px = 3;
  double row_tolerance_rel = 0.05;
  /// Tolerances of the cost terms (a term is |difference| / tolerance), all > 0:
  double area_tolerance = 0.25;    ///< |ln(A_l / A_r)|; not used when a view cuts the object
  double box_tolerance = 0.2;      ///< |ln(h_l / h_r)|, and |ln(w_l / w_r)| unless cut
  double shape_tolerance = 0.5;    ///< L1 of sign * log10 |hu_i| over the first 3 invariants
  double colour_tolerance = 0.06;  ///< L1 of the mean chromaticities b, g, r / (b + g + r)
  /// Width, area and shape together add at most this (an occluder or the border changes them
  /// in one view only), > 0.
  double weak_cue_cap = 3;
  double max_cost = 6;  ///< a pair costing more is not a pair, > 0

  void Check() const;
};

struct ObjectPair {
  int left = -1;   ///< index into the left ObjectSegmentation::objects
  int right = -1;  ///< index into the right one
  double cost = 0;
  double score = 0;  ///< exp(-cost / 4), in (0, 1]: 1 = identical
};

struct ObjectCorrespondence {
  std::vector<ObjectPair> pairs;     ///< sorted by left index
  std::vector<int> unmatched_left;   ///< left objects without a partner
  std::vector<int> unmatched_right;  ///< right objects without a partner
};

/// The cost of pairing two objects, or +inf when they cannot be a pair (different epipolar
/// band, disparity outside the search range). `image_width` is the width of both images.
double PairCost(const ImageObject& left, const ImageObject& right, int image_width,
                const CorrespondOptions& options);

/// Pairs the objects of a rectified pair's two segmentations.
ObjectCorrespondence MatchObjects(const ObjectSegmentation& left, const ObjectSegmentation& right,
                                  const CorrespondOptions& options);

}  // namespace stereoplanes::range
