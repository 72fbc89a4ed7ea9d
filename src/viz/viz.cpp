#include "stereoplanes/viz/viz.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/io/disparity_io.h"

namespace stereoplanes::viz {

cv::Mat3b DrawOverlay(const cv::Mat& left, const Segmentation& seg, const PlanarScene& scene,
                      int min_label_px) {
  cv::Mat3b out;
  if (left.channels() == 1) {
    cv::cvtColor(left, out, cv::COLOR_GRAY2BGR);
  } else {
    out = left.clone();
  }
  // Region boundaries, thin and grey; plane boundaries in blue over them.
  for (int y = 0; y + 1 < seg.labels.rows; ++y) {
    for (int x = 0; x + 1 < seg.labels.cols; ++x) {
      const int l = seg.labels(y, x);
      if (l != seg.labels(y, x + 1) || l != seg.labels(y + 1, x)) {
        out(y, x) = out(y, x) / 2 + cv::Vec3b(100, 100, 100);
      }
      if (!scene.plane_labels.empty()) {
        const int p = scene.plane_labels(y, x);
        if (p != scene.plane_labels(y, x + 1) || p != scene.plane_labels(y + 1, x)) {
          out(y, x) = cv::Vec3b(255, 60, 0);
        }
      }
    }
  }
  const double font = std::max(0.35, out.cols / 1600.0);
  for (const ScenePlane& p : scene.planes) {
    if (p.area_px < min_label_px || p.centroid_in_cam.z() <= 0) continue;
    const Eigen::Vector2d c = scene.calibration.Project(p.centroid_in_cam);
    // The arrow: the normal's image direction, from the centre of the patch.
    const Eigen::Vector3d tip3 = p.centroid_in_cam + 0.25 * p.distance_m * p.plane_in_cam.normal;
    Eigen::Vector2d tip = tip3.z() > 0.05 ? scene.calibration.Project(tip3) : c;
    Eigen::Vector2d dir = tip - c;
    const double len = dir.norm();
    if (len > 1e-6) dir *= std::min(60.0, std::max(20.0, len)) / len;
    const cv::Point a(static_cast<int>(c.x()), static_cast<int>(c.y()));
    const cv::Point b(static_cast<int>(c.x() + dir.x()), static_cast<int>(c.y() + dir.y()));
    cv::arrowedLine(out, a, b, cv::Scalar(0, 0, 255), 2, cv::LINE_AA, 0, 0.25);
    char text[96];
    std::snprintf(text, sizeof text, "(%.2f,%.2f,%.2f) D=%.2fm", p.plane_in_cam.normal.x(),
                  p.plane_in_cam.normal.y(), p.plane_in_cam.normal.z(), p.distance_m);
    cv::putText(out, text, a + cv::Point(4, -4), cv::FONT_HERSHEY_SIMPLEX, font,
                cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(out, text, a + cv::Point(4, -4), cv::FONT_HERSHEY_SIMPLEX, font,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return out;
}

namespace {

void Label(cv::Mat3b& out, const std::string& text, cv::Point at, double font) {
  cv::putText(out, text, at, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(out, text, at, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
}

}  // namespace

cv::Mat3b DrawObjects(const cv::Mat& left, const range::RangeResult& r) {
  cv::Mat3b out;
  if (left.channels() == 1) {
    cv::cvtColor(left, out, cv::COLOR_GRAY2BGR);
  } else {
    out = left.clone();
  }
  const cv::Mat1i& labels = r.left.labels;
  // Colour of each left label's outline.
  std::vector<cv::Vec3b> colour(r.left.objects.size() + 1, cv::Vec3b(40, 40, 230));
  for (const range::RangedObject& o : r.objects) {
    colour[r.left.objects[o.left_index].label] =
        o.occluded || o.touches_border ? cv::Vec3b(0, 150, 255) : cv::Vec3b(40, 220, 40);
  }
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const int l = labels(y, x);
      if (l == 0) continue;
      const bool edge = x == 0 || y == 0 || x + 1 == labels.cols || y + 1 == labels.rows ||
                        labels(y, x - 1) != l || labels(y, x + 1) != l || labels(y - 1, x) != l ||
                        labels(y + 1, x) != l;
      if (edge) out(y, x) = colour[l];
    }
  }
  const double font = std::max(0.4, out.cols / 1400.0);
  for (const range::RangedObject& o : r.objects) {
    const cv::Point c(static_cast<int>(std::lround(o.visible_centroid_left.x())),
                      static_cast<int>(std::lround(o.visible_centroid_left.y())));
    cv::drawMarker(out, c, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 12, 2, cv::LINE_AA);
    char text[64];
    if (o.range_m) {
      std::snprintf(text, sizeof text, "#%d Z=%.3fm%s", o.id, *o.range_m,
                    o.extrapolated ? " (extrap.)" : "");
    } else {
      std::snprintf(text, sizeof text, "#%d d=%.1fpx", o.id, o.disparity_px);
    }
    Label(out, text, c + cv::Point(8, -8), font);
  }
  return out;
}

cv::Mat3b ColorizeDepth(const cv::Mat1f& depth, double min_m, double max_m) {
  cv::Mat1b scaled(depth.size(), uchar{0});
  const double range = std::max(max_m - min_m, 1e-6);
  for (int i = 0; i < static_cast<int>(depth.total()); ++i) {
    const float z = depth(i);
    if (!IsValidDepth(z)) continue;
    const double t = std::clamp((max_m - static_cast<double>(z)) / range, 0.0, 1.0);  // near = 1
    scaled(i) = static_cast<uchar>(1 + 254 * t);
  }
  cv::Mat3b out;
  cv::applyColorMap(scaled, out, cv::COLORMAP_TURBO);
  out.setTo(cv::Vec3b(0, 0, 0), scaled == 0);
  return out;
}

io::PointCloud MakePointCloud(const cv::Mat1f& depth, const cv::Mat& image, const cv::Mat1i& labels,
                              const StereoCalibration& calib, int stride) {
  io::PointCloud cloud;
  const bool grey = image.channels() == 1;
  for (int y = 0; y < depth.rows; y += stride) {
    for (int x = 0; x < depth.cols; x += stride) {
      const float z = depth(y, x);
      if (!IsValidDepth(z)) continue;
      cloud.points.push_back(calib.BackProject(x, y, z).cast<float>());
      if (grey) {
        const uchar g = image.at<uchar>(y, x);
        cloud.colors.push_back({g, g, g});
      } else {
        const cv::Vec3b c = image.at<cv::Vec3b>(y, x);
        cloud.colors.push_back({c[2], c[1], c[0]});
      }
      cloud.plane_ids.push_back(labels.empty() ? -1 : labels(y, x));
    }
  }
  return cloud;
}

}  // namespace stereoplanes::viz
