#include "stereoplanes/match/match.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::match {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// SAD curve of a set of pixels (offsets from p) of `from` against `to` over [d0, d1], the match
// of x being x - sign * d: cost[d - d0] = mean colour SAD per compared pixel, +inf where fewer
// than half the pixels compare. Offsets outside, disparities inside: each offset adds to the
// contiguous range of disparities whose match stays in the image, with no per-pixel bounds test.
void SadCurve(const cv::Mat3b& from, const cv::Mat3b& to, cv::Point p,
              const std::vector<cv::Point>& offsets, int d0, int d1, int sign,
              std::vector<double>& cost, std::vector<int>& sums, std::vector<int>& counts) {
  const int nd = d1 - d0 + 1, w = from.cols;
  sums.assign(nd, 0);
  counts.assign(nd, 0);
  for (const cv::Point& o : offsets) {
    const int x = p.x + o.x, y = p.y + o.y;
    if (x < 0 || x >= w) continue;
    const uchar* f = from.ptr<uchar>(y) + 3 * x;
    const uchar* t = to.ptr<uchar>(y);
    const int lo = sign > 0 ? std::max(d0, x - w + 1) : std::max(d0, -x);
    const int hi = sign > 0 ? std::min(d1, x) : std::min(d1, w - 1 - x);
    for (int d = lo; d <= hi; ++d) {
      const uchar* q = t + 3 * (x - sign * d);
      sums[d - d0] += std::abs(f[0] - q[0]) + std::abs(f[1] - q[1]) + std::abs(f[2] - q[2]);
      ++counts[d - d0];
    }
  }
  cost.assign(nd, kInf);
  const int need = static_cast<int>(offsets.size());
  for (int k = 0; k < nd; ++k) {
    if (counts[k] > 0 && 2 * counts[k] >= need) cost[k] = sums[k] / (3.0 * counts[k]);
  }
}

struct Best {
  int index = -1;
  double cost = kInf, second = kInf;
};

// Best and second-best minimum, the second at least 2 steps from the best.
Best FindBest(const std::vector<double>& c) {
  Best b;
  for (int i = 0; i < static_cast<int>(c.size()); ++i) {
    if (c[i] < b.cost) {
      b.cost = c[i];
      b.index = i;
    }
  }
  for (int i = 0; i < static_cast<int>(c.size()); ++i) {
    if (std::abs(i - b.index) >= 2) b.second = std::min(b.second, c[i]);
  }
  return b;
}

// Offset of the vertex of the parabola through three equally spaced costs around a minimum, in
// steps, in [-0.5, 0.5]; 0 when they do not curve upwards.
double ParabolaVertex(double cm, double c0, double cp) {
  const double denom = cm - 2 * c0 + cp;
  return denom > 1e-9 ? std::clamp(0.5 * (cm - cp) / denom, -0.5, 0.5) : 0.0;
}

// The natural window of region r at point p (eq. 3): the region's pixels within a square of
// about a third of its smaller side, dilated across its boundary; offsets from p.
void NaturalWindow(const cv::Mat1i& labels, const cv::Rect& box, int r, cv::Point p,
                   const MatchOptions& o, const cv::Mat& kernel, std::vector<cv::Point>& offsets) {
  int m = std::min(box.width, box.height) / 3;
  m = std::clamp(m | 1, o.window_min_px, o.window_max_px);
  const int h = m / 2;
  const cv::Rect win = cv::Rect(p.x - h, p.y - h, m, m) & cv::Rect(0, 0, labels.cols, labels.rows);
  cv::Mat1b mask(win.size());
  for (int y = 0; y < win.height; ++y) {
    for (int x = 0; x < win.width; ++x) mask(y, x) = labels(win.y + y, win.x + x) == r ? 255 : 0;
  }
  if (o.mask_dilation_px > 0) cv::dilate(mask, mask, kernel);
  offsets.clear();
  for (int y = 0; y < win.height; ++y) {
    for (int x = 0; x < win.width; ++x) {
      if (mask(y, x)) offsets.emplace_back(win.x + x - p.x, win.y + y - p.y);
    }
  }
}

// Mean colour SAD of the window at p under a slanted disparity d + a ox + b oy (bilinear along
// the row of the right image); +inf when fewer than half the offsets compare.
double SlantedSad(const cv::Mat3b& left, const cv::Mat3b& right, cv::Point p,
                  const std::vector<cv::Point>& offsets, double d, double a, double b) {
  double sum = 0;
  int count = 0;
  const int w = left.cols;
  for (const cv::Point& o : offsets) {
    const int x = p.x + o.x, y = p.y + o.y;
    if (x < 0 || x >= w) continue;
    const double xr = x - (d + a * o.x + b * o.y);
    const int x0 = static_cast<int>(std::floor(xr));
    if (x0 < 0 || x0 + 1 >= w) continue;
    const double t = xr - x0;
    const uchar* f = left.ptr<uchar>(y) + 3 * x;
    const uchar* q0 = right.ptr<uchar>(y) + 3 * x0;
    for (int c = 0; c < 3; ++c) sum += std::abs((1 - t) * q0[c] + t * q0[c + 3] - f[c]);
    ++count;
  }
  if (count == 0 || 2 * count < static_cast<int>(offsets.size())) return kInf;
  return sum / (3.0 * count);
}

}  // namespace

void MatchOptions::Check() const {
  CheckOption(max_disparity_px > min_disparity_px, "MatchOptions.max_disparity_px",
              max_disparity_px, "must be > min_disparity_px");
  CheckOption(max_disparity_px - min_disparity_px <= 4096, "MatchOptions.max_disparity_px",
              max_disparity_px, "the search range must be at most 4096 px");
  CheckOption(window_min_px >= 3 && window_min_px % 2 == 1, "MatchOptions.window_min_px",
              window_min_px, "must be odd and >= 3");
  CheckOption(window_max_px >= window_min_px && window_max_px % 2 == 1 && window_max_px <= 63,
              "MatchOptions.window_max_px", window_max_px, "must be odd, in [window_min_px, 63]");
  CheckOption(mask_dilation_px >= 0 && mask_dilation_px <= 5, "MatchOptions.mask_dilation_px",
              mask_dilation_px, "must be in [0, 5]");
  CheckOption(max_confidence_ratio > 0 && max_confidence_ratio <= 1,
              "MatchOptions.max_confidence_ratio", max_confidence_ratio, "must be in (0, 1]");
  CheckOption(cross_check_tolerance_px >= 0, "MatchOptions.cross_check_tolerance_px",
              cross_check_tolerance_px, "must be >= 0");
  CheckOption(ground_max_mean_sad > 0, "MatchOptions.ground_max_mean_sad", ground_max_mean_sad,
              "must be > 0");
  CheckOption(min_ground_fraction >= 0 && min_ground_fraction <= 1,
              "MatchOptions.min_ground_fraction", min_ground_fraction, "must be in [0, 1]");
  CheckOption(rematch_radius_px > 0, "MatchOptions.rematch_radius_px", rematch_radius_px,
              "must be > 0");
  CheckOption(rematch_step_px > 0 && rematch_step_px <= rematch_radius_px,
              "MatchOptions.rematch_step_px", rematch_step_px, "must be in (0, rematch_radius_px]");
  CheckOption(gain_max_edge_contrast >= 0, "MatchOptions.gain_max_edge_contrast",
              gain_max_edge_contrast, "must be >= 0");
  CheckOption(gain_min_pixels >= 10, "MatchOptions.gain_min_pixels", gain_min_pixels,
              "must be >= 10");
  CheckOption(gain_huber_grey > 0, "MatchOptions.gain_huber_grey", gain_huber_grey, "must be > 0");
  CheckOption(ground_sample_step_px >= 1, "MatchOptions.ground_sample_step_px",
              ground_sample_step_px, "must be >= 1");
}

double RegionPlaneCost(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                       int region, const DisparityPlane& plane, int step) {
  const cv::Rect box = seg.regions[region].bbox;
  double sum = 0;
  long n = 0;
  for (int y = box.y; y < box.y + box.height; y += step) {
    const int* lab = seg.labels[y];
    for (int x = box.x; x < box.x + box.width; x += step) {
      if (lab[x] != region) continue;
      const double xr = x - plane.At(x, y);
      const int x0 = static_cast<int>(std::floor(xr));
      if (x0 < 0 || x0 + 1 >= right.cols) continue;
      const double t = xr - x0;
      const cv::Vec3b& a = right(y, x0);
      const cv::Vec3b& b = right(y, x0 + 1);
      const cv::Vec3b& l = left(y, x);
      for (int c = 0; c < 3; ++c) sum += std::abs((1 - t) * a[c] + t * b[c] - l[c]);
      ++n;
    }
  }
  return n ? sum / (3.0 * static_cast<double>(n)) : kInf;
}

GroundMatch MatchGround(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                        const boundary::Boundaries& bnd, const DisparityPlane& ground,
                        const MatchOptions& o) {
  o.Check();
  const int n = static_cast<int>(seg.regions.size());
  GroundMatch g;
  g.is_ground.assign(n, false);
  g.mean_sad.assign(n, kInf);
  for (int r = 0; r < n; ++r) {
    // Only regions (almost) entirely below the horizon, where the ground disparity is positive,
    // can be ground; their interest points off the border decide where the region is.
    int below = 0, total = 0;
    for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) {
      const auto& p = bnd.points[i];
      if (p.on_border) continue;
      ++total;
      below += ground.At(p.px.x, p.px.y) > 0;
    }
    if (total == 0 || below < o.min_ground_fraction * total) continue;
    g.mean_sad[r] = RegionPlaneCost(left, right, seg, r, ground, o.ground_sample_step_px);
    g.is_ground[r] = g.mean_sad[r] <= o.ground_max_mean_sad;
  }
  return g;
}

std::vector<PointMatch> MatchPoints(const cv::Mat3b& left, const cv::Mat3b& right,
                                    const Segmentation& seg, const boundary::Boundaries& bnd,
                                    const std::vector<bool>& skip, const MatchOptions& o) {
  o.Check();
  std::vector<PointMatch> out(bnd.points.size());
  const cv::Mat1i& labels = seg.labels;
  const int d0 = o.min_disparity_px, d1 = o.max_disparity_px;
  cv::parallel_for_(cv::Range(0, static_cast<int>(seg.regions.size())), [&](const cv::Range& rr) {
    std::vector<double> cost, back;
    std::vector<int> sums, counts;
    std::vector<cv::Point> offsets;
    for (int r = rr.start; r < rr.end; ++r) {
      if (!skip.empty() && skip[r]) continue;
      // The natural window grows with the region (eq. 3): about a third of its smaller side.
      const cv::Rect box = seg.regions[r].bbox;
      const cv::Mat kernel = cv::getStructuringElement(
          cv::MORPH_RECT, cv::Size(2 * o.mask_dilation_px + 1, 2 * o.mask_dilation_px + 1));
      for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) {
        const boundary::InterestPoint& ip = bnd.points[i];
        PointMatch& pm = out[i];
        pm.point = i;
        const cv::Point p = ip.px;
        NaturalWindow(labels, box, r, p, o, kernel, offsets);
        if (offsets.size() < 5) continue;
        SadCurve(left, right, p, offsets, d0, d1, +1, cost, sums, counts);
        const Best b = FindBest(cost);
        if (b.index < 0) continue;
        const double d_int = d0 + b.index;
        // Sub-pixel: the vertex of the parabola through the minimum and its neighbours.
        double sub = 0;
        if (b.index > 0 && b.index + 1 < static_cast<int>(cost.size()) &&
            std::isfinite(cost[b.index - 1]) && std::isfinite(cost[b.index + 1])) {
          sub = ParabolaVertex(cost[b.index - 1], cost[b.index], cost[b.index + 1]);
        }
        pm.disparity_px = d_int + sub;
        pm.confidence = std::isfinite(b.second) && b.second > 0 ? b.cost / b.second : 1.0;
        // Cross-check: the right patch at x - d searched back into the left image.
        const cv::Point pr(p.x - static_cast<int>(d_int), p.y);
        SadCurve(right, left, pr, offsets, d0, d1, -1, back, sums, counts);
        const Best bb = FindBest(back);
        const bool consistent =
            bb.index >= 0 && std::abs(bb.index - b.index) <= o.cross_check_tolerance_px;
        pm.reliable = consistent && pm.confidence <= o.max_confidence_ratio && !ip.on_border;
      }
    }
  });
  return out;
}

}  // namespace stereoplanes::match

namespace stereoplanes::match {

std::vector<PointMatch> RematchAlongPlanes(const cv::Mat3b& left, const cv::Mat3b& right,
                                           const Segmentation& seg, const boundary::Boundaries& bnd,
                                           const std::vector<std::optional<DisparityPlane>>& plane,
                                           const MatchOptions& o) {
  o.Check();
  SP_CHECK(plane.size() == seg.regions.size());
  std::vector<PointMatch> out(bnd.points.size());
  const int steps = static_cast<int>(std::ceil(o.rematch_radius_px / o.rematch_step_px));
  cv::parallel_for_(cv::Range(0, static_cast<int>(seg.regions.size())), [&](const cv::Range& rr) {
    std::vector<cv::Point> offsets;
    std::vector<double> cost(2 * steps + 1);
    const cv::Mat kernel = cv::getStructuringElement(
        cv::MORPH_RECT, cv::Size(2 * o.mask_dilation_px + 1, 2 * o.mask_dilation_px + 1));
    for (int r = rr.start; r < rr.end; ++r) {
      if (!plane[r]) continue;
      const DisparityPlane& pl = *plane[r];
      for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) {
        const boundary::InterestPoint& ip = bnd.points[i];
        PointMatch& pm = out[i];
        pm.point = i;
        if (ip.on_border) continue;
        NaturalWindow(seg.labels, seg.regions[r].bbox, r, ip.px, o, kernel, offsets);
        if (offsets.size() < 5) continue;
        const double d0 = pl.At(ip.px.x, ip.px.y);
        int best = -1;
        for (int k = 0; k <= 2 * steps; ++k) {
          cost[k] = SlantedSad(left, right, ip.px, offsets, d0 + (k - steps) * o.rematch_step_px,
                               pl.a, pl.b);
          if (std::isfinite(cost[k]) && (best < 0 || cost[k] < cost[best])) best = k;
        }
        // A minimum at the end of the searched interval is not a match near the plane (an
        // occluder's edge, or a plane too far off): the point stays unmatched.
        if (best <= 0 || best >= 2 * steps || !std::isfinite(cost[best - 1]) ||
            !std::isfinite(cost[best + 1])) {
          continue;
        }
        const double c0 = cost[best];
        const double sub = ParabolaVertex(cost[best - 1], c0, cost[best + 1]);
        pm.disparity_px = d0 + (best - steps + sub) * o.rematch_step_px;
        // Confidence against the worst end of the interval: how distinct the minimum is.
        const double far = std::max(cost.front(), cost.back());
        pm.confidence = far > 0 && std::isfinite(far) ? c0 / far : 1.0;
        pm.reliable = pm.confidence <= o.max_confidence_ratio;
      }
    }
  });
  return out;
}

}  // namespace stereoplanes::match

namespace stereoplanes::match {

GainBias EstimateGainBias(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                          const std::vector<bool>& is_ground, const DisparityPlane& ground,
                          const MatchOptions& mo) {
  mo.Check();
  SP_CHECK(left.size() == right.size());
  const int step = mo.ground_sample_step_px;
  std::vector<std::array<double, 6>> pairs;  // left B G R, right B G R
  const int w = left.cols, h = left.rows;
  for (int y = 1; y + 1 < h; y += step) {
    for (int x = 1; x + 1 < w; x += step) {
      const int l = seg.labels(y, x);
      if (l < 0 || l >= static_cast<int>(is_ground.size()) || !is_ground[l]) continue;
      // Away from colour edges: the 4 neighbours within gain_max_edge_contrast.
      const cv::Vec3b& c = left(y, x);
      bool flat = true;
      for (const cv::Point o :
           {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
        const cv::Vec3b& q = left(y + o.y, x + o.x);
        flat &= std::abs(c[0] - q[0]) + std::abs(c[1] - q[1]) + std::abs(c[2] - q[2]) <=
                mo.gain_max_edge_contrast;
      }
      if (!flat) continue;
      const double xr = x - ground.At(x, y);
      const int x0 = static_cast<int>(std::floor(xr));
      if (x0 < 0 || x0 + 1 >= w) continue;
      const double t = xr - x0;
      const cv::Vec3b& a = right(y, x0);
      const cv::Vec3b& b = right(y, x0 + 1);
      pairs.push_back({double(c[0]), double(c[1]), double(c[2]), (1 - t) * a[0] + t * b[0],
                       (1 - t) * a[1] + t * b[1], (1 - t) * a[2] + t * b[2]});
    }
  }
  GainBias gb;
  if (static_cast<int>(pairs.size()) < mo.gain_min_pixels) return gb;
  for (int ch = 0; ch < 3; ++ch) {
    double lo = 255, hi = 0;
    for (const auto& p : pairs) lo = std::min(lo, p[ch]), hi = std::max(hi, p[ch]);
    if (hi - lo < 10) return GainBias{};
    double g = 1, o = 0;
    for (int it = 0; it < 8; ++it) {
      double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (const auto& p : pairs) {
        const double r = p[3 + ch] - (g * p[ch] + o);
        const double wt =
            std::abs(r) <= mo.gain_huber_grey ? 1.0 : mo.gain_huber_grey / std::abs(r);
        sw += wt;
        sx += wt * p[ch];
        sy += wt * p[3 + ch];
        sxx += wt * p[ch] * p[ch];
        sxy += wt * p[ch] * p[3 + ch];
      }
      const double den = sw * sxx - sx * sx;
      if (!(den > 1e-9)) return GainBias{};
      g = (sw * sxy - sx * sy) / den;
      o = (sy - g * sx) / sw;
    }
    if (!(g > 0.5 && g < 2.0)) return GainBias{};
    gb.gain[ch] = g;
    gb.bias[ch] = o;
  }
  gb.pixels = static_cast<long>(pairs.size());
  return gb;
}

cv::Mat3b CompensateGainBias(const cv::Mat3b& right, const GainBias& gb) {
  uchar lut[3][256];
  for (int c = 0; c < 3; ++c) {
    const double g = gb.gain[c] > 1e-3 ? gb.gain[c] : 1.0;
    for (int v = 0; v < 256; ++v) {
      lut[c][v] = cv::saturate_cast<uchar>(std::lround((v - gb.bias[c]) / g));
    }
  }
  cv::Mat3b out(right.size());
  for (int y = 0; y < right.rows; ++y) {
    const uchar* r = right.ptr<uchar>(y);
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < 3 * right.cols; x += 3) {
      o[x] = lut[0][r[x]];
      o[x + 1] = lut[1][r[x + 1]];
      o[x + 2] = lut[2][r[x + 2]];
    }
  }
  return out;
}

}  // namespace stereoplanes::match
