// Views of planar blocks for the registration and map tests: each plane covers a rectangle of
// the image, with a perfect range sensor's depth under it.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/pose.h"
#include "stereoplanes/registration/registration.h"
#include "test_util.h"

namespace stereoplanes::testing {

// A view of planar blocks: plane id k covers the pixels labelled k; its depth is the plane's
// at every labelled pixel (a perfect range sensor).
inline registration::View BlockView(const cv::Mat1i& labels, const std::vector<Plane>& planes) {
  registration::View v;
  v.scene.calibration = stereoplanes::testing::SmallCalibration();
  const StereoCalibration& c = v.scene.calibration;
  v.scene.plane_labels = labels.clone();
  v.depth_m = cv::Mat1f(labels.size(), 0.0f);
  for (int id = 0; id < static_cast<int>(planes.size()); ++id) {
    ScenePlane p;
    p.id = id;
    p.plane_in_cam = planes[id];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int y = 0; y < labels.rows; ++y) {
      for (int x = 0; x < labels.cols; ++x) {
        if (labels(y, x) != id) continue;
        const double z = *p.plane_in_cam.DepthAtPixel(c, x, y);
        ++p.area_px;
        sum += c.BackProject(x, y, z);
        v.depth_m(y, x) = static_cast<float>(z);
      }
    }
    if (p.area_px == 0) continue;
    p.centroid_in_cam = sum / p.area_px;
    v.scene.planes.push_back(p);
  }
  return v;
}

// Left wall 0, end wall 1, floor 2, right wall 4 (3: a door in it, when given its own plane).
inline cv::Mat1i CorridorBlocks(bool door) {
  cv::Mat1i l(240, 320, -1);
  l(cv::Rect(0, 0, 110, 240)).setTo(0);
  l(cv::Rect(110, 0, 100, 130)).setTo(1);
  l(cv::Rect(110, 130, 100, 110)).setTo(2);
  l(cv::Rect(210, 0, 110, 240)).setTo(4);
  if (door) l(cv::Rect(225, 20, 80, 200)).setTo(3);  // most of the right wall's image
  return l;
}

inline std::vector<Plane> CorridorPlanes(double door_offset) {
  const Eigen::Vector3d n[5] = {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}, {-1, 0, 0}, {-1, 0, 0}};
  const double d[5] = {1.0, 6.0, 0.5, door_offset, 1.0};
  std::vector<Plane> out;
  for (int k = 0; k < 5; ++k) out.push_back(Plane{n[k], d[k]});
  return out;
}

inline std::vector<Plane> Moved(std::vector<Plane> planes, const Pose& b_from_a) {
  for (Plane& p : planes) p = p.Transformed(b_from_a);
  return planes;
}

}  // namespace stereoplanes::testing
