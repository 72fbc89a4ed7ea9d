#include "stereoplanes/fit/split.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>

#include <Eigen/Dense>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::fit {

void SplitOptions::Check() const {
  CheckOption(std::isfinite(min_gap_px) && min_gap_px > 0, "SplitOptions.min_gap_px", min_gap_px,
              "must be > 0");
  CheckOption(min_points >= 3, "SplitOptions.min_points", min_points, "must be >= 3");
  CheckOption(min_point_share >= 0 && min_point_share <= 1, "SplitOptions.min_point_share",
              min_point_share, "must be in [0, 1]");
  CheckOption(max_front_share >= 0 && max_front_share <= 1, "SplitOptions.max_front_share",
              max_front_share, "must be in [0, 1]");
  CheckOption(std::isfinite(front_gap_px) && front_gap_px > 0, "SplitOptions.front_gap_px",
              front_gap_px, "must be > 0");
  CheckOption(front_margin_px >= 0, "SplitOptions.front_margin_px", front_margin_px,
              "must be >= 0");
  CheckOption(std::isfinite(min_separation_px) && min_separation_px > 0,
              "SplitOptions.min_separation_px", min_separation_px, "must be > 0");
  CheckOption(max_attempts >= 1, "SplitOptions.max_attempts", max_attempts, "must be >= 1");
  CheckOption(min_decided_share >= 0 && min_decided_share <= 1, "SplitOptions.min_decided_share",
              min_decided_share, "must be in [0, 1]");
  CheckOption(level_split_max_tilt_deg >= 0 && level_split_max_tilt_deg <= 90,
              "SplitOptions.level_split_max_tilt_deg", level_split_max_tilt_deg,
              "must be in [0, 90]");
  CheckOption(std::isfinite(hull_isolation_px) && hull_isolation_px >= 0,
              "SplitOptions.hull_isolation_px", hull_isolation_px, "must be >= 0");
  CheckOption(level_split_min_points >= 3, "SplitOptions.level_split_min_points",
              level_split_min_points, "must be >= 3");
  CheckOption(level_split_front_margin_px >= 0, "SplitOptions.level_split_front_margin_px",
              level_split_front_margin_px, "must be >= 0");
  CheckOption(level_split_min_seed_share >= 0 && level_split_min_seed_share <= 1,
              "SplitOptions.level_split_min_seed_share", level_split_min_seed_share,
              "must be in [0, 1]");
  CheckOption(std::isfinite(min_cut_step_px) && min_cut_step_px >= 0,
              "SplitOptions.min_cut_step_px", min_cut_step_px, "must be >= 0");
  CheckOption(std::isfinite(max_crease_step_px) && max_crease_step_px >= 0,
              "SplitOptions.max_crease_step_px", max_crease_step_px, "must be >= 0");
  CheckOption(min_crease_deg >= 0 && min_crease_deg <= 90, "SplitOptions.min_crease_deg",
              min_crease_deg, "must be in [0, 90]");
  CheckOption(min_part_px >= 1, "SplitOptions.min_part_px", min_part_px, "must be >= 1");
  CheckOption(other_pair_samples >= 1, "SplitOptions.other_pair_samples", other_pair_samples,
              "must be >= 1");
  CheckOption(std::isfinite(other_pair_min_triangle_px2) && other_pair_min_triangle_px2 > 0,
              "SplitOptions.other_pair_min_triangle_px2", other_pair_min_triangle_px2,
              "must be > 0");
  CheckOption(other_pair_parallel_deg >= 0 && other_pair_parallel_deg <= 180,
              "SplitOptions.other_pair_parallel_deg", other_pair_parallel_deg,
              "must be in [0, 180]");
  CheckOption(other_pair_crease_deg >= 0 && other_pair_crease_deg <= 180,
              "SplitOptions.other_pair_crease_deg", other_pair_crease_deg, "must be in [0, 180]");
  CheckOption(crease_cut_min_share >= 0.5 && crease_cut_min_share <= 1,
              "SplitOptions.crease_cut_min_share", crease_cut_min_share, "must be in [0.5, 1]");
  CheckOption(window_radius_px >= 1, "SplitOptions.window_radius_px", window_radius_px,
              "must be >= 1");
  CheckOption(std::isfinite(min_cost_difference) && min_cost_difference > 0,
              "SplitOptions.min_cost_difference", min_cost_difference, "must be > 0");
}

namespace {

// The points within `threshold` of a plane, as a bit set.
using PointSet = std::vector<std::uint64_t>;
PointSet InliersOf(const std::vector<DisparityPoint>& points, const DisparityPlane& plane,
                   double threshold) {
  PointSet set((points.size() + 63) / 64, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const DisparityPoint& p = points[i];
    if (std::abs(p.disparity_px - plane.At(p.x_px, p.y_px)) <= threshold) {
      set[i / 64] |= std::uint64_t{1} << (i % 64);
    }
  }
  return set;
}
int Count(const PointSet& a) {
  int n = 0;
  for (const std::uint64_t w : a) n += std::popcount(w);
  return n;
}
int CountUnion(const PointSet& a, const PointSet& b) {
  int n = 0;
  for (std::size_t k = 0; k < a.size(); ++k) n += std::popcount(a[k] | b[k]);
  return n;
}
int CountOnlyIn(const PointSet& a, const PointSet& b) {
  int n = 0;
  for (std::size_t k = 0; k < a.size(); ++k) n += std::popcount(a[k] & ~b[k]);
  return n;
}

// The region's points as two surfaces neither of which is its plane `plane`. Sequential fits
// cannot find them when the surfaces' edges pair up across them: two faces of a box hold an L
// of bottom edges on the table and an L of top edges on the box's top, and each L is a plane
// with more points than either face. So planes are drawn from random triples of points (seeded;
// each refitted by least squares on its inliers), and the pair whose inliers cover the most
// points, each with at least `need` points of its own, is kept when it covers `need` more than
// the best pair holding `plane` (or `plane` alone) does, or as many when that pair is a step and it
// a crease (SplitOptions::other_pair_parallel_deg). The better supported of the two is the first
// surface.
std::optional<SecondSurface> OtherPair(const std::vector<DisparityPoint>& points,
                                       const DisparityPlane& plane, double need,
                                       const FitOptions& fit, const SplitOptions& o,
                                       std::uint64_t seed_salt) {
  const double thr = fit.inlier_threshold_px;
  const int n = static_cast<int>(points.size());
  if (n < 6) return std::nullopt;
  std::vector<DisparityPlane> planes{plane};
  std::vector<PointSet> sets{InliersOf(points, plane, thr)};
  // Planes with the inliers of an earlier one add no pair: only the first is kept.
  std::set<PointSet> seen{sets[0]};
  std::mt19937_64 rng(0x5eedULL ^ (seed_salt * 0x9E3779B97F4A7C15ULL));
  std::uniform_int_distribution<int> pick(0, n - 1);
  for (int it = 0; it < o.other_pair_samples; ++it) {
    const int i = pick(rng), j = pick(rng), k = pick(rng);
    const DisparityPoint &p = points[i], &q = points[j], &r = points[k];
    // Twice the triangle's image area: near zero for points on one line.
    const double area2 =
        (q.x_px - p.x_px) * (r.y_px - p.y_px) - (r.x_px - p.x_px) * (q.y_px - p.y_px);
    if (std::abs(area2) < 2 * o.other_pair_min_triangle_px2) continue;
    Eigen::Matrix3d m;
    m << p.x_px, p.y_px, 1, q.x_px, q.y_px, 1, r.x_px, r.y_px, 1;
    const Eigen::Vector3d abc =
        m.partialPivLu().solve(Eigen::Vector3d(p.disparity_px, q.disparity_px, r.disparity_px));
    DisparityPlane h{abc[0], abc[1], abc[2]};
    PointSet set = InliersOf(points, h, thr);
    if (Count(set) < need) continue;
    std::vector<bool> use(points.size());
    for (int t = 0; t < n; ++t) use[t] = (set[t / 64] >> (t % 64)) & 1;
    if (const auto ls = LeastSquaresPlane(points, &use)) {
      PointSet refit = InliersOf(points, *ls, thr);
      if (Count(refit) >= Count(set)) h = *ls, set = std::move(refit);
    }
    if (!seen.insert(set).second) continue;
    planes.push_back(h);
    sets.push_back(std::move(set));
  }
  const int m = static_cast<int>(planes.size());
  int best = -1, best_a = -1, best_b = -1, best_with_plane = 0, partner = -1;
  for (int a = 0; a < m; ++a) {
    for (int b = a + 1; b < m; ++b) {
      const int u = CountUnion(sets[a], sets[b]);
      if (u <= (a == 0 ? best_with_plane : best)) continue;
      if (CountOnlyIn(sets[a], sets[b]) < need || CountOnlyIn(sets[b], sets[a]) < need) continue;
      if (a == 0) {
        best_with_plane = u, partner = b;
      } else {
        best = u, best_a = a, best_b = b;
      }
    }
  }
  const auto gradient_deg = [](const DisparityPlane& p, const DisparityPlane& q) {
    const double np = std::hypot(p.a, p.b), nq = std::hypot(q.a, q.b);
    if (np < 1e-9 || nq < 1e-9) return 90.0;
    return std::acos(std::clamp((p.a * q.a + p.b * q.b) / (np * nq), -1.0, 1.0)) * 180 /
           std::numbers::pi;
  };
  // A tie: the region's plane and its partner parallel (a step, which the region's pixels would
  // show as an edge between the parts), the other pair meeting at an angle (a crease).
  const bool crease_wins = best_a >= 0 && partner > 0 && best >= best_with_plane &&
                           gradient_deg(planes[0], planes[partner]) < o.other_pair_parallel_deg &&
                           gradient_deg(planes[best_a], planes[best_b]) > o.other_pair_crease_deg;
  // (The region's plane alone is the floor when no pair holding it qualifies.)
  const int baseline = std::max(best_with_plane, Count(sets[0]));
  if (best_a < 0 || (best < baseline + need && !crease_wins)) return std::nullopt;
  if (Count(sets[best_a]) < Count(sets[best_b])) std::swap(best_a, best_b);
  SecondSurface s;
  s.first_plane = planes[best_a];
  s.plane = planes[best_b];
  s.first_inlier.assign(points.size(), false);
  s.second_inlier.assign(points.size(), false);
  for (int i = 0; i < n; ++i) {
    const bool in_a = (sets[best_a][i / 64] >> (i % 64)) & 1;
    const bool in_b = (sets[best_b][i / 64] >> (i % 64)) & 1;
    s.first_inlier[i] = in_a && !in_b;  // points on both tell neither part
    s.second_inlier[i] = in_b;
  }
  return s;
}

}  // namespace

std::optional<SecondSurface> FindSecondSurface(const std::vector<DisparityPoint>& points,
                                               const DisparityPlane& plane, const FitOptions& fit,
                                               const SplitOptions& o, std::uint64_t seed_salt) {
  o.Check();
  fit.Check();
  const std::size_t n = points.size();
  std::vector<DisparityPoint> rest;
  std::vector<std::size_t> index;
  SecondSurface s;
  s.first_inlier.assign(n, false);
  s.second_inlier.assign(n, false);
  int first = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const DisparityPoint& p = points[i];
    const double r = std::abs(p.disparity_px - plane.At(p.x_px, p.y_px));
    if (r <= fit.inlier_threshold_px) {
      s.first_inlier[i] = true;
      ++first;
    } else if (r >= o.min_gap_px) {
      rest.push_back(p);
      index.push_back(i);
    }
  }
  const double need = std::max<double>(o.min_points, o.min_point_share * static_cast<double>(n));
  if (first < fit.min_inliers) return std::nullopt;
  // Where the region's plane is supported: the box of its inliers, widened by front_margin_px.
  // Farther out it is extrapolated (a table leg's plane, 200 px to the side), and a point there
  // in front of it is no occluder's edge.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double x0 = kInf, y0 = kInf, x1 = -kInf, y1 = -kInf;
  for (std::size_t i = 0; i < n; ++i) {
    if (!s.first_inlier[i]) continue;
    x0 = std::min(x0, points[i].x_px), x1 = std::max(x1, points[i].x_px);
    y0 = std::min(y0, points[i].y_px), y1 = std::max(y1, points[i].y_px);
  }
  const auto supported = [&](const DisparityPoint& p) {
    return p.x_px >= x0 - o.front_margin_px && p.x_px <= x1 + o.front_margin_px &&
           p.y_px >= y0 - o.front_margin_px && p.y_px <= y1 + o.front_margin_px;
  };
  // Planes of the rest in turn: one too close to the region's plane (a band of its own points
  // matched with a bias) is set aside with its inliers, and the next one tried.
  for (int attempt = 0; attempt < o.max_attempts; ++attempt) {
    if (static_cast<double>(rest.size()) < need) return std::nullopt;
    const PlaneFit f =
        FitDisparityPlane(rest, fit, seed_salt + static_cast<std::uint64_t>(attempt));
    if (!f.success || f.inliers < need) return std::nullopt;
    int in_front = 0;
    std::vector<double> separation;
    for (std::size_t k = 0; k < rest.size(); ++k) {
      if (!f.is_inlier[k]) continue;
      const double r = rest[k].disparity_px - plane.At(rest[k].x_px, rest[k].y_px);
      in_front += r > o.front_gap_px && supported(rest[k]);
      separation.push_back(std::abs(r));
    }
    if (in_front > o.max_front_share * f.inliers) {
      // An occluder's edge, or two surfaces in front of a plane through their common edges
      // (two faces of a box whose bottom edges lie on the table, the region's plane the table's).
      if (!o.other_pair) return std::nullopt;
      return OtherPair(points, plane, need, fit, o, seed_salt);
    }
    std::nth_element(separation.begin(), separation.begin() + separation.size() / 2,
                     separation.end());
    if (separation[separation.size() / 2] >= o.min_separation_px) {
      for (std::size_t k = 0; k < rest.size(); ++k) s.second_inlier[index[k]] = f.is_inlier[k];
      s.plane = f.plane;
      // Points on both planes (where they cross) tell neither part.
      for (std::size_t i = 0; i < n; ++i) {
        const DisparityPoint& p = points[i];
        if (std::abs(p.disparity_px - f.plane.At(p.x_px, p.y_px)) <= fit.inlier_threshold_px) {
          s.first_inlier[i] = false;
        }
      }
      return s;
    }
    std::vector<DisparityPoint> left_over;
    std::vector<std::size_t> left_index;
    for (std::size_t k = 0; k < rest.size(); ++k) {
      if (f.is_inlier[k]) continue;
      left_over.push_back(rest[k]);
      left_index.push_back(index[k]);
    }
    rest = std::move(left_over);
    index = std::move(left_index);
  }
  return std::nullopt;
}

namespace {

// Colour SAD of left pixel (x, y) against the right image at disparity d (linear in x); false
// when x - d leaves the image.
bool PixelCost(const cv::Mat3b& left, const cv::Mat3b& right, int x, int y, double d,
               double& cost) {
  const double xr = x - d;
  if (!(xr >= 0) || xr > right.cols - 1) return false;
  const int x0 = std::min(static_cast<int>(xr), right.cols - 2);
  const double t = xr - x0;
  const cv::Vec3b& a = right(y, x0);
  const cv::Vec3b& b = right(y, x0 + 1);
  const cv::Vec3b& l = left(y, x);
  cost = 0;
  for (int c = 0; c < 3; ++c) cost += std::abs(l[c] - ((1 - t) * a[c] + t * b[c]));
  return true;
}

}  // namespace

std::vector<DisparityPlane> GravityPlanesThroughLine(const std::vector<DisparityPoint>& points,
                                                     const DisparityPlane& plane,
                                                     const StereoCalibration& calib,
                                                     const Eigen::Vector3d& up_in,
                                                     double max_spread_px) {
  std::vector<DisparityPlane> out;
  if (points.size() < 3 || SpreadOf(points, {}, false).across_px >= max_spread_px) return out;
  const std::optional<Line3d> l = LineThroughPoints(points, plane, calib);
  if (!l) return out;
  const Eigen::Vector3d& line = l->direction;
  const Eigen::Vector3d up = up_in.normalized();
  auto add = [&](const Eigen::Vector3d& normal) {
    const Eigen::Vector3d n = normal.normalized();
    if (const auto p = Plane::FromNormalOffset(n, -n.dot(l->point))) {
      if (const auto dp = ToDisparityPlane(*p, calib)) out.push_back(*dp);
    }
  };
  if (std::abs(line.dot(up)) < std::sin(10.0 * std::numbers::pi / 180.0)) add(up);
  const Eigen::Vector3d upright = line.cross(up);
  if (upright.norm() > 0.1) add(upright);
  return out;
}

int SplitRegion(cv::Mat1i& labels, const cv::Rect& box_in, int label, int new_label,
                const cv::Mat3b& left, const cv::Mat3b& right, const DisparityPlane& first_plane,
                const std::vector<DisparityPlane>& second_planes,
                const std::vector<cv::Point>& first, const std::vector<cv::Point>& second,
                const SplitOptions& o, int* chosen, bool along_crease) {
  o.Check();
  if (chosen) *chosen = -1;
  const cv::Rect box = box_in & cv::Rect(0, 0, labels.cols, labels.rows);
  if (box.empty() || left.size() != labels.size() || right.size() != labels.size()) return 0;
  const int w = box.width, h = box.height;
  const int rad = o.window_radius_px;
  auto at = [&](int x, int y) { return static_cast<std::size_t>(y) * (w + 1) + x; };
  std::vector<double> sum_diff(static_cast<std::size_t>(w + 1) * (h + 1));
  std::vector<int> sum_count(sum_diff.size());
  // Per candidate: the pixels each plane explains better (window means), and the cost the
  // candidate saves over those it takes.
  std::vector<int> decided[2];
  double best_gain = -1;
  int best = -1;
  for (std::size_t candidate = 0; candidate < second_planes.size(); ++candidate) {
    const DisparityPlane& second_plane = second_planes[candidate];
    // Per pixel of the region: the cost difference (first - second) and 1, where both planes
    // land inside the right image; summed over windows by integral images.
    std::fill(sum_diff.begin(), sum_diff.end(), 0.0);
    std::fill(sum_count.begin(), sum_count.end(), 0);
    for (int y = 0; y < h; ++y) {
      double row_diff = 0;
      int row_count = 0;
      for (int x = 0; x < w; ++x) {
        const int px = box.x + x, py = box.y + y;
        double c1 = 0, c2 = 0;
        if (labels(py, px) == label && PixelCost(left, right, px, py, first_plane.At(px, py), c1) &&
            PixelCost(left, right, px, py, second_plane.At(px, py), c2)) {
          row_diff += c1 - c2;
          ++row_count;
        }
        sum_diff[at(x + 1, y + 1)] = sum_diff[at(x + 1, y)] + row_diff;
        sum_count[at(x + 1, y + 1)] = sum_count[at(x + 1, y)] + row_count;
      }
    }
    std::vector<int> mine[2];
    double gain = 0;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (labels(box.y + y, box.x + x) != label) continue;
        const int x0 = std::max(x - rad, 0), x1 = std::min(x + rad + 1, w);
        const int y0 = std::max(y - rad, 0), y1 = std::min(y + rad + 1, h);
        const int count = sum_count[at(x1, y1)] - sum_count[at(x0, y1)] - sum_count[at(x1, y0)] +
                          sum_count[at(x0, y0)];
        if (count == 0) continue;
        const double diff = (sum_diff[at(x1, y1)] - sum_diff[at(x0, y1)] - sum_diff[at(x1, y0)] +
                             sum_diff[at(x0, y0)]) /
                            count;
        if (std::abs(diff) < o.min_cost_difference) continue;
        mine[diff > 0 ? 1 : 0].push_back(y * w + x);  // first costs more: the second's
        if (diff > 0) gain += diff;
      }
    }
    if (gain > best_gain) {
      best_gain = gain;
      best = static_cast<int>(candidate);
      decided[0] = std::move(mine[0]);
      decided[1] = std::move(mine[1]);
    }
  }
  // Owner per pixel of the box: -1 undecided, 0 first, 1 second. Decided pixels and seeds then
  // grow breadth first into the undecided ones, the first part's queued first.
  std::vector<signed char> owner(static_cast<std::size_t>(w) * h, -1);
  std::vector<int> queue;
  queue.reserve(owner.size());
  for (int who = 0; who < 2; ++who) {
    for (int i : decided[who]) owner[i] = static_cast<signed char>(who);
  }
  // Two planes that meet inside the region at a crease: where their seeds lie on either side
  // of the image line along which the planes meet, that line is the cut for the pixels the
  // costs left undecided (a textureless box's two faces).
  std::vector<int> first_pixels;  // the undecided pixels given to the first part (side or hull)
  bool by_side = false;
  if (along_crease && best >= 0) {
    const DisparityPlane& b = second_planes[best];
    const auto side = [&](const cv::Point& p) { return first_plane.At(p.x, p.y) - b.At(p.x, p.y); };
    int first_pos = 0, second_pos = 0;
    for (const cv::Point& p : first) first_pos += side(p) > 0;
    for (const cv::Point& p : second) second_pos += side(p) > 0;
    const double nf = static_cast<double>(first.size()), ns = static_cast<double>(second.size());
    const double q = o.crease_cut_min_share;
    const int sign = first_pos >= q * nf && ns - second_pos >= q * ns   ? 1
                     : nf - first_pos >= q * nf && second_pos >= q * ns ? -1
                                                                        : 0;
    if (sign != 0 && !first.empty() && !second.empty()) {
      by_side = true;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const int i = y * w + x;
          if (owner[i] >= 0 || labels(box.y + y, box.x + x) != label) continue;
          const bool first_side = sign * side(cv::Point(box.x + x, box.y + y)) > 0;
          owner[i] = first_side ? 0 : 1;
          if (first_side) first_pixels.push_back(i);
        }
      }
    }
  }
  // The first surface's extent: the convex hull of its seeds (a planar patch's boundary points
  // surround it), where the pixels have not decided otherwise.
  if (!by_side && o.first_hull && first.size() >= 3) {
    std::vector<cv::Point> in_box;
    // (A seed with no other within hull_isolation_px is left out of the hull.)
    const double iso2 = o.hull_isolation_px * o.hull_isolation_px;
    for (const cv::Point& p : first) {
      bool near = o.hull_isolation_px <= 0;
      for (std::size_t k = 0; k < first.size() && !near; ++k) {
        const cv::Point d = first[k] - p;
        near = d != cv::Point(0, 0) && d.x * d.x + d.y * d.y <= iso2;
      }
      if (near) in_box.push_back(p - box.tl());
    }
    if (in_box.size() < 3) {  // no cluster of them: all of them
      in_box.clear();
      for (const cv::Point& p : first) in_box.push_back(p - box.tl());
    }
    std::vector<cv::Point> hull;
    cv::convexHull(in_box, hull);
    cv::Mat1b inside(h, w, uchar{0});
    cv::fillConvexPoly(inside, hull, cv::Scalar(255));
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int i = y * w + x;
        if (inside(y, x) && owner[i] < 0 && labels(box.y + y, box.x + x) == label) {
          owner[i] = 0;
          first_pixels.push_back(i);
        }
      }
    }
  }
  if (o.rest_to_second) {
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (owner[y * w + x] < 0 && labels(box.y + y, box.x + x) == label) owner[y * w + x] = 1;
      }
    }
  }
  for (int who = 0; who < 2; ++who) {
    for (int i : decided[who]) queue.push_back(i);
    if (who == 0) queue.insert(queue.end(), first_pixels.begin(), first_pixels.end());
    for (const cv::Point& p : who == 0 ? first : second) {
      if (!box.contains(p) || labels(p.y, p.x) != label) continue;
      const int i = (p.y - box.y) * w + (p.x - box.x);
      if (owner[i] >= 0) continue;
      owner[i] = static_cast<signed char>(who);
      queue.push_back(i);
    }
  }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int i = queue[head];
    const int x = i % w, y = i / w;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const int j = ny * w + nx;
        if (owner[j] >= 0 || labels(box.y + ny, box.x + nx) != label) continue;
        owner[j] = owner[i];
        queue.push_back(j);
      }
    }
  }
  int total = 0, moved = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (labels(box.y + y, box.x + x) != label) continue;
      ++total;
      moved += owner[y * w + x] == 1;
    }
  }
  if (moved < o.min_part_px || total - moved < o.min_part_px) return 0;
  // Points alone are not enough: without texture to tell, a surface matched with a bias along
  // some of its edges looks like two.
  if (static_cast<double>(decided[1].size()) < o.min_decided_share * moved) return 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (owner[y * w + x] == 1) labels(box.y + y, box.x + x) = new_label;
    }
  }
  if (chosen) *chosen = best;
  return moved;
}

double MeanPixelCost(const cv::Mat1i& labels, const cv::Rect& box_in, int label,
                     const cv::Mat3b& left, const cv::Mat3b& right, const DisparityPlane& plane) {
  const cv::Rect box = box_in & cv::Rect(0, 0, labels.cols, labels.rows);
  double sum = 0;
  long count = 0;
  for (int y = box.y; y < box.br().y; ++y) {
    for (int x = box.x; x < box.br().x; ++x) {
      double c = 0;
      if (labels(y, x) == label && PixelCost(left, right, x, y, plane.At(x, y), c)) {
        sum += c;
        ++count;
      }
    }
  }
  return count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::infinity();
}

double StepAlongCut(const cv::Mat1i& labels, const cv::Rect& box_in, int label_a, int label_b,
                    const DisparityPlane& plane_a, const DisparityPlane& plane_b) {
  const cv::Rect box = box_in & cv::Rect(0, 0, labels.cols, labels.rows);
  std::vector<double> step;
  for (int y = box.y; y < box.br().y; ++y) {
    for (int x = box.x; x < box.br().x; ++x) {
      if (labels(y, x) != label_b) continue;
      const bool cut = (x > 0 && labels(y, x - 1) == label_a) ||
                       (x + 1 < labels.cols && labels(y, x + 1) == label_a) ||
                       (y > 0 && labels(y - 1, x) == label_a) ||
                       (y + 1 < labels.rows && labels(y + 1, x) == label_a);
      if (cut) step.push_back(std::abs(plane_a.At(x, y) - plane_b.At(x, y)));
    }
  }
  if (step.empty()) return 0;
  std::nth_element(step.begin(), step.begin() + step.size() / 2, step.end());
  return step[step.size() / 2];
}

bool AreTwoSurfaces(const cv::Mat1i& labels, const cv::Rect& box, int label_a, int label_b,
                    const DisparityPlane& plane_a, const DisparityPlane& plane_b,
                    const StereoCalibration& calib, const SplitOptions& o) {
  const auto p1 = PlaneFromDisparityPlane(plane_a, calib);
  const auto p2 = PlaneFromDisparityPlane(plane_b, calib);
  const double crease_deg =
      p1 && p2
          ? std::acos(std::min(1.0, std::abs(p1->normal.dot(p2->normal)))) * 180 / std::numbers::pi
          : 0;
  const double step = StepAlongCut(labels, box, label_a, label_b, plane_a, plane_b);
  const bool crease = crease_deg >= o.min_crease_deg && step <= o.max_crease_step_px;
  return crease || step >= o.min_cut_step_px;
}

}  // namespace stereoplanes::fit
