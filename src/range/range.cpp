#include "stereoplanes/range/range.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/subpixel_edge.h"

namespace stereoplanes::range {

void RangeOptions::Check() const {
  segment.Check();
  correspond.Check();
  CheckOption(visibility_iterations >= 0 && visibility_iterations <= 20,
              "RangeOptions.visibility_iterations", visibility_iterations, "must be in [0, 20]");
  CheckOption(std::isfinite(edge_consensus_px) && edge_consensus_px > 0,
              "RangeOptions.edge_consensus_px", edge_consensus_px, "must be > 0");
  CheckOption(std::isfinite(min_edge_contrast) && min_edge_contrast > 0,
              "RangeOptions.min_edge_contrast", min_edge_contrast, "must be > 0");
  CheckOption(std::isfinite(edge_sigma_px) && edge_sigma_px > 0 && edge_sigma_px <= 5,
              "RangeOptions.edge_sigma_px", edge_sigma_px, "must be in (0, 5]");
  CheckOption(std::isfinite(occlusion_fraction) && occlusion_fraction > 0 && occlusion_fraction < 1,
              "RangeOptions.occlusion_fraction", occlusion_fraction, "must be in (0, 1)");
  CheckOption(std::isfinite(max_row_offset_px) && max_row_offset_px > 0,
              "RangeOptions.max_row_offset_px", max_row_offset_px, "must be > 0");
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Systematic error of a sub-pixel side (edge model, blur, noise), pixels: measured on the
// synthetic ranging scenes (bench_range), where the rows' scatter alone understated it.
constexpr double kEdgeModelSigmaPx = 0.06;

// Where the pixels of one object land in the other view at a disparity.
struct Partners {
  double sum_x = 0, sum_y = 0;  ///< of the pixels that land on the partner object
  long count = 0;               ///< pixels that land on the partner object
  long lost_to_other = 0;       ///< pixels that land on another object
  long unexplained = 0;  ///< pixels on background, or on an object no nearer (it cannot hide them)
};

// Pixels of object `label` in `own`, each looked up at x + shift in `other` (pixels shifted out
// of the image are left out). `other_disparity` (by label, NaN = unknown) and `disparity` decide
// which objects could hide it. Every row_step-th row only (a cheaper count for comparisons).
Partners FindPartners(const cv::Mat1i& own, const cv::Rect& box, int label, const cv::Mat1i& other,
                      int partner_label, double shift, const std::vector<double>& other_disparity,
                      double disparity, int row_step = 1) {
  Partners v;
  const int w = own.cols;
  // x is whole, so round(x + shift) = x + round(shift): one rounding per call.
  const int step = static_cast<int>(std::lround(shift));
  const int x_begin = std::max(box.x, -step), x_end = std::min(box.x + box.width, w - step);
  for (int y = box.y; y < box.y + box.height; y += row_step) {
    const int* a = own[y];
    const int* b = other[y];
    for (int x = x_begin; x < x_end; ++x) {
      if (a[x] != label) continue;
      const int q = b[x + step];
      if (q == partner_label) {
        v.sum_x += x;
        v.sum_y += y;
        ++v.count;
        continue;
      }
      if (q != 0) ++v.lost_to_other;
      if (q == 0 || other_disparity[q] <= disparity + 0.5) ++v.unexplained;
    }
  }
  return v;
}

// Sub-pixel position of a silhouette's side on row y, from the anti-aliased transition between
// the object's colour and the outside colour: a pixel covering the edge is the mix of the two in
// proportion to its covered length, so the edge lies where the summed coverage says. `first` is
// the mask's first (dir = +1, object to the right) or last (dir = -1) pixel on the row. NaN when
// the side is not a clean edge: too near the image side, another object outside it, too little
// contrast, or a non-uniform inside or outside.
double SubPixelEdge(const cv::Mat& img, const cv::Mat1i& labels, int label, int y, int first,
                    int dir, double min_contrast) {
  const int w = img.cols;
  const int out_a = first - 5 * dir, in_b = first + 4 * dir;
  if (std::min(out_a, in_b) < 0 || std::max(out_a, in_b) >= w) return kNaN;
  const int* lab = labels[y];
  for (int k = -5; k <= -1; ++k) {
    if (lab[first + k * dir] != 0) return kNaN;  // another object, not background, is outside
  }
  if (lab[first + 3 * dir] != label || lab[in_b] != label) return kNaN;
  return SubPixelStep(img, y, first, dir, min_contrast);
}

struct EdgeEstimate {
  double disparity = 0, sigma = 0;
  int edges = 0;
};

// The disparity of a pair from the sub-pixel positions of the silhouettes' left and right sides
// on every row both views share: the median of the per-row differences, then the mean of those
// within consensus_px of it. Rows whose side is not a clean edge in both views (border, occluder,
// texture) do not vote.
std::optional<EdgeEstimate> EdgeDisparity(const cv::Mat& left, const cv::Mat& right,
                                          const cv::Mat1i& labels_l, const cv::Mat1i& labels_r,
                                          const ImageObject& l, const ImageObject& r,
                                          double min_contrast, double consensus_px) {
  std::vector<double> diffs;
  const int y0 = std::max(l.box.y, r.box.y);
  const int y1 = std::min(l.box.y + l.box.height, r.box.y + r.box.height);
  auto extremes = [](const cv::Mat1i& labels, const ImageObject& o, int y, int& a, int& b) {
    const int* lab = labels[y];
    a = b = -1;
    for (int x = o.box.x; x < o.box.x + o.box.width; ++x) {
      if (lab[x] != o.label) continue;
      if (a < 0) a = x;
      b = x;
    }
    return a >= 0;
  };
  for (int y = y0; y < y1; ++y) {
    int la, lb, ra, rb;
    if (!extremes(labels_l, l, y, la, lb) || !extremes(labels_r, r, y, ra, rb)) continue;
    for (int dir : {1, -1}) {
      const double el =
          SubPixelEdge(left, labels_l, l.label, y, dir > 0 ? la : lb, dir, min_contrast);
      const double er =
          SubPixelEdge(right, labels_r, r.label, y, dir > 0 ? ra : rb, dir, min_contrast);
      if (std::isfinite(el) && std::isfinite(er)) diffs.push_back(el - er);
    }
  }
  if (diffs.size() < 3) return std::nullopt;
  std::vector<double> sorted = diffs;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  double sum = 0, sum2 = 0;
  int n = 0;
  for (double v : diffs) {
    if (std::abs(v - median) > consensus_px) continue;
    sum += v;
    sum2 += v * v;
    ++n;
  }
  if (n < 3) return std::nullopt;
  EdgeEstimate e;
  e.disparity = sum / n;
  e.edges = n;
  const double var = std::max(sum2 / n - e.disparity * e.disparity, 0.0);
  e.sigma = std::sqrt(var / (n - 1));
  return e;
}

std::string Fmt(double v, int digits = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace

RangeResult MeasureRanges(const RangeInput& in, const RangeOptions& o) {
  o.Check();
  if (in.left.empty() || in.right.empty()) ThrowBadInput("range: an image is empty");
  if (in.left.size() != in.right.size() || in.left.type() != in.right.type()) {
    ThrowBadInput("range: the left and right images differ in size or type");
  }
  if (in.calibration) in.calibration->Check("range calibration");
  if (in.curve) in.curve->Check("range curve");
  RangeResult res;
  Stopwatch clock(res.timings);
  res.left = SegmentObjects(in.left, o.segment);
  clock.Lap("segment_left");
  res.right = SegmentObjects(in.right, o.segment);
  clock.Lap("segment_right");
  res.correspondence = MatchObjects(res.left, res.right, o.correspond);
  clock.Lap("correspond");

  // Each object's plain centroid disparity, by label, for the occlusion reasoning (NaN: unpaired).
  std::vector<double> left_disparity(res.left.objects.size() + 1, kNaN);
  std::vector<double> right_disparity(res.right.objects.size() + 1, kNaN);
  for (const ObjectPair& pair : res.correspondence.pairs) {
    const ImageObject& l = res.left.objects[pair.left];
    const ImageObject& r = res.right.objects[pair.right];
    left_disparity[l.label] = right_disparity[r.label] = l.centroid.x() - r.centroid.x();
  }
  for (const ObjectPair& pair : res.correspondence.pairs) {
    const ImageObject& l = res.left.objects[pair.left];
    const ImageObject& r = res.right.objects[pair.right];
    RangedObject obj;
    obj.id = static_cast<int>(res.objects.size()) + 1;
    obj.left_index = pair.left;
    obj.right_index = pair.right;
    obj.match_score = pair.score;
    obj.centroid_left = l.centroid;
    obj.centroid_right = r.centroid;
    obj.disparity_centroid_px = l.centroid.x() - r.centroid.x();
    obj.row_offset_px = l.centroid.y() - r.centroid.y();
    obj.disparity_euclidean_px = (l.centroid - r.centroid).norm();
    obj.touches_border = (l.border | r.border) != 0;

    // The starting disparity: of the centroids, or of the left or the right box sides (one
    // side is hidden when the border or an occluder cuts the object), or a whole disparity
    // near or between them, whichever explains the two masks best — least of each mask lands, at
    // that disparity, on background or on an object that cannot hide it (one no nearer).
    double d = obj.disparity_centroid_px;
    if (o.visibility_iterations > 0) {
      // A side cut by the image border says nothing, and then neither does the centroid.
      const unsigned cut = (l.border | r.border) & (kBorderLeft | kBorderRight);
      std::vector<double> candidates;
      if (!cut) candidates.push_back(obj.disparity_centroid_px);
      if (!(cut & kBorderLeft)) candidates.push_back(l.box.x - r.box.x);
      if (!(cut & kBorderRight)) {
        candidates.push_back((l.box.x + l.box.width) - (r.box.x + r.box.width));
      }
      if (candidates.empty()) candidates.push_back(obj.disparity_centroid_px);
      // About 32 rows of each object suffice to compare candidates.
      auto unexplained = [&](double c) {
        return FindPartners(res.left.labels, l.box, l.label, res.right.labels, r.label, -c,
                            right_disparity, c, std::max(1, l.box.height / 32))
                   .unexplained +
               FindPartners(res.right.labels, r.box, r.label, res.left.labels, l.label, c,
                            left_disparity, c, std::max(1, r.box.height / 32))
                   .unexplained;
      };
      long best = -1;
      auto consider = [&](double c) {
        const long v = unexplained(c);
        // Ties go to the candidate nearest the centroid disparity.
        if (best < 0 || v < best ||
            (v == best &&
             std::abs(c - obj.disparity_centroid_px) < std::abs(d - obj.disparity_centroid_px))) {
          best = v;
          d = c;
        }
      };
      // The candidates, whole disparities every 3 px between them (an edge pixel or a bridge to
      // a neighbour can move a box side by several pixels), then the neighbours of the best.
      const auto [lo, hi] = std::minmax_element(candidates.begin(), candidates.end());
      for (double c : candidates) consider(c);
      for (double c = std::round(*lo) - 2; c <= std::round(*hi) + 2; c += 3) consider(c);
      const double coarse = std::round(d);
      for (double c = coarse - 2; c <= coarse + 2; ++c) consider(c);
    }
    // Sub-pixel sides first (checked against the masks' estimate: it is good to about a pixel,
    // times the segmentation's downsampling; an edge estimate far from it paired wrong edges).
    std::optional<EdgeEstimate> edges;
    if (o.subpixel_edges) {
      edges = EdgeDisparity(in.left, in.right, res.left.labels, res.right.labels, l, r,
                            o.min_edge_contrast, o.edge_consensus_px);
      if (edges && std::abs(edges->disparity - d) > 1.0 + o.segment.downsample) edges.reset();
    }
    // Mutually visible centroids: iterated when they give the disparity; one pass at the edges'
    // disparity otherwise (for the visible centroid and fractions).
    Eigen::Vector2d visible_left = l.centroid;
    Partners vl, vr;
    // With the plain centroids (visibility_iterations 0), one pass too, for the flags only.
    const bool one_pass = edges || o.visibility_iterations == 0;
    const int iterations = one_pass ? 1 : o.visibility_iterations;
    if (edges) d = edges->disparity;
    for (int it = 0; it < iterations; ++it) {
      vl = FindPartners(res.left.labels, l.box, l.label, res.right.labels, r.label, -d,
                        right_disparity, d);
      vr = FindPartners(res.right.labels, r.box, r.label, res.left.labels, l.label, d,
                        left_disparity, d);
      if (vl.count < 16 || vr.count < 16) break;  // too little seen twice: keep what we have
      const double next = vl.sum_x / vl.count - vr.sum_x / vr.count;
      visible_left = {vl.sum_x / vl.count, vl.sum_y / vl.count};
      obj.disparity_mask_px = next;
      if (one_pass) break;
      const bool settled = std::abs(next - d) < 1e-4;
      d = next;
      if (settled) break;
    }
    if (o.visibility_iterations == 0 && !edges) d = obj.disparity_centroid_px;
    if (!edges && obj.disparity_mask_px == 0) obj.disparity_mask_px = d;
    if (edges) obj.edge_rows = edges->edges;
    obj.disparity_px = d;
    obj.visible_centroid_left = visible_left;
    if (vl.count > 0 && vr.count > 0) {
      obj.visible_fraction_left = static_cast<double>(vl.count) / l.area_px;
      obj.visible_fraction_right = static_cast<double>(vr.count) / r.area_px;
      obj.occluded = vl.lost_to_other > o.occlusion_fraction * l.area_px ||
                     vr.lost_to_other > o.occlusion_fraction * r.area_px;
    }
    // Each centroid moves by its spread times the boundary error; the two are independent.
    const double spread_l =
        l.centroid_x_spread / std::sqrt(std::max(obj.visible_fraction_left, 0.05));
    const double spread_r =
        r.centroid_x_spread / std::sqrt(std::max(obj.visible_fraction_right, 0.05));
    obj.disparity_sigma_px = o.edge_sigma_px * std::hypot(spread_l, spread_r);
    // With sub-pixel edges: their scatter over the rows, and a floor for the edge model.
    if (edges) obj.disparity_sigma_px = std::hypot(edges->sigma, kEdgeModelSigmaPx);
    const std::string name = "object " + std::to_string(obj.id);
    const bool cut_or_hidden = obj.touches_border || obj.occluded;
    if (o.visibility_iterations == 0 && !edges && cut_or_hidden) {
      // The plain centroids of a cut or hidden object are biased by up to half the difference
      // of its two widths.
      obj.disparity_sigma_px =
          std::max(obj.disparity_sigma_px, 0.5 * std::abs(l.box.width - r.box.width));
      res.warnings.push_back(name + ": cut by the border or hidden, and ranged from its plain " +
                             "centroids, which such an object biases (disparity +-" +
                             Fmt(obj.disparity_sigma_px) + " px)");
    } else if (o.subpixel_edges && !edges && cut_or_hidden) {
      // Neither side is a clean edge in both views (one is cut, the other hidden): the masks
      // bound the disparity only to about a pixel. Say so.
      obj.disparity_sigma_px = std::max(obj.disparity_sigma_px, 1.0);
      res.warnings.push_back(name + ": no side of it is seen clean in both views (cut by the " +
                             "border or hidden): disparity known to about 1 px only");
    }

    if (std::abs(obj.row_offset_px) > o.max_row_offset_px && !obj.touches_border && !obj.occluded) {
      res.warnings.push_back(name + ": centroid rows differ by " + Fmt(obj.row_offset_px) +
                             " px: is the pair rectified?");
    }
    if (in.curve) {
      const RangeCurve& c = *in.curve;
      const double z = c.Evaluate(d);
      if (std::isfinite(z) && z > 0) {
        obj.range_curve_m = z;
        obj.range_curve_sigma_m =
            std::hypot(std::abs(c.Slope(d)) * obj.disparity_sigma_px, c.rms_m);
      }
      if (!c.InCalibratedRange(d)) {
        obj.extrapolated = true;
        res.warnings.push_back(name + ": disparity " + Fmt(d) +
                               " px is outside the curve's calibrated range [" +
                               Fmt(c.min_disparity_px) + ", " + Fmt(c.max_disparity_px) +
                               "] px: its range is extrapolated");
      }
    }
    if (in.calibration) {
      const StereoCalibration& k = *in.calibration;
      const double z = k.DepthFromDisparity(d);
      if (std::isfinite(z) && z > 0) {
        obj.range_geometry_m = z;
        // dZ/dd = -Z^2 / (f B).
        obj.range_geometry_sigma_m = z * z / (k.fx * k.baseline_m) * obj.disparity_sigma_px;
      } else {
        res.warnings.push_back(name + ": disparity " + Fmt(d) +
                               " px puts it at or beyond infinity: no geometric range");
      }
    }
    if (obj.range_curve_m) {
      obj.range_m = obj.range_curve_m;
      obj.range_sigma_m = obj.range_curve_sigma_m;
    } else if (obj.range_geometry_m) {
      obj.range_m = obj.range_geometry_m;
      obj.range_sigma_m = obj.range_geometry_sigma_m;
    }
    if (in.calibration && obj.range_m) {
      obj.position_in_cam =
          in.calibration->BackProject(visible_left.x(), visible_left.y(), *obj.range_m);
    }
    res.objects.push_back(obj);
  }
  clock.Lap("range");
  return res;
}

}  // namespace stereoplanes::range
