#include "stereoplanes/core/scene_geometry.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <map>
#include <numbers>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/stats.h"

namespace stereoplanes {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

struct BoundaryStats {
  int pairs = 0;
  std::vector<double> steps_m;   // |Z_a - Z_b| at the boundary midpoints
  std::vector<double> jumps_px;  // |disp_a - disp_b| at the same points
};

}  // namespace

void SceneGeometryOptions::Check() const {
  CheckOption(class_tolerance_deg > 0 && class_tolerance_deg < 45,
              "SceneGeometryOptions.class_tolerance_deg", class_tolerance_deg,
              "must be in (0, 45)");
  CheckOption(occlusion_min_step_m >= 0, "SceneGeometryOptions.occlusion_min_step_m",
              occlusion_min_step_m, "must be >= 0");
  CheckOption(occlusion_min_disparity_px >= 0, "SceneGeometryOptions.occlusion_min_disparity_px",
              occlusion_min_disparity_px, "must be >= 0");
  CheckOption(parallel_tolerance_deg >= 0 && parallel_tolerance_deg < 45,
              "SceneGeometryOptions.parallel_tolerance_deg", parallel_tolerance_deg,
              "must be in [0, 45)");
  CheckOption(polygon_tolerance_px > 0, "SceneGeometryOptions.polygon_tolerance_px",
              polygon_tolerance_px, "must be > 0");
  CheckOption(min_hole_area_px >= 1, "SceneGeometryOptions.min_hole_area_px", min_hole_area_px,
              "must be >= 1");
  CheckOption(min_shared_boundary_px >= 1, "SceneGeometryOptions.min_shared_boundary_px",
              min_shared_boundary_px, "must be >= 1");
}

PlaneClass ClassifyPlane(const Plane& plane, const Eigen::Vector3d& up, double tol_deg) {
  const double c = std::clamp(plane.normal.dot(up.normalized()), -1.0, 1.0);
  const double angle_to_up = std::acos(c) * kDeg;
  if (angle_to_up <= tol_deg) return PlaneClass::kFloor;
  if (angle_to_up >= 180.0 - tol_deg) return PlaneClass::kCeiling;
  if (std::abs(angle_to_up - 90.0) <= tol_deg) return PlaneClass::kWall;
  return PlaneClass::kSlanted;
}

std::optional<Line3> IntersectPlanes(const Plane& a, const Plane& b) {
  const Eigen::Vector3d dir = a.normal.cross(b.normal);
  const double len = dir.norm();
  if (len < 1e-9) return std::nullopt;
  // The point on both planes closest to the origin: p = x n_a + y n_b with n_a.p = -d_a and
  // n_b.p = -d_b.
  const double c = a.normal.dot(b.normal);
  const double det = 1.0 - c * c;
  const double x = (-a.offset_m + c * b.offset_m) / det;
  const double y = (-b.offset_m + c * a.offset_m) / det;
  Line3 line;
  line.point = x * a.normal + y * b.normal;
  line.direction = dir / len;
  return line;
}

void DescribeScene(const SceneGeometryOptions& options, PlanarScene& scene) {
  options.Check();
  const StereoCalibration& calib = scene.calibration;
  const cv::Mat1i& labels = scene.plane_labels;
  // Plane index by id, for a per-pixel lookup (ids are small non-negative integers).
  int max_id = -1;
  for (const ScenePlane& p : scene.planes) max_id = std::max(max_id, p.id);
  std::vector<int> index_of(static_cast<std::size_t>(max_id + 1), -1);
  for (std::size_t i = 0; i < scene.planes.size(); ++i) {
    if (scene.planes[i].id >= 0) index_of[scene.planes[i].id] = static_cast<int>(i);
  }
  auto index_at = [&](int label) { return label >= 0 && label <= max_id ? index_of[label] : -1; };

  const std::size_t n = scene.planes.size();
  std::vector<Eigen::Vector3d> sum_point(n, Eigen::Vector3d::Zero());
  std::vector<double> sum_area(n, 0.0);
  std::vector<int> count(n, 0);
  struct Box {
    int x0 = INT_MAX, y0 = INT_MAX, x1 = -1, y1 = -1;
  };
  std::vector<Box> box(n);  // bounding box of each plane's pixels
  std::map<std::pair<int, int>, BoundaryStats> boundaries;

  auto depth_of = [&](int idx, double x, double y) -> std::optional<double> {
    return scene.planes[idx].plane_in_cam.DepthAtPixel(calib, x, y);
  };
  // Adjacent pixels of planes i != j (i's at x, y; j's at x + dx, y + dy): the boundary's
  // depth step and disparity jump at their midpoint.
  auto boundary = [&](int i, int j, int x, int y, int dx, int dy) {
    const int a = std::min(i, j), b = std::max(i, j);
    BoundaryStats& s = boundaries[{a, b}];
    ++s.pairs;
    const double mx = x + 0.5 * dx, my = y + 0.5 * dy;
    const auto za = depth_of(a, mx, my), zb = depth_of(b, mx, my);
    if (za && zb) {
      s.steps_m.push_back(std::abs(*za - *zb));
      s.jumps_px.push_back(std::abs(calib.DisparityFromDepth(*za) - calib.DisparityFromDepth(*zb)));
    }
  };
  std::vector<double> ray_x(labels.cols);
  for (int x = 0; x < labels.cols; ++x) ray_x[x] = (x - calib.cx) / calib.fx;
  const double fxfy = calib.fx * calib.fy;
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels.ptr<int>(y);
    const int* below = y + 1 < labels.rows ? labels.ptr<int>(y + 1) : nullptr;
    const double ray_y = (y - calib.cy) / calib.fy;
    // Runs of one label: its plane, box and count once a run; the sums in local accumulators.
    for (int x = 0; x < labels.cols;) {
      const int label = row[x];
      int end = x + 1;
      while (end < labels.cols && row[end] == label) ++end;
      const int i = index_at(label);
      if (i < 0) {
        x = end;
        continue;
      }
      const Plane& plane = scene.planes[i].plane_in_cam;
      // The depth where the pixel's ray r = (rx, ry, 1) meets the plane (Plane::DepthAtPixel),
      // and the pixel's footprint on the plane: solid angle 1 / (fx fy |r|^3) times the squared
      // range Z^2 |r|^2, over the cosine |n . r| / |r| of the angle between ray and normal.
      const double across = plane.normal.y() * ray_y + plane.normal.z();
      const double ry2 = ray_y * ray_y + 1;
      double sum_xz = 0, sum_z = 0, area = 0;
      for (int u = x; u < end; ++u) {
        const double rx = ray_x[u];
        const double denom = plane.normal.x() * rx + across;
        if (!(std::abs(denom) >= 1e-12)) continue;
        const double z = -plane.offset_m / denom;
        if (!(z > 0)) continue;
        sum_xz += rx * z;
        sum_z += z;
        if (denom * denom > 1e-12 * (rx * rx + ry2)) area += z * z / (fxfy * std::abs(denom));
      }
      sum_point[i] += Eigen::Vector3d(sum_xz, ray_y * sum_z, sum_z);
      sum_area[i] += area;
      count[i] += end - x;
      Box& bx = box[i];
      bx.x0 = std::min(bx.x0, x), bx.x1 = std::max(bx.x1, end - 1);
      bx.y0 = std::min(bx.y0, y), bx.y1 = std::max(bx.y1, y);
      if (end < labels.cols) {
        const int j = index_at(row[end]);
        if (j >= 0 && j != i) boundary(i, j, end - 1, y, 1, 0);
      }
      if (below) {
        for (int u = x; u < end; ++u) {
          if (below[u] == label) continue;
          const int j = index_at(below[u]);
          if (j >= 0 && j != i) boundary(i, j, u, y, 0, 1);
        }
      }
      x = end;
    }
  }

  for (std::size_t i = 0; i < n; ++i) {
    ScenePlane& p = scene.planes[i];
    if (const auto dp = ToDisparityPlane(p.plane_in_cam, calib)) p.disparity = *dp;
    p.plane_class = ClassifyPlane(p.plane_in_cam, scene.up_in_cam, options.class_tolerance_deg);
    p.area_px = count[i];
    p.area_m2 = sum_area[i];
    p.boundary_px.clear();
    p.boundary_in_cam.clear();
    p.holes_px.clear();
    p.holes_in_cam.clear();
    if (count[i] == 0) continue;
    p.centroid_in_cam = sum_point[i] / count[i];
    p.distance_m = p.centroid_in_cam.norm();
    // Outer boundary of the largest connected piece and the holes in it, simplified.
    // Within the plane's box, framed by one pixel so that contours touching it stay closed.
    const cv::Rect b(box[i].x0, box[i].y0, box[i].x1 - box[i].x0 + 1, box[i].y1 - box[i].y0 + 1);
    cv::Mat1b mask(b.height + 2, b.width + 2, uchar{0});
    mask(cv::Rect(1, 1, b.width, b.height)) = (labels(b) == p.id);
    std::vector<std::vector<cv::Point>> contours;
    std::vector<cv::Vec4i> hierarchy;
    cv::findContours(mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE,
                     cv::Point(b.x - 1, b.y - 1));
    int largest = -1;
    double largest_area = -1;
    for (int c = 0; c < static_cast<int>(contours.size()); ++c) {
      if (hierarchy[c][3] >= 0) continue;  // a hole
      const double a = cv::contourArea(contours[c]);
      if (a > largest_area) {
        largest = c;
        largest_area = a;
      }
    }
    if (largest < 0) continue;
    // The polygon in the image and, where its pixels' rays meet the plane, on the plane.
    auto polygon = [&](const std::vector<cv::Point>& contour, std::vector<Eigen::Vector2d>& px,
                       std::vector<Eigen::Vector3d>& cam) {
      std::vector<cv::Point> poly;
      cv::approxPolyDP(contour, poly, options.polygon_tolerance_px, true);
      for (const cv::Point& q : poly) {
        px.emplace_back(q.x, q.y);
        if (const auto z = p.plane_in_cam.DepthAtPixel(calib, q.x, q.y)) {
          cam.push_back(calib.BackProject(q.x, q.y, *z));
        }
      }
    };
    polygon(contours[largest], p.boundary_px, p.boundary_in_cam);
    // The holes of that piece: its children in the two-level hierarchy, largest first (ties in
    // findContours' order).
    std::vector<std::pair<double, int>> holes;
    for (int c = hierarchy[largest][2]; c >= 0; c = hierarchy[c][0]) {
      const double a = cv::contourArea(contours[c]);
      if (a >= options.min_hole_area_px) holes.emplace_back(-a, c);
    }
    std::stable_sort(holes.begin(), holes.end(),
                     [](const auto& u, const auto& v) { return u.first < v.first; });
    for (const auto& [neg_area, c] : holes) {
      p.holes_px.emplace_back();
      p.holes_in_cam.emplace_back();
      polygon(contours[c], p.holes_px.back(), p.holes_in_cam.back());
    }
  }

  scene.relations.clear();
  for (auto& [key, s] : boundaries) {
    if (s.pairs < options.min_shared_boundary_px) continue;
    const ScenePlane& a = scene.planes[key.first];
    const ScenePlane& b = scene.planes[key.second];
    PlaneRelation r;
    r.plane_a = std::min(a.id, b.id);
    r.plane_b = std::max(a.id, b.id);
    r.shared_boundary_px = s.pairs;
    // Dihedral angle of the surfaces: 180 - angle between normals that both face the camera.
    r.dihedral_deg = 180.0 - a.plane_in_cam.AngleToDeg(b.plane_in_cam);
    if (const auto line = IntersectPlanes(a.plane_in_cam, b.plane_in_cam)) {
      r.line_point_in_cam = line->point;
      r.line_direction_in_cam = line->direction;
    }
    r.step_m = UpperMedian(s.steps_m);
    const double jump_px = UpperMedian(s.jumps_px);
    const bool parallel =
        std::min(r.dihedral_deg, 180.0 - r.dihedral_deg) <= options.parallel_tolerance_deg;
    if (s.steps_m.empty() || parallel ||
        (jump_px > options.occlusion_min_disparity_px && r.step_m > options.occlusion_min_step_m)) {
      r.transition = TransitionType::kOcclusion;
    } else {
      // Concave (inside corner) when each patch lies on the camera's side of the other plane.
      const double sa = b.plane_in_cam.SignedDistance(a.centroid_in_cam);
      const double sb = a.plane_in_cam.SignedDistance(b.centroid_in_cam);
      r.transition = (sa + sb) >= 0 ? TransitionType::kConcave : TransitionType::kConvex;
    }
    scene.relations.push_back(r);
  }
  std::sort(scene.relations.begin(), scene.relations.end(), [](const auto& u, const auto& v) {
    return std::pair(u.plane_a, u.plane_b) < std::pair(v.plane_a, v.plane_b);
  });
}

}  // namespace stereoplanes
