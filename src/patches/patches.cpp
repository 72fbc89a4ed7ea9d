#include "stereoplanes/patches/patches.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/Dense>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/simd.h"

namespace stereoplanes::patches {

void PatchesOptions::Check() const {
  CheckOption(planes_from == PlaneSource::kImage || planes_from == PlaneSource::kRange,
              "PatchesOptions.planes_from", static_cast<int>(planes_from),
              "must be kImage or kRange");
  segment.Check();
  range.Check();
  scene.Check();
  CheckOption(min_points >= 3, "PatchesOptions.min_points", min_points, "must be >= 3");
  CheckOption(std::isfinite(inlier_abs_m) && inlier_abs_m > 0, "PatchesOptions.inlier_abs_m",
              inlier_abs_m, "must be > 0");
  CheckOption(std::isfinite(inlier_rel) && inlier_rel >= 0, "PatchesOptions.inlier_rel", inlier_rel,
              "must be >= 0");
  CheckOption(ransac_iterations >= 1, "PatchesOptions.ransac_iterations", ransac_iterations,
              "must be >= 1");
  CheckOption(min_inlier_fraction > 0 && min_inlier_fraction <= 1,
              "PatchesOptions.min_inlier_fraction", min_inlier_fraction, "must be in (0, 1]");
  CheckOption(vertical_tolerance_deg >= 0 && vertical_tolerance_deg <= 45,
              "PatchesOptions.vertical_tolerance_deg", vertical_tolerance_deg,
              "must be in [0, 45]");
  CheckOption(vertical_model_share > 0 && vertical_model_share <= 1,
              "PatchesOptions.vertical_model_share", vertical_model_share, "must be in (0, 1]");
  CheckOption(outlier_factor >= 1, "PatchesOptions.outlier_factor", outlier_factor, "must be >= 1");
  CheckOption(hough_angle_step_deg > 0 && hough_angle_step_deg <= 10,
              "PatchesOptions.hough_angle_step_deg", hough_angle_step_deg, "must be in (0, 10]");
  CheckOption(hough_distance_step_m > 0, "PatchesOptions.hough_distance_step_m",
              hough_distance_step_m, "must be > 0");
  CheckOption(min_line_coverage >= 0 && min_line_coverage <= 1, "PatchesOptions.min_line_coverage",
              min_line_coverage, "must be in [0, 1]");
  CheckOption(merge_angle_deg > 0, "PatchesOptions.merge_angle_deg", merge_angle_deg,
              "must be > 0");
  CheckOption(merge_offset_rel > 0, "PatchesOptions.merge_offset_rel", merge_offset_rel,
              "must be > 0");
  CheckOption(max_incidence_deg > 0 && max_incidence_deg < 90, "PatchesOptions.max_incidence_deg",
              max_incidence_deg, "must be in (0, 90)");
  CheckOption(std::isfinite(max_fill_depth_ratio) && max_fill_depth_ratio >= 1,
              "PatchesOptions.max_fill_depth_ratio", max_fill_depth_ratio, "must be >= 1");
  CheckOption(min_plane_px >= 1, "PatchesOptions.min_plane_px", min_plane_px, "must be >= 1");
  CheckOption(min_ground_fraction > 0 && min_ground_fraction <= 1,
              "PatchesOptions.min_ground_fraction", min_ground_fraction, "must be in (0, 1]");
  CheckOption(ground_search_deg >= 0 && ground_search_deg < 90, "PatchesOptions.ground_search_deg",
              ground_search_deg, "must be in [0, 90)");
}

namespace {

constexpr double kPi = std::numbers::pi;

bool ValidDepth(float z) { return std::isfinite(z) && z > 0; }

double Threshold(const PatchesOptions& o, const Eigen::Vector3d& p) {
  return std::max(o.inlier_abs_m, o.inlier_rel * p.z());
}

struct PlaneFitResult {
  Plane plane;
  int inliers = 0;
  double rms_m = 0;
};

// Total least squares on the inliers of `plane`, twice (the second on the refitted inliers).
std::optional<PlaneFitResult> Refine(const std::vector<Eigen::Vector3d>& pts, Plane plane,
                                     const PatchesOptions& o) {
  PlaneFitResult r;
  r.plane = plane;
  for (int pass = 0; pass < 2; ++pass) {
    PlaneMoments m;
    for (const auto& p : pts) {
      if (std::abs(r.plane.SignedDistance(p)) <= Threshold(o, p)) m.Add(p);
    }
    const auto fit = m.FitPlane();
    if (!fit) return std::nullopt;
    r.plane = fit->plane;
    r.rms_m = fit->rms_m;
  }
  r.inliers = 0;
  for (const auto& p : pts) r.inliers += std::abs(r.plane.SignedDistance(p)) <= Threshold(o, p);
  return r;
}

// Points as coordinate arrays with their inlier thresholds, for the vectorised count below.
struct ScoredPoints {
  std::vector<double> x, y, z, threshold;
};

// How many of the points lie within their threshold of the plane n . p + offset = 0, the
// distance computed as Plane::SignedDistance does (((nx x + ny y) + nz z) + offset, Eigen's
// order for a 3-vector): the same count as point by point.
SP_SIMD_CLONES int CountInliers(const ScoredPoints& s, const Eigen::Vector3d& normal,
                                double offset) {
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict z = s.z.data();
  const double* __restrict t = s.threshold.data();
  const double a = normal.x(), b = normal.y(), c = normal.z();
  const int n = static_cast<int>(s.x.size());
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const double d = ((a * x[i] + b * y[i]) + c * z[i]) + offset;
    count += std::abs(d) <= t[i];
  }
  return count;
}

// Seeded RANSAC over 3-point samples; `accept` filters candidate planes (e.g. ground-like).
template <typename Accept>
std::optional<PlaneFitResult> Ransac(const std::vector<Eigen::Vector3d>& pts,
                                     const PatchesOptions& o, std::uint64_t seed, Accept accept) {
  if (pts.size() < 3) return std::nullopt;
  std::mt19937_64 rng(seed);
  const auto n = static_cast<std::uint64_t>(pts.size());
  // Hypotheses are scored on at most kScored evenly spread points; the refinement uses all.
  constexpr std::size_t kScored = 400;
  const std::size_t scored = std::min(kScored, pts.size());
  thread_local ScoredPoints score_on;
  score_on.x.resize(scored);
  score_on.y.resize(scored);
  score_on.z.resize(scored);
  score_on.threshold.resize(scored);
  for (std::size_t k = 0; k < scored; ++k) {
    const Eigen::Vector3d& p = pts.size() > kScored ? pts[k * pts.size() / kScored] : pts[k];
    score_on.x[k] = p.x();
    score_on.y[k] = p.y();
    score_on.z[k] = p.z();
    score_on.threshold[k] = Threshold(o, p);
  }
  std::optional<Plane> best;
  int best_count = -1;
  for (int it = 0; it < o.ransac_iterations; ++it) {
    const std::uint64_t i = rng() % n, j = rng() % n, k = rng() % n;
    if (i == j || j == k || i == k) continue;
    const auto plane = Plane::FromPoints(pts[i], pts[j], pts[k]);
    if (!plane || !accept(*plane)) continue;
    const int count = CountInliers(score_on, plane->normal, plane->offset_m);
    if (count > best_count) {
      best_count = count;
      best = plane;
    }
  }
  if (!best) return std::nullopt;
  return Refine(pts, *best, o);
}

// The paper's Fig. 5 check of a vertical plane: the share of cells along the patch that hold an
// inlier, the cells taken along the image columns the inliers span (perspective makes metric
// cells along a receding wall empty far away): 4 px, or three mean point spacings when the points
// are sparser, so that sparse but evenly spread support passes and support only at the patch's
// ends does not.
double LineCoverage(const std::vector<Eigen::Vector3d>& pts, const Plane& plane,
                    const StereoCalibration& calib, const PatchesOptions& o) {
  double umin = 1e9, umax = -1e9;
  std::vector<double> us;
  for (const auto& p : pts) {
    if (std::abs(plane.SignedDistance(p)) > Threshold(o, p)) continue;
    const double u = calib.Project(p).x();
    us.push_back(u);
    umin = std::min(umin, u);
    umax = std::max(umax, u);
  }
  if (us.size() < 3) return 0;
  const double cell = std::max(4.0, 3 * (umax - umin) / static_cast<double>(us.size()));
  const int cells = std::max(1, static_cast<int>(std::ceil((umax - umin) / cell)));
  std::vector<char> hit(cells, 0);
  for (double u : us) hit[std::min(cells - 1, static_cast<int>((u - umin) / cell))] = 1;
  return static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / cells;
}

// The paper's vertical-plane model: points projected onto the ground, the 2D line with the most
// Hough votes, least squares on its inliers, and the Fig. 5 coverage check.
std::optional<PlaneFitResult> VerticalPlane(const std::vector<Eigen::Vector3d>& pts,
                                            const Plane& ground, const StereoCalibration& calib,
                                            const PatchesOptions& o) {
  const Eigen::Vector3d up = ground.normal;
  Eigen::Vector3d e1 = up.unitOrthogonal();
  const Eigen::Vector3d e2 = up.cross(e1);
  std::vector<Eigen::Vector2d> q(pts.size());
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    q[i] = {e1.dot(pts[i]), e2.dot(pts[i])};
    lo = lo.cwiseMin(q[i]);
    hi = hi.cwiseMax(q[i]);
  }
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm() + o.hough_distance_step_m;
  const int n_theta = static_cast<int>(std::ceil(180.0 / o.hough_angle_step_deg));
  const int n_rho = 2 * static_cast<int>(std::ceil(radius / o.hough_distance_step_m)) + 1;
  // The angles' cosines and sines, computed once per step size.
  thread_local double trig_step = -1;
  thread_local std::vector<double> cs, sn;
  if (trig_step != o.hough_angle_step_deg) {
    cs.resize(n_theta);
    sn.resize(n_theta);
    for (int t = 0; t < n_theta; ++t) {
      const double a = t * o.hough_angle_step_deg * kPi / 180.0;
      cs[t] = std::cos(a);
      sn[t] = std::sin(a);
    }
    trig_step = o.hough_angle_step_deg;
  }
  // Votes from at most 400 evenly spread points (the least squares below uses all of them), one
  // angle at a time into one row of distances; the first cell of most votes in angle-major
  // order wins (the maximum of the whole accumulator).
  const std::size_t voters = std::min<std::size_t>(q.size(), 400);
  thread_local std::vector<double> vx, vy;
  vx.resize(voters);
  vy.resize(voters);
  for (std::size_t k = 0; k < voters; ++k) {
    const Eigen::Vector2d c = q[k * q.size() / voters] - centre;
    vx[k] = c.x();
    vy[k] = c.y();
  }
  const double inv_step = 1.0 / o.hough_distance_step_m;
  const double half = n_rho / 2 + 0.5;  // rounding by truncation of a positive number
  thread_local std::vector<int> row, cell;
  row.assign(n_rho, 0);
  cell.resize(voters);
  int bt = 0, br = 0, best_votes = -1;
  for (int t = 0; t < n_theta; ++t) {
    for (std::size_t k = 0; k < voters; ++k) {
      const double rho = vx[k] * cs[t] + vy[k] * sn[t];
      cell[k] = static_cast<int>(rho * inv_step + half);
    }
    // The row's first maximum: among the cells voted for (the others hold 0), the lowest index
    // of the largest count; 0 at cell 0 when none is.
    int top = 0, at = 0;
    for (std::size_t k = 0; k < voters; ++k) {
      const int r = cell[k];
      if (r < 0 || r >= n_rho) continue;
      const int v = ++row[r];
      if (v > top || (v == top && r < at)) top = v, at = r;
    }
    if (top > best_votes) best_votes = top, bt = t, br = at;
    for (std::size_t k = 0; k < voters; ++k) {
      if (cell[k] >= 0 && cell[k] < n_rho) row[cell[k]] = 0;
    }
  }
  double rho = (br - n_rho / 2) * o.hough_distance_step_m;
  // The line's normal (in the ground plane) is (cs, sn); as a 3D vertical plane: normal
  // cs e1 + sn e2, through the points where (q - centre) . (cs, sn) = rho.
  Eigen::Vector3d n3 = cs[bt] * e1 + sn[bt] * e2;
  double d3 = -(rho + centre.dot(Eigen::Vector2d(cs[bt], sn[bt])));
  // Least squares in 2D on the line's inliers (keeps the plane vertical).
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    int m = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (std::abs(n3.dot(pts[i]) + d3) > Threshold(o, pts[i])) continue;
      mean += q[i];
      ++m;
    }
    if (m < 3) return std::nullopt;
    mean /= m;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (std::abs(n3.dot(pts[i]) + d3) > Threshold(o, pts[i])) continue;
      cov += (q[i] - mean) * (q[i] - mean).transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const Eigen::Vector2d nl = es.eigenvectors().col(0);  // smallest: the line's normal
    n3 = nl.x() * e1 + nl.y() * e2;
    d3 = -nl.dot(mean);
  }
  const auto plane = Plane::FromNormalOffset(n3, d3);
  if (!plane) return std::nullopt;
  if (LineCoverage(pts, *plane, calib, o) < o.min_line_coverage) return std::nullopt;
  PlaneFitResult r;
  r.plane = *plane;
  double r2 = 0;
  for (const auto& p : pts) {
    const double dist = plane->SignedDistance(p);
    if (std::abs(dist) > Threshold(o, p)) continue;
    r2 += dist * dist;
    ++r.inliers;
  }
  r.rms_m = r.inliers ? std::sqrt(r2 / r.inliers) : 0;
  return r;
}

std::optional<Plane> EstimateGround(const cv::Mat1f& depth, const StereoCalibration& calib,
                                    const PatchesOptions& o) {
  std::vector<Eigen::Vector3d> pts;
  const int step = std::max(1, static_cast<int>(std::sqrt(depth.total() / 20000.0)));
  for (int y = 0; y < depth.rows; y += step) {
    for (int x = 0; x < depth.cols; x += step) {
      const float z = depth(y, x);
      if (ValidDepth(z)) pts.push_back(calib.BackProject(x, y, z));
    }
  }
  const double cos_max = std::cos(o.ground_search_deg * kPi / 180.0);
  const Eigen::Vector3d up(0, -1, 0);
  PatchesOptions ro = o;
  ro.ransac_iterations = std::max(o.ransac_iterations, 500);
  const auto fit = Ransac(pts, ro, o.seed ^ 0x6A09E667F3BCC909ull, [&](const Plane& p) {
    // Its normal (towards the camera) near up, so the camera is above it.
    return p.normal.dot(up) >= cos_max;
  });
  // The ground must be a real surface: a share of all points, not the best plane of noise.
  if (!fit || fit->plane.normal.dot(up) < cos_max ||
      fit->inliers < o.min_ground_fraction * static_cast<double>(pts.size())) {
    return std::nullopt;
  }
  return fit->plane;
}

// Scene planes (already in res.scene.planes, with their regions) to pixels, and the filled depth:
// every pixel of region r takes scene plane plane_of_region[r] (-1 = none); a pixel without range
// gets the plane's depth (a hole), one farther than outlier_factor inlier distances from it too
// (an outlier). Then the scene is described.
void LabelFillDescribe(const PatchesInput& in, const PatchesOptions& o,
                       const std::vector<int>& plane_of_region, PatchesResult& res) {
  const StereoCalibration& calib = in.calibration;
  const int w = in.depth_m.cols, h = in.depth_m.rows;
  PlanarScene& scene = res.scene;
  scene.calibration = calib;
  scene.calibration.width = w;
  scene.calibration.height = h;
  if (res.ground_in_cam) scene.up_in_cam = res.ground_in_cam->normal;
  scene.ground_in_cam = res.ground_in_cam;
  scene.ground_estimated = res.ground_estimated;
  scene.measured_from = MeasuredFrom::kRange;
  scene.plane_labels = cv::Mat1i(h, w, -1);
  res.filled_depth_m = in.depth_m.clone();
  res.filled_mask = cv::Mat1b(h, w, uchar{0});
  std::vector<double> ray_x(w);
  for (int x = 0; x < w; ++x) ray_x[x] = (x - calib.cx) / calib.fx;
  // The farthest measured point on each plane: beyond max_fill_depth_ratio times it the plane
  // is extrapolated along rays that graze it (depths of hundreds of metres, footprints of
  // thousands of square metres), and its pixels are left alone.
  std::vector<double> far(scene.planes.size(), 0.0);
  for (int y = 0; y < h; ++y) {
    const int* lrow = res.segmentation.labels.ptr<int>(y);
    const float* zrow = in.depth_m.ptr<float>(y);
    const double ray_y = (y - calib.cy) / calib.fy;
    for (int x = 0; x < w; ++x) {
      const int r = lrow[x];
      const double z = zrow[x];
      if (r < 0 || plane_of_region[r] < 0 || !ValidDepth(zrow[x]) || z <= far[plane_of_region[r]]) {
        continue;
      }
      const Eigen::Vector3d p(ray_x[x] * z, ray_y * z, z);
      const Plane& plane = scene.planes[plane_of_region[r]].plane_in_cam;
      if (std::abs(plane.SignedDistance(p)) <= Threshold(o, p)) far[plane_of_region[r]] = z;
    }
  }
  // A plane without a measured point within the inlier distance (range planes use the sensor's
  // band, wider far away) is not limited.
  for (double& f : far) f = f > 0 ? f : std::numeric_limits<double>::infinity();
  for (int y = 0; y < h; ++y) {
    const int* lrow = res.segmentation.labels.ptr<int>(y);
    const float* zrow = in.depth_m.ptr<float>(y);
    const double ray_y = (y - calib.cy) / calib.fy;
    for (int x = 0; x < w; ++x) {
      const int r = lrow[x];
      if (r < 0 || plane_of_region[r] < 0) continue;
      const int id = plane_of_region[r];
      const Plane& plane = scene.planes[id].plane_in_cam;
      // Where the pixel's ray (rx, ry, 1) meets the plane (Plane::DepthAtPixel).
      const double denom =
          plane.normal.x() * ray_x[x] + plane.normal.y() * ray_y + plane.normal.z();
      if (std::abs(denom) < 1e-12) continue;
      const double z = -plane.offset_m / denom;
      if (!(z > 0) || z > o.max_fill_depth_ratio * far[id]) continue;
      scene.plane_labels(y, x) = id;
      const float measured = zrow[x];
      if (!ValidDepth(measured)) {
        res.filled_depth_m(y, x) = static_cast<float>(z);
        res.filled_mask(y, x) = 1;
      } else {
        const double zm = measured;
        const Eigen::Vector3d p(ray_x[x] * zm, ray_y * zm, zm);
        if (std::abs(plane.SignedDistance(p)) > o.outlier_factor * Threshold(o, p)) {
          res.filled_depth_m(y, x) = static_cast<float>(z);
          res.filled_mask(y, x) = 2;
        }
      }
    }
  }
  DescribeScene(o.scene, scene);
}

// PlaneSource::kRange: the regions are the range planes' pixels.
PatchesResult PatchesFromRange(const PatchesInput& in, const PatchesOptions& o) {
  PatchesResult res;
  Stopwatch clock(res.timings);
  const RangePlanesResult rp = ExtractRangePlanes(in.depth_m, in.calibration, o.range);
  clock.Lap("range planes");
  for (const StageTime& t : rp.timings) res.timings.push_back(t);
  res.segmentation = BuildSegmentation(rp.labels, in.image);
  const int n = static_cast<int>(rp.planes.size());
  res.regions.assign(n, {});
  for (int r = 0; r < n; ++r) {
    RegionFit& f = res.regions[r];
    f.planar = true;
    f.plane = rp.planes[r].plane;
    f.points = rp.planes[r].ranged_px;
    f.inliers = rp.planes[r].inliers;
    f.rms_m = rp.planes[r].rms_m;
  }
  res.ground_in_cam = in.ground_in_cam;
  if (!res.ground_in_cam && o.ground_search_deg > 0) {
    // The plane with the most inliers among those near the camera's up that pass below it (the
    // planes are ordered by inliers), when it holds a share of all the range.
    const double cos_max = std::cos(o.ground_search_deg * kPi / 180.0);
    for (const RangePlane& p : rp.planes) {
      if (p.plane.normal.dot(Eigen::Vector3d(0, -1, 0)) < cos_max) continue;
      if (p.inliers >= o.min_ground_fraction * static_cast<double>(rp.ranged_px)) {
        res.ground_in_cam = p.plane;
        res.ground_estimated = true;
      }
      break;
    }
  }
  std::vector<int> plane_of_region(n, -1);
  for (int r = 0; r < n; ++r) {
    if (rp.planes[r].area_px < o.min_plane_px) continue;
    ScenePlane sp;
    sp.id = static_cast<int>(res.scene.planes.size());
    sp.plane_in_cam = rp.planes[r].plane;
    if (const auto dp = ToDisparityPlane(sp.plane_in_cam, in.calibration)) sp.disparity = *dp;
    sp.regions.push_back(r);
    const int ranged = rp.planes[r].ranged_px;
    sp.confidence = ranged ? static_cast<double>(rp.planes[r].inliers) / ranged : 0;
    sp.fit_points = ranged;
    sp.fit_inliers = rp.planes[r].inliers;
    sp.fit_rms_m = rp.planes[r].rms_m;
    sp.fit_normal_sigma_deg = rp.planes[r].normal_sigma_deg;
    plane_of_region[r] = sp.id;
    res.scene.planes.push_back(sp);
  }
  clock.Lap("regions");
  LabelFillDescribe(in, o, plane_of_region, res);
  clock.Lap("scene");
  return res;
}

}  // namespace

PatchesResult EstimatePatches(const PatchesInput& in, const PatchesOptions& o) {
  o.Check();
  if (in.depth_m.empty()) ThrowBadInput("patches: the range map is empty");
  if (in.image.empty() && o.planes_from == PlaneSource::kImage) {
    ThrowBadInput(
        "patches: the image is empty (needed to segment it; or take planes from the "
        "range alone)");
  }
  if (!in.image.empty() && in.depth_m.size() != in.image.size()) {
    ThrowBadInput("patches: the range map is " + std::to_string(in.depth_m.cols) + "x" +
                  std::to_string(in.depth_m.rows) + ", the image " + std::to_string(in.image.cols) +
                  "x" + std::to_string(in.image.rows));
  }
  in.calibration.Check("patches calibration");
  if (o.planes_from == PlaneSource::kRange) return PatchesFromRange(in, o);
  PatchesResult res;
  Stopwatch clock(res.timings);
  res.segmentation = segment::SegmentImage(in.image, o.segment);
  clock.Lap("segment");
  const Segmentation& seg = res.segmentation;
  const StereoCalibration& calib = in.calibration;
  const int w = in.image.cols, h = in.image.rows;

  res.ground_in_cam = in.ground_in_cam;
  if (!res.ground_in_cam && o.ground_search_deg > 0) {
    res.ground_in_cam = EstimateGround(in.depth_m, calib, o);
    res.ground_estimated = res.ground_in_cam.has_value();
  }
  clock.Lap("ground");

  // Each region's points.
  const int n = static_cast<int>(seg.regions.size());
  std::vector<std::vector<Eigen::Vector3d>> pts(n);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float z = in.depth_m(y, x);
      const int l = seg.labels(y, x);
      if (l >= 0 && ValidDepth(z)) pts[l].push_back(calib.BackProject(x, y, z));
    }
  }
  res.regions.assign(n, {});
  const double sin_vertical = std::sin(o.vertical_tolerance_deg * kPi / 180.0);
  const double cos_incidence = std::cos(o.max_incidence_deg * kPi / 180.0);
  for (int r = 0; r < n; ++r) {
    RegionFit& f = res.regions[r];
    f.points = static_cast<int>(pts[r].size());
    if (f.points < o.min_points) continue;
    auto fit = Ransac(pts[r], o, o.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(r),
                      [](const Plane&) { return true; });
    if (fit && res.ground_in_cam && o.vertical_tolerance_deg > 0 &&
        std::abs(fit->plane.normal.dot(res.ground_in_cam->normal)) <= sin_vertical) {
      const auto vertical = VerticalPlane(pts[r], *res.ground_in_cam, calib, o);
      if (vertical && vertical->inliers >= o.vertical_model_share * fit->inliers) {
        fit = vertical;
        f.vertical_model = true;
      }
    }
    if (!fit) continue;
    // A plane seen edge-on (a thin region's points lie on a plane through the camera centre
    // whatever their depths) is no surface.
    Eigen::Vector3d mean_ray = Eigen::Vector3d::Zero();
    for (const auto& p : pts[r]) mean_ray += p.normalized();
    if (std::abs(fit->plane.normal.dot(mean_ray.normalized())) < cos_incidence) continue;
    // A vertical patch supported only at its ends is spurious (Fig. 5), whichever model found it.
    if (res.ground_in_cam &&
        std::abs(fit->plane.normal.dot(res.ground_in_cam->normal)) <= sin_vertical &&
        LineCoverage(pts[r], fit->plane, calib, o) < o.min_line_coverage) {
      continue;
    }
    f.plane = fit->plane;
    f.inliers = fit->inliers;
    f.rms_m = fit->rms_m;
    f.planar = f.inliers >= o.min_inlier_fraction * f.points;
  }
  clock.Lap("fit");

  // Merge adjacent planar regions with the same plane (union-find), refit the groups.
  std::vector<int> parent(n);
  for (int r = 0; r < n; ++r) parent[r] = r;
  auto find = [&](int k) {
    while (parent[k] != k) k = parent[k] = parent[parent[k]];
    return k;
  };
  for (const RegionAdjacency& a : seg.adjacency) {
    const RegionFit &fa = res.regions[a.a], &fb = res.regions[a.b];
    if (!fa.planar || !fb.planar) continue;
    const double tol = o.merge_offset_rel * std::max(fa.plane.offset_m, fb.plane.offset_m);
    if (fa.plane.AngleToDeg(fb.plane) < o.merge_angle_deg &&
        std::abs(fa.plane.offset_m - fb.plane.offset_m) < tol) {
      const int ra = find(a.a), rb = find(a.b);
      if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
    }
  }
  std::vector<Plane> group_plane(n);
  std::vector<long> group_px(n, 0);
  struct FitStats {
    int points = 0, inliers = 0;
    double rms_m = 0, normal_sigma_deg = 0;
  };
  std::vector<FitStats> group_fit(n);
  {
    std::vector<std::vector<int>> members(n);
    for (int r = 0; r < n; ++r) {
      if (res.regions[r].planar) members[find(r)].push_back(r);
    }
    for (int g = 0; g < n; ++g) {
      if (members[g].empty()) continue;
      std::vector<Eigen::Vector3d> all;
      int points = 0;
      for (int r : members[g]) {
        all.insert(all.end(), pts[r].begin(), pts[r].end());
        points += res.regions[r].points;
        group_px[g] += seg.regions[r].area_px;
      }
      group_plane[g] = res.regions[members[g][0]].plane;
      if (members[g].size() > 1) {
        if (const auto refit = Refine(all, group_plane[g], o)) {
          group_plane[g] = refit->plane;
        }
      }
      int inliers = 0;
      double sq = 0;
      PlaneMoments moments;
      for (const auto& p : all) {
        const double dist = group_plane[g].SignedDistance(p);
        if (std::abs(dist) > Threshold(o, p)) continue;
        ++inliers;
        sq += dist * dist;
        moments.Add(p);
      }
      const auto spread = moments.FitPlane();
      group_fit[g] = {points, inliers, inliers ? std::sqrt(sq / inliers) : 0.0,
                      spread ? spread->normal_sigma_rad * 180.0 / kPi : 90.0};
    }
  }
  clock.Lap("merge");

  // Scene and filled depth.
  std::vector<int> plane_of_group(n, -1);
  for (int g = 0; g < n; ++g) {
    if (group_px[g] < o.min_plane_px) continue;
    ScenePlane sp;
    sp.id = static_cast<int>(res.scene.planes.size());
    sp.plane_in_cam = group_plane[g];
    if (const auto dp = ToDisparityPlane(group_plane[g], calib)) sp.disparity = *dp;
    for (int r = 0; r < n; ++r) {
      if (res.regions[r].planar && find(r) == g) sp.regions.push_back(r);
    }
    // Confidence: the share of the group's range points within the inlier band.
    sp.confidence =
        group_fit[g].points ? static_cast<double>(group_fit[g].inliers) / group_fit[g].points : 0;
    sp.fit_points = group_fit[g].points;
    sp.fit_inliers = group_fit[g].inliers;
    sp.fit_rms_m = group_fit[g].rms_m;
    sp.fit_normal_sigma_deg = group_fit[g].normal_sigma_deg;
    plane_of_group[g] = sp.id;
    res.scene.planes.push_back(sp);
  }
  std::vector<int> plane_of_region(n, -1);
  for (int r = 0; r < n; ++r) {
    if (res.regions[r].planar) plane_of_region[r] = plane_of_group[find(r)];
  }
  LabelFillDescribe(in, o, plane_of_region, res);
  clock.Lap("scene");
  return res;
}

}  // namespace stereoplanes::patches
