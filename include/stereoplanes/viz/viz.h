// Pictures and point clouds of results, at the edge of the pipeline: nothing upstream depends on
// this stage.
#pragma once

#include <opencv2/core.hpp>

#include "stereoplanes/core/scene.h"
#include "stereoplanes/core/segmentation.h"
#include "stereoplanes/io/ply_io.h"
#include "stereoplanes/range/range.h"

namespace stereoplanes::viz {

/// The left image with region boundaries, plane outlines, and for each plane larger than
/// `min_label_px` its normal drawn as an arrow from the patch centre with "(a, b, c) D=x.xx m"
/// beside it, as in seed 000's Fig. 4.
cv::Mat3b DrawOverlay(const cv::Mat& left, const Segmentation& seg, const PlanarScene& scene,
                      int min_label_px = 2000);

/// The left image with each ranged object outlined (green; orange when occluded or cut by the
/// border), its mutually visible centroid marked and "#id Z=0.453 m" written beside it;
/// unmatched left objects outlined in red.
cv::Mat3b DrawObjects(const cv::Mat& left, const range::RangeResult& result);

/// Depth coloured with a fixed map (near = warm) between min and max depth; invalid pixels black.
cv::Mat3b ColorizeDepth(const cv::Mat1f& depth_m, double min_m, double max_m);

/// Points of every valid depth pixel (every `stride`-th), coloured from the image, with the plane
/// id from `labels` (-1 none).
io::PointCloud MakePointCloud(const cv::Mat1f& depth_m, const cv::Mat& image,
                              const cv::Mat1i& labels, const StereoCalibration& calib,
                              int stride = 1);

}  // namespace stereoplanes::viz
