#include "stereoplanes/match/detail.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/simd.h"

namespace stereoplanes::match {

void PixelCostOptions::Check() const {
  CheckOption(gradient_weight >= 0 && gradient_weight <= 1, "PixelCostOptions.gradient_weight",
              gradient_weight, "must be in [0, 1]");
  CheckOption(color_truncation > 0, "PixelCostOptions.color_truncation", color_truncation,
              "must be > 0");
  CheckOption(gradient_truncation > 0, "PixelCostOptions.gradient_truncation", gradient_truncation,
              "must be > 0");
}

void DetailOptions::Check() const {
  CheckOption(radius_px >= 1 && radius_px <= 7, "DetailOptions.radius_px", radius_px,
              "must be in [1, 7]");
  CheckOption(window_px >= 1 && window_px <= 15 && window_px % 2 == 1, "DetailOptions.window_px",
              window_px, "must be odd, in [1, 15]");
  cost.Check();
  CheckOption(p1 >= 0, "DetailOptions.p1", p1, "must be >= 0");
  CheckOption(p2 >= p1, "DetailOptions.p2", p2, "must be >= p1");
  CheckOption(offset_penalty >= 0, "DetailOptions.offset_penalty", offset_penalty, "must be >= 0");
  CheckOption(min_texture >= 0, "DetailOptions.min_texture", min_texture, "must be >= 0");
  CheckOption(min_improvement > 0, "DetailOptions.min_improvement", min_improvement, "must be > 0");
}

namespace {

// Each pixel's band of offsets is kLanes floats wide: lane j is the offset radius - j from the
// plane (the right image's sample moving right as j grows), lanes from 2 radius + 1 on are
// padding with a cost no path ever takes.
constexpr int kLanes = 16;
constexpr float kPadCost = 1e6f;
// Padding of the right image's rows, pixels each side: the band's samples and their neighbours.
constexpr int kPad = kLanes + 2;
constexpr int kMaxWindow = 15;  // DetailOptions::window_px's bound

struct CostParams {
  int w, n, rad;
  float wc, wg, tc, tg;
};

// (-Wpsabi: these functions are inlined within this file; no vector crosses an ABI boundary.)
#pragma GCC diagnostic ignored "-Wpsabi"
// A pixel's lanes as two vectors of 8 (GCC's vector extension: one AVX2 register each, or two
// SSE ones).
typedef float Half __attribute__((vector_size(8 * sizeof(float))));
struct Lanes {
  Half lo, hi;
};
inline Lanes Load(const float* p) {
  Lanes v;
  std::memcpy(&v.lo, p, sizeof v.lo);
  std::memcpy(&v.hi, p + 8, sizeof v.hi);
  return v;
}
inline void Store(float* p, const Lanes& v) {
  std::memcpy(p, &v.lo, sizeof v.lo);
  std::memcpy(p + 8, &v.hi, sizeof v.hi);
}
inline Half Min(Half a, Half b) { return a < b ? a : b; }
inline Lanes operator+(const Lanes& a, const Lanes& b) { return {a.lo + b.lo, a.hi + b.hi}; }

// The per-pixel costs of one row at each pixel's kLanes lanes. `rb`, `rg`, `rr`, `rgrad`: the
// right row's channels and gradient as floats, replicated kPad pixels past each end (index 0 is
// pixel -kPad).
SP_SIMD_CLONES void CostRow(const cv::Vec3b* lp, const float* glp, const float* rb, const float* rg,
                            const float* rr, const float* rgrad, const float* disparity,
                            const int* lab, const CostParams& q, float* out) {
  for (int x = 0; x < q.w; ++x) {
    float* c = out + static_cast<std::size_t>(x) * kLanes;
    if (lab[x] < 0) continue;
    // Lane j samples the right row at base + j.
    const float base = static_cast<float>(x) - disparity[x] - static_cast<float>(q.rad);
    const float fl = std::floor(base);
    const int x0 = static_cast<int>(
        std::clamp(fl, static_cast<float>(-kPad + 1), static_cast<float>(q.w - 1)));
    const float f = std::clamp(base - static_cast<float>(x0), 0.0f, 1.0f);
    const float lb = lp[x][0], lg = lp[x][1], lr = lp[x][2], lgr = glp[x];
    const int i0 = x0 + kPad;
    const Half fv = Half{} + f, gv = Half{} + (1 - f);
    auto lerp = [&](const float* p, int off) {
      Half a, b;
      std::memcpy(&a, p + i0 + off, sizeof a);
      std::memcpy(&b, p + i0 + off + 1, sizeof b);
      return gv * a + fv * b;
    };
    auto abs = [](Half v) { return v < 0 ? -v : v; };
    for (int half = 0; half < 2; ++half) {
      const int off = 8 * half;
      const Half ad = abs(lerp(rb, off) - lb) + abs(lerp(rg, off) - lg) + abs(lerp(rr, off) - lr);
      const Half gd = abs(lerp(rgrad, off) - lgr);
      const Half cost = q.wc * Min(ad, Half{} + q.tc) + q.wg * Min(gd, Half{} + q.tg);
      std::memcpy(c + off, &cost, sizeof cost);
    }
    // The padding lanes. (A pixel takes part only when its whole band lies inside the right
    // image, so no real lane samples outside it; the clamps above only keep the padding lanes'
    // reads within the padded row.)
    for (int j = q.n; j < kLanes; ++j) c[j] = kPadCost;
  }
}

// Sums of each pixel's costs over the pixels of its plane within `r` along the row, and their
// count.
SP_SIMD_CLONES void SumRow(const float* cost, const int* lab, int w, int r, float* sum,
                           int* count) {
  for (int x = 0; x < w; ++x) {
    count[x] = 0;
    if (lab[x] < 0) continue;
    Lanes acc = Lanes{Half{}, Half{}};
    int cnt = 0;
    for (int u = std::max(0, x - r); u <= std::min(w - 1, x + r); ++u) {
      if (lab[u] != lab[x]) continue;
      acc = acc + Load(cost + static_cast<std::size_t>(u) * kLanes);
      ++cnt;
    }
    Store(sum + static_cast<std::size_t>(x) * kLanes, acc);
    count[x] = cnt;
  }
}

// The window average of one row: for each pixel, the row sums of the rows [y0, y1] whose pixel in
// its column is of its plane, over their counts. `sums[v - y0]`, `counts[v - y0]`, `labs[v - y0]`:
// row v's sums, counts and labels.
SP_SIMD_CLONES void AverageRow(const float* const* sums, const int* const* counts,
                               const int* const* labs, int rows, const int* lab, int w,
                               float* out) {
  for (int x = 0; x < w; ++x) {
    if (lab[x] < 0) continue;
    const std::size_t i = static_cast<std::size_t>(x) * kLanes;
    Lanes acc = Lanes{Half{}, Half{}};
    int cnt = 0;
    for (int v = 0; v < rows; ++v) {
      if (labs[v][x] != lab[x]) continue;
      acc = acc + Load(sums[v] + i);
      cnt += counts[v][x];
    }
    const float inv = 1.0f / static_cast<float>(cnt);
    Store(out + i, Lanes{acc.lo * inv, acc.hi * inv});
  }
}

// One semi-global step: cost[j] + min(prev[j], prev[j +- 1] + p1, min(prev) + p2) - min(prev),
// with the lanes beyond either end taken as kPadCost (lane kLanes - 1 is itself padding).
inline Lanes PathStep(const Lanes& cost, const Lanes& prev, float p1, float p2) {
  const Half pad = Half{} + kPadCost;
  const Half down_lo = __builtin_shufflevector(pad, prev.lo, 7, 8, 9, 10, 11, 12, 13, 14);
  const Half down_hi = __builtin_shufflevector(prev.lo, prev.hi, 7, 8, 9, 10, 11, 12, 13, 14);
  const Half up_lo = __builtin_shufflevector(prev.lo, prev.hi, 1, 2, 3, 4, 5, 6, 7, 8);
  const Half up_hi = __builtin_shufflevector(prev.hi, pad, 1, 2, 3, 4, 5, 6, 7, 8);
  // min(prev) by halving, then broadcast.
  Half m = Min(prev.lo, prev.hi);
  m = Min(m, __builtin_shufflevector(m, m, 4, 5, 6, 7, 0, 1, 2, 3));
  m = Min(m, __builtin_shufflevector(m, m, 2, 3, 0, 1, 6, 7, 4, 5));
  m = Min(m, __builtin_shufflevector(m, m, 1, 0, 3, 2, 5, 4, 7, 6));
  const Half jump = m + p2;
  const Half v_lo = Min(Min(prev.lo, jump), Min(down_lo, up_lo) + p1);
  const Half v_hi = Min(Min(prev.hi, jump), Min(down_hi, up_hi) + p1);
  return {cost.lo + v_lo - m, cost.hi + v_hi - m};
}

// The two paths along a row: total = left-to-right + right-to-left. The two run in one loop,
// their chains of dependent steps side by side; `forward` and `backward` hold them.
SP_SIMD_CLONES void RowPaths(const float* agg, const int* lab, int w, float p1, float p2,
                             float* forward, float* backward, float* total) {
  Lanes pf{}, pb{};
  for (int i = 0; i < w; ++i) {
    const int xf = i, xb = w - 1 - i;
    if (lab[xf] >= 0) {
      const Lanes c = Load(agg + static_cast<std::size_t>(xf) * kLanes);
      pf = xf > 0 && lab[xf - 1] == lab[xf] ? PathStep(c, pf, p1, p2) : c;
      Store(forward + static_cast<std::size_t>(xf) * kLanes, pf);
    }
    if (lab[xb] >= 0) {
      const Lanes c = Load(agg + static_cast<std::size_t>(xb) * kLanes);
      pb = xb + 1 < w && lab[xb + 1] == lab[xb] ? PathStep(c, pb, p1, p2) : c;
      Store(backward + static_cast<std::size_t>(xb) * kLanes, pb);
    }
  }
  for (int x = 0; x < w; ++x) {
    if (lab[x] < 0) continue;
    const std::size_t i = static_cast<std::size_t>(x) * kLanes;
    Store(total + i, Load(forward + i) + Load(backward + i));
  }
}

// One row of a vertical path: cur from prev (the path's previous row, of labels prev_lab; null
// at the first row); total += cur.
SP_SIMD_CLONES void ColumnPathsRow(const float* agg, const int* lab, const int* prev_lab,
                                   const float* prev, int w, float p1, float p2, float* cur,
                                   float* total) {
  for (int x = 0; x < w; ++x) {
    if (lab[x] < 0) continue;
    const std::size_t i = static_cast<std::size_t>(x) * kLanes;
    const Lanes c = Load(agg + i);
    const Lanes v =
        prev_lab != nullptr && prev_lab[x] == lab[x] ? PathStep(c, Load(prev + i), p1, p2) : c;
    Store(cur + i, v);
    Store(total + i, Load(total + i) + v);
  }
}

// Each pixel's offset of least total plus the plane prior (the first of equal ones), refined by
// the parabola through its neighbours; kept where it lowers the window-averaged cost by `gain`
// and is not at the band's end (lanes 0 and 2 rad).
SP_SIMD_CLONES void SelectRow(const float* total, const float* agg, const int* lab,
                              const float* plane_d, int w, int rad, const Lanes& prior, float gain,
                              float* out_d, std::uint8_t* moved) {
  const int n = 2 * rad + 1;
  for (int x = 0; x < w; ++x) {
    if (lab[x] < 0) continue;
    const std::size_t i = static_cast<std::size_t>(x) * kLanes;
    const Lanes sv = Load(total + i) + prior;
    Half m = Min(sv.lo, sv.hi);
    m = Min(m, __builtin_shufflevector(m, m, 4, 5, 6, 7, 0, 1, 2, 3));
    m = Min(m, __builtin_shufflevector(m, m, 2, 3, 0, 1, 6, 7, 4, 5));
    m = Min(m, __builtin_shufflevector(m, m, 1, 0, 3, 2, 5, 4, 7, 6));
    float s[kLanes];
    Store(s, sv);
    int best = 0;
    while (best < n - 1 && s[best] != m[0]) ++best;
    if (best == 0 || best >= n - 1) continue;
    const float* a = agg + i;
    if (!(a[rad] - a[best] >= gain)) continue;
    const float den = s[best - 1] - 2 * s[best] + s[best + 1];
    // The parabola's minimum in lanes, best + t; lane j is the offset rad - j.
    const float t_lane = den > 1e-6f ? 0.5f * (s[best - 1] - s[best + 1]) / den : 0.0f;
    out_d[x] = plane_d[x] + static_cast<float>(rad - best) - t_lane;
    moved[x] = 255;
  }
}

// The horizontal gradient of an image's grey levels: central differences, one-sided at the ends.
void GradientX(const cv::Mat3b& bgr, cv::Mat1f& out) {
  cv::Mat1b grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  const int w = grey.cols;
  out.create(grey.size());
  for (int y = 0; y < grey.rows; ++y) {
    const std::uint8_t* g = grey[y];
    float* o = out[y];
    if (w < 2) {
      std::fill(o, o + w, 0.0f);
      continue;
    }
    o[0] = static_cast<float>(g[1]) - static_cast<float>(g[0]);
    for (int x = 1; x + 1 < w; ++x)
      o[x] = static_cast<float>(g[x + 1]) - static_cast<float>(g[x - 1]);
    o[w - 1] = static_cast<float>(g[w - 1]) - static_cast<float>(g[w - 2]);
  }
}

// Kept between calls: two cost volumes of kLanes floats a pixel (20 MB each at 640x480), whose
// fresh pages would cost more than the stage itself.
struct DetailScratch {
  std::vector<float> agg, total;
  std::vector<float> ring;      // the window's rows of row sums
  std::vector<int> ring_count;  // and of their counts
  std::vector<float> cost_row, path_a, path_b, path_row, path_row2;
  std::vector<float> right_planes;  // B, G, R, gradient of one padded right row
  cv::Mat1f grad_l, grad_r;         // the images' horizontal gradients
  cv::Mat1i lab;
  cv::Mat1f texture;
};

}  // namespace

DetailResult RefineAlongPlanes(const cv::Mat3b& left, const cv::Mat3b& right,
                               const cv::Mat1f& plane_disparity_px, const cv::Mat1i& plane_labels,
                               const DetailOptions& o) {
  o.Check();
  if (left.empty() || left.size() != right.size() || left.size() != plane_disparity_px.size() ||
      left.size() != plane_labels.size()) {
    ThrowBadInput(
        "RefineAlongPlanes: the images, disparity and labels must be non-empty and of one size");
  }
  const int w = left.cols, h = left.rows, rad = o.radius_px, n = 2 * rad + 1;
  const int r = o.window_px / 2, win = o.window_px;
  DetailResult res;
  res.disparity_px = plane_disparity_px.clone();
  res.moved = cv::Mat1b(left.size(), 0);
  if (!o.enabled) return res;
  // A pixel takes part where it has a plane and its whole band lies inside the right image (at
  // the left border the plane's own match may be outside it, and every offset that comes back
  // inside looks better).
  thread_local DetailScratch sc;
  cv::Mat1i& lab = sc.lab;
  lab.create(left.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float d = plane_disparity_px(y, x);
      const float lo = static_cast<float>(x) - d - static_cast<float>(rad);
      const float hi = static_cast<float>(x) - d + static_cast<float>(rad);
      lab(y, x) = plane_labels(y, x) >= 0 && lo >= 0 && hi <= static_cast<float>(w - 1)
                      ? plane_labels(y, x)
                      : -1;
    }
  }
  GradientX(left, sc.grad_l);
  GradientX(right, sc.grad_r);
  const cv::Mat1f& grad_l = sc.grad_l;
  const cv::Mat1f& grad_r = sc.grad_r;
  if (o.min_texture > 0) {
    cv::Mat1f& texture = sc.texture;
    texture = cv::abs(grad_l);
    cv::boxFilter(texture, texture, -1, cv::Size(win, win), cv::Point(-1, -1), true,
                  cv::BORDER_REPLICATE);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (static_cast<double>(texture(y, x)) < o.min_texture) lab(y, x) = -1;
      }
    }
  }
  CostParams q;
  q.w = w;
  q.n = n;
  q.rad = rad;
  q.wc = static_cast<float>(1 - o.cost.gradient_weight);
  q.wg = static_cast<float>(o.cost.gradient_weight);
  q.tc = static_cast<float>(o.cost.color_truncation);
  q.tg = static_cast<float>(o.cost.gradient_truncation);
  const float p1 = static_cast<float>(o.p1), p2 = static_cast<float>(o.p2);
  const std::size_t row_lanes = static_cast<std::size_t>(w) * kLanes;
  sc.agg.resize(row_lanes * h);
  sc.total.resize(row_lanes * h);
  sc.ring.resize(row_lanes * win);
  sc.ring_count.resize(static_cast<std::size_t>(w) * win);
  sc.cost_row.resize(row_lanes);
  // The path buffers: a pixel's lanes beside another's, and one pixel of padding lanes at each
  // end (PathStep reads one lane past each end of a pixel's).
  for (std::vector<float>* v : {&sc.path_a, &sc.path_b, &sc.path_row, &sc.path_row2}) {
    v->assign(row_lanes + 2 * kLanes, kPadCost);
  }
  const int padded = w + 2 * kPad;
  sc.right_planes.resize(static_cast<std::size_t>(4) * padded);
  // Sweep 1, down the image: each row's costs and their sums along the row (into the ring of the
  // window's rows); then, once the window below a row is in, that row's window average, its two
  // row paths and the downward path.
  float* prev_down = sc.path_a.data() + kLanes;
  float* cur_down = sc.path_b.data() + kLanes;
  for (int y = 0; y < h + r; ++y) {
    if (y < h) {
      float* rb = sc.right_planes.data();
      float* rg = rb + padded;
      float* rr = rg + padded;
      float* rgrad = rr + padded;
      for (int i = 0; i < padded; ++i) {
        const int x = std::clamp(i - kPad, 0, w - 1);
        rb[i] = right(y, x)[0];
        rg[i] = right(y, x)[1];
        rr[i] = right(y, x)[2];
        rgrad[i] = grad_r(y, x);
      }
      CostRow(left[y], grad_l[y], rb, rg, rr, rgrad, plane_disparity_px[y], lab[y], q,
              sc.cost_row.data());
      SumRow(sc.cost_row.data(), lab[y], w, r, sc.ring.data() + (y % win) * row_lanes,
             sc.ring_count.data() + static_cast<std::size_t>(y % win) * w);
    }
    const int yy = y - r;  // the row whose window is complete
    if (yy < 0) continue;
    float* agg = sc.agg.data() + yy * row_lanes;
    const int* l = lab[yy];
    const float* sums[kMaxWindow];
    const int* counts[kMaxWindow];
    const int* labs[kMaxWindow];
    int rows = 0;
    for (int v = std::max(0, yy - r); v <= std::min(h - 1, yy + r); ++v, ++rows) {
      sums[rows] = sc.ring.data() + (v % win) * row_lanes;
      counts[rows] = sc.ring_count.data() + static_cast<std::size_t>(v % win) * w;
      labs[rows] = lab[v];
    }
    AverageRow(sums, counts, labs, rows, l, w, agg);
    float* total = sc.total.data() + yy * row_lanes;
    RowPaths(agg, l, w, p1, p2, sc.path_row.data() + kLanes, sc.path_row2.data() + kLanes, total);
    ColumnPathsRow(agg, l, yy > 0 ? lab[yy - 1] : nullptr, prev_down, w, p1, p2, cur_down, total);
    std::swap(prev_down, cur_down);
  }
  // Sweep 2, up the image: the upward path completes each row's total; then each pixel's offset
  // of least total plus the plane prior, refined by the parabola through its neighbours, kept
  // where it lowers the window-averaged cost by min_improvement and is not at the band's end.
  const float lam = static_cast<float>(o.offset_penalty),
              gain = static_cast<float>(o.min_improvement);
  float* prev_up = sc.path_a.data() + kLanes;
  float* cur_up = sc.path_b.data() + kLanes;
  // The plane prior per lane; 0 on the padding lanes, whose totals are never the least.
  float prior[kLanes] = {};
  for (int j = 0; j < n; ++j) prior[j] = lam * static_cast<float>(std::abs(rad - j));
  const Lanes prior_lanes = Load(prior);
  for (int y = h - 1; y >= 0; --y) {
    const float* agg = sc.agg.data() + y * row_lanes;
    float* total = sc.total.data() + y * row_lanes;
    ColumnPathsRow(agg, lab[y], y + 1 < h ? lab[y + 1] : nullptr, prev_up, w, p1, p2, cur_up,
                   total);
    std::swap(prev_up, cur_up);
    SelectRow(total, agg, lab[y], plane_disparity_px[y], w, rad, prior_lanes, gain,
              res.disparity_px[y], res.moved[y]);
  }
  res.moved_pixels = cv::countNonZero(res.moved);
  return res;
}

void PlaneChoiceOptions::Check() const {
  CheckOption(max_confidence > 0 && max_confidence <= 1, "PlaneChoiceOptions.max_confidence",
              max_confidence, "must be in (0, 1]");
  CheckOption(window_px >= 1 && window_px <= 15 && window_px % 2 == 1,
              "PlaneChoiceOptions.window_px", window_px, "must be odd, in [1, 15]");
  CheckOption(min_improvement > 0, "PlaneChoiceOptions.min_improvement", min_improvement,
              "must be > 0");
  cost.Check();
}

cv::Mat1i ChoosePlanePerPixel(const cv::Mat3b& left, const cv::Mat3b& right,
                              const cv::Mat1i& region_labels, const cv::Mat1i& plane_labels,
                              const std::vector<DisparityPlane>& planes,
                              const std::vector<double>& confidence, const PlaneChoiceOptions& o) {
  o.Check();
  if (left.empty() || left.size() != right.size() || left.size() != plane_labels.size() ||
      left.size() != region_labels.size() || planes.size() != confidence.size()) {
    ThrowBadInput(
        "ChoosePlanePerPixel: the images and labels must be non-empty and of one size, and the "
        "planes as many as their confidences");
  }
  const int w = left.cols, h = left.rows, np = static_cast<int>(planes.size());
  cv::Mat1i chosen = plane_labels.clone();
  if (!o.enabled || np == 0) return chosen;
  // Each region's bounding box, its plane, and the planes of the pixels 4-adjacent to it.
  int nr = 0;
  for (int v : region_labels) {
    if (v < 0) ThrowBadInput("ChoosePlanePerPixel: a negative region label");
    nr = std::max(nr, v + 1);
  }
  std::vector<cv::Rect> box(nr);
  std::vector<int> plane_of(nr, -1);
  std::vector<std::vector<int>> candidates(nr);
  auto link = [&](int region, int plane) {
    if (plane < 0 || plane == plane_of[region]) return;
    std::vector<int>& c = candidates[region];
    if (std::find(c.begin(), c.end(), plane) == c.end()) c.push_back(plane);
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int k = region_labels(y, x), l = plane_labels(y, x);
      if (l >= np) ThrowBadInput("ChoosePlanePerPixel: a label beyond the planes");
      box[k] |= cv::Rect(x, y, 1, 1);
      if (l >= 0) plane_of[k] = l;  // the region's plane (its pixels that have depth)
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int k = region_labels(y, x);
      if (x + 1 < w && region_labels(y, x + 1) != k) {
        link(k, plane_labels(y, x + 1));
        link(region_labels(y, x + 1), plane_labels(y, x));
      }
      if (y + 1 < h && region_labels(y + 1, x) != k) {
        link(k, plane_labels(y + 1, x));
        link(region_labels(y + 1, x), plane_labels(y, x));
      }
    }
  }
  for (auto& c : candidates) std::sort(c.begin(), c.end());  // a fixed order: ties to the first
  cv::Mat1f gl, gr;
  GradientX(left, gl);
  GradientX(right, gr);
  const float wc = static_cast<float>(1 - o.cost.gradient_weight);
  const float wg = static_cast<float>(o.cost.gradient_weight);
  const float tc = static_cast<float>(o.cost.color_truncation);
  const float tg = static_cast<float>(o.cost.gradient_truncation);
  const float cmax = wc * tc + wg * tg;
  const int r = o.window_px / 2;
  // The window-averaged cost over `roi` with every pixel under plane p, computed where `need`
  // (the region's pixels and their windows; 0 elsewhere, which no needed average reads).
  auto costs = [&](const DisparityPlane& p, const cv::Rect& roi, const cv::Mat1b& need) {
    cv::Mat1f c(roi.size(), 0.0f);
    for (int y = roi.y; y < roi.y + roi.height; ++y) {
      const cv::Vec3b* lp = left[y];
      const cv::Vec3b* rp = right[y];
      const std::uint8_t* nd = need[y - roi.y];
      float* out = c[y - roi.y];
      for (int x = roi.x; x < roi.x + roi.width; ++x) {
        if (!nd[x - roi.x]) continue;
        const double xr = x - p.At(x, y);
        if (!(xr >= 0) || xr > w - 1) {
          out[x - roi.x] = cmax;
          continue;
        }
        const int x0 = std::min(static_cast<int>(xr), w - 2 < 0 ? 0 : w - 2);
        const int x1 = std::min(x0 + 1, w - 1);
        const float f = static_cast<float>(xr - x0);
        float ad = 0;
        for (int ch = 0; ch < 3; ++ch) {
          ad += std::abs(static_cast<float>(lp[x][ch]) - ((1 - f) * rp[x0][ch] + f * rp[x1][ch]));
        }
        const float g = (1 - f) * gr(y, x0) + f * gr(y, x1);
        out[x - roi.x] = wc * std::min(ad, tc) + wg * std::min(std::abs(gl(y, x) - g), tg);
      }
    }
    cv::boxFilter(c, c, -1, cv::Size(o.window_px, o.window_px), cv::Point(-1, -1), true,
                  cv::BORDER_REPLICATE);
    return c;
  };
  const cv::Rect image(0, 0, w, h);
  const float gain = static_cast<float>(o.min_improvement);
  for (int k = 0; k < nr; ++k) {
    const int i = plane_of[k];
    if (i < 0 || box[k].empty() || !(confidence[i] < o.max_confidence) || candidates[k].empty()) {
      continue;
    }
    const cv::Rect roi =
        (box[k] + cv::Point(-r, -r) + cv::Size(2 * r, 2 * r)) & image;  // the windows around
    cv::Mat1b need = region_labels(roi) == k;
    cv::dilate(need, need, cv::Mat(o.window_px, o.window_px, CV_8U, cv::Scalar(1)));
    const cv::Mat1f own = costs(planes[i], roi, need);
    cv::Mat1f best = own.clone();
    cv::Mat1i pick(roi.size(), i);
    for (int j : candidates[k]) {
      const cv::Mat1f cj = costs(planes[j], roi, need);
      for (int y = 0; y < roi.height; ++y) {
        for (int x = 0; x < roi.width; ++x) {
          if (region_labels(y + roi.y, x + roi.x) != k) continue;
          if (cj(y, x) < best(y, x)) {
            best(y, x) = cj(y, x);
            pick(y, x) = j;
          }
        }
      }
    }
    for (int y = 0; y < roi.height; ++y) {
      for (int x = 0; x < roi.width; ++x) {
        if (region_labels(y + roi.y, x + roi.x) != k || plane_labels(y + roi.y, x + roi.x) != i ||
            pick(y, x) == i) {
          continue;
        }
        // Not where its own plane's window reaches past the right image's ends: there the own
        // cost is unknown (as in the detail).
        const double xr = x + roi.x - planes[i].At(x + roi.x, y + roi.y);
        if (!(xr - r >= 0) || xr + r > w - 1) continue;
        if (own(y, x) - best(y, x) >= gain) chosen(y + roi.y, x + roi.x) = pick(y, x);
      }
    }
  }
  return chosen;
}

}  // namespace stereoplanes::match
