#include "stereoplanes/range/range.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "stereoplanes/core/error.h"

namespace stereoplanes::range {

void RangeOptions::Check() const {
  segment.Check();
  correspond.Check();
  CheckOption(visibility_iterations >= 0 && visibility_iterations <= 20,
              "RangeOptions.visibility_iterations", visibility_iterations, "must be in [0, 20]");
  CheckOption(subpixel_band_px >= 0 && subpixel_band_px <= 10, "RangeOptions.subpixel_band_px",
              subpixel_band_px, "must be in [0, 10]");
  CheckOption(std::isfinite(edge_sigma_px) && edge_sigma_px > 0 && edge_sigma_px <= 5,
              "RangeOptions.edge_sigma_px", edge_sigma_px, "must be in (0, 5]");
  CheckOption(std::isfinite(occlusion_fraction) && occlusion_fraction > 0 && occlusion_fraction < 1,
              "RangeOptions.occlusion_fraction", occlusion_fraction, "must be in (0, 1)");
  CheckOption(std::isfinite(max_row_offset_px) && max_row_offset_px > 0,
              "RangeOptions.max_row_offset_px", max_row_offset_px, "must be > 0");
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Where the pixels of one object land in the other view at a disparity.
struct Partners {
  double sum_x = 0, sum_y = 0;  ///< of the pixels that land on the partner object
  long count = 0;               ///< pixels that land on the partner object
  long lost_to_other = 0;       ///< pixels that land on another object
  long unexplained = 0;  ///< pixels on background, or on an object no nearer (it cannot hide them)
};

// Pixels of object `label` in `own`, each looked up at x + shift in `other` (pixels shifted out
// of the image are left out). `other_disparity` (by label, NaN = unknown) and `disparity` decide
// which objects could hide it.
Partners FindPartners(const cv::Mat1i& own, const cv::Rect& box, int label, const cv::Mat1i& other,
                      int partner_label, double shift, const std::vector<double>& other_disparity,
                      double disparity) {
  Partners v;
  const int w = own.cols;
  for (int y = box.y; y < box.y + box.height; ++y) {
    const int* a = own[y];
    const int* b = other[y];
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (a[x] != label) continue;
      const int xp = static_cast<int>(std::lround(x + shift));
      if (xp < 0 || xp >= w) continue;
      const int q = b[xp];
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

// Sub-pixel disparity: Gauss-Newton on (s, gain, bias) minimising the Huber-weighted
// sum of (L(x) - gain * R(x - s) - bias)^2 over the object's silhouette band — its pixels and
// those within `band` of it — leaving out pixels of other objects in either view. The object's
// edges carry the sub-pixel position that a binary mask quantises away; gain and bias absorb the
// cameras' different responses. Returns false (and leaves s) when it does not converge within
// a pixel of s (the binary masks' estimate is good to half a pixel).
bool RefineShift(const cv::Mat1f& L, const cv::Mat1f& R, const cv::Mat1i& labels_l,
                 const cv::Mat1i& labels_r, const ImageObject& l, int label_r, int band, double& s,
                 double& residual_sigma) {
  const int w = L.cols, h = L.rows;
  const cv::Rect roi =
      (l.box + cv::Size(2 * band, 2 * band) - cv::Point(band, band)) & cv::Rect(0, 0, w, h);
  // The band on both sides of the silhouette: interior pixels of a uniform object carry no
  // shift information, only cost.
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, {2 * band + 1, 2 * band + 1});
  cv::Mat1b mine = labels_l(roi) == l.label, near, inner;
  cv::dilate(mine, near, kernel);
  cv::erode(mine, inner, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  near &= ~inner;
  struct Sample {
    int x, y;
  };
  std::vector<Sample> pts;
  for (int y = 0; y < roi.height; ++y) {
    const unsigned char* n = near[y];
    const int* lab = labels_l[roi.y + y];
    for (int x = 0; x < roi.width; ++x) {
      const int v = lab[roi.x + x];
      if (n[x] && (v == 0 || v == l.label)) pts.push_back({roi.x + x, roi.y + y});
    }
  }
  if (pts.size() < 32) return false;
  const double s0 = s;
  double gain = 1, bias = 0, sigma = 8;
  for (int it = 0; it < 15; ++it) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    double r2 = 0, wsum = 0;
    int used = 0;
    for (const Sample& p : pts) {
      const double xr = p.x - s;
      const int x0 = static_cast<int>(std::floor(xr));
      if (x0 < 1 || x0 + 2 >= w) continue;
      const int partner = labels_r(p.y, static_cast<int>(std::lround(xr)));
      if (partner != 0 && partner != label_r) continue;
      const float* row = R[p.y];
      const double t = xr - x0;
      const double v = (1 - t) * double{row[x0]} + t * double{row[x0 + 1]};
      const double g =
          0.5 * ((1 - t) * double{row[x0 + 1] - row[x0 - 1]} + t * double{row[x0 + 2] - row[x0]});
      const double r = double{L(p.y, p.x)} - gain * v - bias;
      const double k = 2 * sigma;  // Huber
      const double wt = std::abs(r) <= k ? 1.0 : k / std::abs(r);
      // d(prediction)/d(s, gain, bias), the prediction being gain * R(x - s) + bias.
      const Eigen::Vector3d J(-gain * g, v, 1);
      A += wt * J * J.transpose();
      b += wt * r * J;
      r2 += wt * r * r;
      wsum += wt;
      ++used;
    }
    if (used < 32 || A(0, 0) < 1e-6) return false;
    const Eigen::Vector3d step = A.ldlt().solve(b);  // Gauss-Newton
    s += step(0);
    gain += step(1);
    bias += step(2);
    sigma = std::max(1.0, std::sqrt(r2 / std::max(wsum, 1.0)));
    if (!std::isfinite(s) || std::abs(s - s0) > 1.0 || gain < 0.5 || gain > 2) {
      s = s0;
      return false;
    }
    if (std::abs(step(0)) < 1e-4) break;
  }
  residual_sigma = sigma;
  return true;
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
  if (in.curve && in.curve->parameters.empty()) ThrowBadInput("range: the curve has no parameters");

  RangeResult res;
  Stopwatch clock(res.timings);
  res.left = SegmentObjects(in.left, o.segment);
  clock.Lap("segment_left");
  res.right = SegmentObjects(in.right, o.segment);
  clock.Lap("segment_right");
  res.correspondence = MatchObjects(res.left, res.right, o.correspond);
  clock.Lap("correspond");

  cv::Mat1f grey_l, grey_r;
  if (o.subpixel_band_px > 0) {
    for (auto [src, dst] : {std::pair{&in.left, &grey_l}, std::pair{&in.right, &grey_r}}) {
      cv::Mat g;
      if (src->channels() == 3) {
        cv::cvtColor(*src, g, cv::COLOR_BGR2GRAY);
      } else {
        g = *src;
      }
      g.convertTo(*dst, CV_32F);
    }
  }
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
    // side is hidden when the border or an occluder cuts the object), whichever explains the two
    // masks best — least of each mask lands, at that disparity, on background or on an object
    // that cannot hide it (one no nearer).
    double d = obj.disparity_centroid_px;
    if (o.visibility_iterations > 0) {
      const double candidates[] = {
          obj.disparity_centroid_px, static_cast<double>(l.box.x - r.box.x),
          static_cast<double>((l.box.x + l.box.width) - (r.box.x + r.box.width))};
      // Each candidate, and every whole disparity between them (an edge pixel or a bridge to a
      // neighbour can move a box side by several pixels).
      const auto [lo, hi] = std::minmax_element(std::begin(candidates), std::end(candidates));
      std::vector<double> tries(std::begin(candidates), std::end(candidates));
      for (double c = std::ceil(*lo) - 2; c <= std::floor(*hi) + 2 && tries.size() < 64; ++c) {
        tries.push_back(c);
      }
      long best = -1;
      for (double c : tries) {
        const long v = FindPartners(res.left.labels, l.box, l.label, res.right.labels, r.label, -c,
                                    right_disparity, c)
                           .unexplained +
                       FindPartners(res.right.labels, r.box, r.label, res.left.labels, l.label, c,
                                    left_disparity, c)
                           .unexplained;
        // Ties go to the candidate nearest the centroid disparity.
        if (best < 0 || v < best ||
            (v == best &&
             std::abs(c - obj.disparity_centroid_px) < std::abs(d - obj.disparity_centroid_px))) {
          best = v;
          d = c;
        }
      }
    }
    Eigen::Vector2d visible_left = l.centroid;
    Partners vl, vr;
    for (int it = 0; it < o.visibility_iterations; ++it) {
      vl = FindPartners(res.left.labels, l.box, l.label, res.right.labels, r.label, -d,
                        right_disparity, d);
      vr = FindPartners(res.right.labels, r.box, r.label, res.left.labels, l.label, d,
                        left_disparity, d);
      if (vl.count < 16 || vr.count < 16) break;  // too little seen twice: keep what we have
      const double next = vl.sum_x / vl.count - vr.sum_x / vr.count;
      visible_left = {vl.sum_x / vl.count, vl.sum_y / vl.count};
      const bool settled = std::abs(next - d) < 1e-4;
      d = next;
      if (settled) break;
    }
    if (o.visibility_iterations == 0) d = obj.disparity_centroid_px;
    obj.disparity_mask_px = d;
    if (o.subpixel_band_px > 0) {
      double sigma = 0;
      obj.subpixel_refined = RefineShift(grey_l, grey_r, res.left.labels, res.right.labels, l,
                                         r.label, o.subpixel_band_px, d, sigma);
    }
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

    const std::string name = "object " + std::to_string(obj.id);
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
