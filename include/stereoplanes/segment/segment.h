// Stage 1 of the planar pipeline (seed 000, section IV.A): colour segmentation of the reference
// image into homogeneous regions, small regions merged into neighbours, and the region adjacency
// graph. Two methods:
// - kGraph (default): Felzenszwalb & Huttenlocher's graph-based segmentation (IJCV 2004) with a
//   counting sort of the integer edge weights, linear in the pixel count;
// - kMeanShift: the paper's method, Comaniciu & Meer mean-shift filtering
// (cv::pyrMeanShiftFiltering)
//   followed by connected components of equal filtered colour.
#pragma once

#include <opencv2/core.hpp>

#include "stereoplanes/core/segmentation.h"

namespace stereoplanes::segment {

enum class SegmentMethod { kGraph, kMeanShift };

struct SegmentOptions {
  SegmentMethod method = SegmentMethod::kGraph;
  /// Gaussian pre-smoothing sigma in pixels, [0, 5]; 0 = none.
  double smooth_sigma = 0.8;
  /// Graph method: the scale k of the merge criterion Int(C) + k / |C|, in colour units
  /// (sum of absolute B, G, R differences), > 0. Larger = bigger regions.
  double graph_k = 600;
  /// Mean-shift: spatial and colour window radii (pixels, colour units), > 0.
  double meanshift_spatial_radius = 8;
  double meanshift_color_radius = 12;
  /// Regions smaller than this (pixels) are merged into their most similar neighbour, >= 1.
  int min_region_px = 60;
  /// Regions thinner than this (2 area / perimeter, about their width in pixels) are edge strips
  /// — the blurred band between two colours — and are dissolved into the adjacent regions of
  /// nearest colour, pixel by pixel, so that surfaces meet at their edge, [0, 10]; 0 = off.
  double max_strip_thickness_px = 3.0;
  /// Passes that give a boundary pixel to the neighbouring region whose pixels around it (5 x 5)
  /// it resembles — its colour at least boundary_refine_min_difference (sum over channels) from
  /// the mean of its own region's pixels there and under half as far from that region's, [0, 5];
  /// 0 = off (the default). One pass leaves a fifth fewer pixels on the wrong surface over the
  /// bench scenes: 138 -> 145-147 of 235 planes within over three RANSAC seeds, the arm scene
  /// 22-24 -> 34-35 (bad1 28-38 -> 22-24 %), but the rooms lose 1-3 planes each and five
  /// targeted pipeline tests break with it (docs/BENCHMARKS.md, sessions 20 and 21):
  /// `planes --boundary-refine 1` for an arm. No move leaves a region under min_region_px.
  int boundary_refine_passes = 0;
  double boundary_refine_min_difference = 6;

  void Check() const;
};

/// Segments an 8-bit BGR or grey image. Labels are dense (0..n-1) in raster order of each
/// region's first pixel, so the result is deterministic. Throws Error(kBadInput) for an empty
/// image or another type.
Segmentation SegmentImage(const cv::Mat& image, const SegmentOptions& options);

}  // namespace stereoplanes::segment
