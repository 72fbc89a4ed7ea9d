// A segmentation of the reference image into regions, with per-region statistics and the region
// adjacency graph (RAG). Produced by the segment stage, read by every later stage.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace stereoplanes {

struct RegionStats {
  int label = -1;                                         ///< equals the index in regions
  int area_px = 0;                                        ///< pixel count
  cv::Rect bbox;                                          ///< bounding box, pixels
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  ///< mean pixel position (x, y)
  Eigen::Vector3d mean_color = Eigen::Vector3d::Zero();   ///< mean B, G, R (or grey in [0])
  bool touches_border = false;                            ///< has a pixel on the image border
};

/// An edge of the RAG: regions a < b share `shared_boundary_px` 4-neighbour pixel pairs.
struct RegionAdjacency {
  int a = -1;
  int b = -1;
  int shared_boundary_px = 0;
};

struct Segmentation {
  cv::Mat1i labels;                        ///< label per pixel in [0, regions.size()), -1 = none
  std::vector<RegionStats> regions;        ///< indexed by label
  std::vector<RegionAdjacency> adjacency;  ///< sorted by (a, b), a < b, each pair once

  /// Labels adjacent to `label`, ascending.
  std::vector<int> Neighbours(int label) const;
};

/// A colour's chromaticity: B, G, R over their sum (a third each for black). Shading scales a
/// surface's channels alike and leaves it as it is.
Eigen::Vector3d Chromaticity(const Eigen::Vector3d& bgr);

/// Builds the statistics and the RAG of a label image whose labels are -1 or in [0, n). `image`
/// (8-bit, 1 or 3 channels, same size) gives the mean colours; pass an empty Mat to skip them.
/// Labels that do not occur get area 0. Throws Error(kBadInput) on a size mismatch.
Segmentation BuildSegmentation(const cv::Mat1i& labels, const cv::Mat& image);

/// Updates `seg` to `labels` after the pixels of the regions `changed` (labels of seg, or new
/// ones after them) were relabelled among themselves, all inside `area`: their statistics and
/// adjacency are recomputed from that area, the other regions keep theirs. Equal to
/// BuildSegmentation(labels, image) when the precondition holds.
void UpdateSegmentation(Segmentation& seg, const cv::Mat1i& labels, const std::vector<int>& changed,
                        const cv::Rect& area, const cv::Mat& image);

}  // namespace stereoplanes
