// Planes against ground-truth planes: for each ground-truth plane the estimated plane that
// overlaps it most (by pixels of the two label images), and how far it is off.
#pragma once

#include <string>
#include <vector>

#include "stereoplanes/core/scene.h"

namespace stereoplanes::eval {

struct PlaneEvalOptions {
  /// Ground-truth planes smaller than this fraction of the image are listed but not summarised.
  double min_area_fraction = 0.01;  ///< in [0, 1]
  /// A ground-truth plane counts as found when its best match has at least this IoU.
  double found_iou = 0.5;  ///< in (0, 1]
  void Check() const;
};

struct PlaneMatch {
  int gt_id = -1;
  std::string gt_name;
  PlaneClass gt_class = PlaneClass::kUnknown;
  int gt_area_px = 0;
  bool summarised = false;          ///< large enough to enter the summary
  int est_id = -1;                  ///< best-overlapping estimated plane, -1 = none
  double iou = 0;                   ///< of the two pixel sets
  double recovered_fraction = 0;    ///< share of the GT pixels labelled with est_id
  double normal_error_deg = 0;      ///< angle between the normals
  double offset_error_m = 0;        ///< |d_est - d_gt|
  double depth_error_m = 0;         ///< along the ray through the GT patch centroid
  double depth_error_relative = 0;  ///< depth_error_m / depth of the GT centroid
  bool found = false;               ///< est_id >= 0 and iou >= found_iou
};

struct PlaneEvalReport {
  std::vector<PlaneMatch> matches;  ///< one per GT plane with pixels, by GT id
  int summarised = 0;               ///< GT planes above the size limit
  int found = 0;                    ///< of those, found
  double mean_normal_error_deg = 0, max_normal_error_deg = 0;  ///< over found summarised planes
  double mean_depth_error_relative = 0, max_depth_error_relative = 0;
  double mean_iou = 0;  ///< over summarised planes (0 for those not found)
};

/// Both scenes need plane_labels of the same size (Error(kBadInput) otherwise). The ground
/// truth's calibration is used for the depth errors.
PlaneEvalReport EvaluatePlanes(const PlanarScene& gt, const PlanarScene& estimate,
                               const PlaneEvalOptions& options);

}  // namespace stereoplanes::eval
