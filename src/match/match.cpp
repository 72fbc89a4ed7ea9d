#include "stereoplanes/match/match.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/simd.h"

namespace stereoplanes::match {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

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

// The same from the equiangular line fit: the V whose two arms, of opposite slopes, pass through
// the minimum and the higher neighbour on one side and the lower one on the other.
double EquiangularVertex(double cm, double c0, double cp) {
  const double denom = 2 * (std::max(cm, cp) - c0);
  return denom > 1e-9 ? std::clamp((cm - cp) / denom, -0.5, 0.5) : 0.0;
}

// The natural window of a region at a point (eq. 3) as runs of pixels, row by row, in image
// coordinates: the region's pixels within a square of about a third of its smaller side, dilated
// across the region boundary by mask_dilation_px (a square kernel; pixels outside the square do
// not dilate into it).
struct Run {
  int y, x0, x1;  // inclusive
};
struct Window {
  std::vector<Run> runs;
  int pixels = 0;
};

void NaturalWindow(const cv::Mat1i& labels, const cv::Rect& box, int r, cv::Point p,
                   const MatchOptions& o, Window& win) {
  int m = std::min(box.width, box.height) / 3;
  m = std::clamp(m | 1, o.window_min_px, o.window_max_px);  // <= 63: a row fits in 64 bits
  const int h = m / 2;
  const cv::Rect sq = cv::Rect(p.x - h, p.y - h, m, m) & cv::Rect(0, 0, labels.cols, labels.rows);
  win.runs.clear();
  win.pixels = 0;
  if (sq.empty()) return;
  const std::uint64_t full = sq.width == 64 ? ~0ull : (1ull << sq.width) - 1;
  std::array<std::uint64_t, 64> row{}, dil{};
  for (int y = 0; y < sq.height; ++y) {
    const int* lab = labels[sq.y + y] + sq.x;
    std::uint64_t bits = 0;
    for (int x = 0; x < sq.width; ++x) bits |= static_cast<std::uint64_t>(lab[x] == r) << x;
    for (int k = 0; k < o.mask_dilation_px; ++k) bits |= ((bits << 1) | (bits >> 1)) & full;
    row[y] = bits;
  }
  const int dr = o.mask_dilation_px;
  for (int y = 0; y < sq.height; ++y) {
    std::uint64_t bits = 0;
    for (int k = std::max(0, y - dr); k <= std::min(sq.height - 1, y + dr); ++k) bits |= row[k];
    dil[y] = bits;
  }
  for (int y = 0; y < sq.height; ++y) {
    std::uint64_t bits = dil[y];
    int x = 0;
    while (bits) {
      const int skip = std::countr_zero(bits);
      x += skip;
      bits >>= skip;
      const int len = std::countr_one(bits);
      win.runs.push_back({sq.y + y, sq.x + x, sq.x + x + len - 1});
      win.pixels += len;
      x += len;
      bits = len == 64 ? 0 : bits >> len;
    }
  }
}

// The pixels of each image row that some window reads, as one bit per pixel (rows of
// `words` 64-bit words): the cost rows below are built only there.
struct RowCover {
  int words = 0;
  std::vector<std::uint64_t> bits;

  void Reset(int w, int h) {
    words = (w + 63) / 64;
    bits.assign(static_cast<std::size_t>(words) * h, 0);
  }
  void Add(int y, int x0, int x1) {  // [x0, x1], inside the row
    std::uint64_t* row = bits.data() + static_cast<std::size_t>(y) * words;
    for (int wd = x0 >> 6; wd <= x1 >> 6; ++wd) {
      const int lo = std::max(x0 - 64 * wd, 0), hi = std::min(x1 - 64 * wd, 63);
      const std::uint64_t upto = hi == 63 ? ~0ull : (1ull << (hi + 1)) - 1;
      row[wd] |= upto & ~((1ull << lo) - 1);
    }
  }
  // Calls f(s, e) for each maximal interval [s, e] of set bits of row y, left to right.
  template <typename F>
  void ForEachInterval(int y, int w, F&& f) const {
    const std::uint64_t* row = bits.data() + static_cast<std::size_t>(y) * words;
    int x = 0;
    while (x < w) {
      // The next set bit at or after x.
      int wd = x >> 6;
      std::uint64_t v = row[wd] & (~0ull << (x & 63));
      while (!v && ++wd < words) v = row[wd];
      if (!v) return;
      const int s = 64 * wd + std::countr_zero(v);
      // The next clear bit after s.
      wd = s >> 6;
      v = ~row[wd] & (~0ull << (s & 63));
      while (!v && ++wd < words) v = ~row[wd];
      const int e = std::min(v ? 64 * wd + std::countr_zero(v) : 64 * words, w) - 1;
      f(s, e);
      x = e + 1;
    }
  }
};

// Colour SAD of one image row against the other's, as prefix sums along the row per disparity,
// in one of two orientations:
//   forward (left-referenced): P(x, k) = sum over x' <= x of |left(x') - right(x' - d)|,
//   backward (right-referenced): P(x, k) = sum over x' <= x of |right(x') - left(x' + d)|,
// 3 channels, d = d0 + k, 0 for the x' whose match leaves the image; the entries of one x are
// contiguous in k, so a window row's sums for every disparity are one vector difference. The
// sums run over the intervals of set pixels of the row's cover only, each restarting from an
// entry 0 written just before it: a window row inside an interval is still the difference of
// two entries. uint16 with wrap-around: that difference is exact while the window row's sum
// stays under 2^16 (63 px x 765). Rows are built on demand into a ring of `rows` slots, so points
// visited by increasing y build each image row once.
class RowCostCache {
 public:
  RowCostCache(const cv::Mat3b& left, const cv::Mat3b& right, int d0, int d1, int rows)
      : left_(left),
        right_(right),
        w_(left.cols),
        d0_(d0),
        nd_(d1 - d0 + 1),
        rows_(rows),
        tag_(rows, -1),
        buf_(static_cast<std::size_t>(rows) * w_ * nd_),
        planes_(3 * w_) {}

  static std::size_t Bytes(int w, int d0, int d1, int rows) {
    return static_cast<std::size_t>(rows) * w * (d1 - d0 + 1) * sizeof(std::uint16_t);
  }
  int nd() const { return nd_; }
  bool backward() const { return backward_; }

  // Starts over in the given orientation and cover (kept by the caller while rows are read).
  void Reset(bool backward, const RowCover* cover) {
    backward_ = backward;
    cover_ = cover;
    std::fill(tag_.begin(), tag_.end(), -1);
  }

  const std::uint16_t* Row(int y) {
    const int slot = y % rows_;
    std::uint16_t* out = buf_.data() + static_cast<std::size_t>(slot) * w_ * nd_;
    if (tag_[slot] != y) {
      Build(y, out);
      tag_[slot] = y;
    }
    return out;
  }

 private:
  void Build(int y, std::uint16_t* out) {
    // The other image's row, planar, read forward in d: right(x - d) is rev[w - 1 - x + d]
    // (the right row reversed) when forward, left(x + d) is planes[x + d] when backward.
    const uchar* ref = (backward_ ? right_ : left_).ptr<uchar>(y);
    const uchar* other = (backward_ ? left_ : right_).ptr<uchar>(y);
    for (int j = 0; j < w_; ++j) {
      const uchar* q = other + 3 * (backward_ ? j : w_ - 1 - j);
      planes_[j] = q[0], planes_[w_ + j] = q[1], planes_[2 * w_ + j] = q[2];
    }
    cover_->ForEachInterval(y, w_, [&](int s, int e) {
      if (s > 0) std::fill_n(out + static_cast<std::size_t>(s - 1) * nd_, nd_, 0);
      BuildInterval(ref, s, e, out);
    });
  }

  SP_SIMD_CLONES void BuildInterval(const uchar* ref, int s, int e, std::uint16_t* out) {
    const uchar* pb = planes_.data();
    const uchar* pg = pb + w_;
    const uchar* pr = pg + w_;
    for (int x = s; x <= e; ++x) {
      std::uint16_t* cur = out + static_cast<std::size_t>(x) * nd_;
      const std::uint16_t* prv = x > 0 ? cur - nd_ : nullptr;
      // d valid (the match inside the image) for k in [klo, khi]; the planar index of
      // disparity d0 + k is j0 + k.
      int klo, khi, j0;
      if (backward_) {  // 0 <= x + d <= w - 1
        klo = std::clamp(-x - d0_, 0, nd_);
        khi = std::clamp(w_ - 1 - x - d0_, -1, nd_ - 1);
        j0 = x + d0_;
      } else {  // 0 <= x - d <= w - 1
        klo = std::clamp(x - w_ + 1 - d0_, 0, nd_);
        khi = std::clamp(x - d0_, -1, nd_ - 1);
        j0 = w_ - 1 - x + d0_;
      }
      for (int k = 0; k < klo; ++k) cur[k] = prv ? prv[k] : 0;
      for (int k = std::max(khi + 1, klo); k < nd_; ++k) cur[k] = prv ? prv[k] : 0;
      if (khi < klo) continue;
      const int lb = ref[3 * x], lg = ref[3 * x + 1], lr = ref[3 * x + 2];
      // The pointers start at klo so that none points outside the arrays.
      const int j = j0 + klo, n = khi - klo + 1;
      const uchar* qb = pb + j;
      const uchar* qg = pg + j;
      const uchar* qr = pr + j;
      std::uint16_t* c = cur + klo;
      if (prv) {
        const std::uint16_t* pv = prv + klo;
        for (int i = 0; i < n; ++i) {
          c[i] = static_cast<std::uint16_t>(pv[i] + std::abs(lb - qb[i]) + std::abs(lg - qg[i]) +
                                            std::abs(lr - qr[i]));
        }
      } else {
        for (int i = 0; i < n; ++i) {
          c[i] = static_cast<std::uint16_t>(std::abs(lb - qb[i]) + std::abs(lg - qg[i]) +
                                            std::abs(lr - qr[i]));
        }
      }
    }
  }

  const cv::Mat3b& left_;
  const cv::Mat3b& right_;
  int w_, d0_, nd_, rows_;
  bool backward_ = false;
  const RowCover* cover_ = nullptr;
  std::vector<int> tag_;
  std::vector<std::uint16_t> buf_;
  std::vector<uchar> planes_;
};

// Mean colour SAD per compared pixel and channel over [d0, d1] (cost[k] for d = d0 + k), +inf
// where fewer than half the window's pixels compare. The cache's orientation decides:
//   forward: the window in the left image at disparity d matches x - d in the right;
//   backward: the window shifted by -shift (in the right image) matches x + d in the left.
// The cache's cover must hold the (shifted) window's pixels.
SP_SIMD_CLONES void CostCurve(RowCostCache& cache, const Window& win, int w, int d0, int shift,
                              std::vector<double>& cost, std::vector<int>& sums,
                              std::vector<int>& counts) {
  const int nd = cache.nd();
  const bool backward = cache.backward();
  sums.assign(nd, 0);
  counts.assign(nd, 0);
  int everywhere = 0;  // pixels that compare at every disparity
  for (const Run& run : win.runs) {
    // The run in the row's own image: [a, b]; entries whose match leaves the other image are 0.
    const int a = backward ? std::max(run.x0 - shift, 0) : run.x0;
    const int b = backward ? std::min(run.x1 - shift, w - 1) : run.x1;
    if (a > b) continue;
    const std::uint16_t* row = cache.Row(run.y);
    const std::uint16_t* pb = row + static_cast<std::size_t>(b) * nd;
    if (a > 0) {
      const std::uint16_t* pa = row + static_cast<std::size_t>(a - 1) * nd;
      for (int k = 0; k < nd; ++k) sums[k] += static_cast<std::uint16_t>(pb[k] - pa[k]);
    } else {
      for (int k = 0; k < nd; ++k) sums[k] += pb[k];
    }
    // The pixels of [a, b] whose match at d stays in the image: x - d in [0, w - 1] forward,
    // x + d backward; all of them at every disparity for most runs, counted once.
    const int d1 = d0 + nd - 1;
    if (backward ? (a + d0 >= 0 && b + d1 <= w - 1) : (a >= d1 && b <= w - 1 + d0)) {
      everywhere += b - a + 1;
    } else if (backward) {
      for (int k = 0; k < nd; ++k) {
        const int d = d0 + k;
        counts[k] += std::max(std::min(b, w - 1 - d) - std::max(a, -d) + 1, 0);
      }
    } else {
      for (int k = 0; k < nd; ++k) {
        const int d = d0 + k;
        counts[k] += std::max(std::min(b, w - 1 + d) - std::max(a, d) + 1, 0);
      }
    }
  }
  for (int k = 0; k < nd; ++k) counts[k] += everywhere;
  // Two branch-free loops (both vectorise): the quotients everywhere, then +inf where too few
  // pixels compare.
  cost.resize(nd);
  const int need = win.pixels;
  const int* __restrict cn = counts.data();
  const int* __restrict sm = sums.data();
  double* __restrict out = cost.data();
  for (int k = 0; k < nd; ++k) {
    const int c = cn[k];
    out[k] = static_cast<double>(sm[k]) / (3.0 * static_cast<double>(c + (c == 0)));
  }
  for (int k = 0; k < nd; ++k) {
    const int c = cn[k];
    if (!((c > 0) & (2 * c >= need))) out[k] = kInf;
  }
}

// Mean colour SAD of the window at p under the slanted disparities d_k + a ox + b oy, d_k = first
// + k step for k < n (bilinear along the row of the right image), all in one pass over the
// window; +inf where fewer than half its pixels compare.
SP_SIMD_CLONES void SlantedCurve(const cv::Mat3b& left, const cv::Mat3b& right, cv::Point p,
                                 const Window& win, double first, double step, double a, double b,
                                 std::vector<double>& cost, std::vector<double>& sums,
                                 std::vector<int>& counts) {
  const int n = static_cast<int>(cost.size());
  sums.assign(n, 0.0);
  counts.assign(n, 0);
  const float w1 = static_cast<float>(left.cols - 1);
  const float dx = static_cast<float>(1 - a);  // xr's step along a run
  for (const Run& run : win.runs) {
    const int oy = run.y - p.y;
    const uchar* lrow = left.ptr<uchar>(run.y);
    const uchar* rrow = right.ptr<uchar>(run.y);
    for (int k = 0; k < n; ++k) {
      // xr = x - (d_k + a ox + b oy) steps by 1 - a along the run.
      const double xr0 = run.x0 - (first + k * step + a * (run.x0 - p.x) + b * oy);
      float sum = 0;
      int count = 0;
      for (int x = run.x0; x <= run.x1; ++x) {
        const float xr = static_cast<float>(xr0) + static_cast<float>(x - run.x0) * dx;
        if (!(xr >= 0 && xr < w1)) continue;
        const int x0 = static_cast<int>(xr);
        const float t = xr - static_cast<float>(x0);
        const uchar* f = lrow + 3 * x;
        const uchar* q = rrow + 3 * x0;
        for (int c = 0; c < 3; ++c) {
          sum += std::abs(static_cast<float>(q[c]) + t * static_cast<float>(q[c + 3] - q[c]) -
                          static_cast<float>(f[c]));
        }
        ++count;
      }
      sums[k] += static_cast<double>(sum);
      counts[k] += count;
    }
  }
  for (int k = 0; k < n; ++k) {
    cost[k] = counts[k] > 0 && 2 * counts[k] >= win.pixels ? sums[k] / (3.0 * counts[k]) : kInf;
  }
}

// The right image as float planes (B, G, R), each row padded with zeros so that 8-wide reads
// starting anywhere in [0, w - 1] stay inside it.
class PlanarImage {
 public:
  static constexpr int kPad = 16;
  explicit PlanarImage(const cv::Mat3b& img)
      : stride_(img.cols + kPad), data_(static_cast<std::size_t>(3) * img.rows * stride_, 0.f) {
    for (int y = 0; y < img.rows; ++y) {
      const uchar* q = img.ptr<uchar>(y);
      float* b = data_.data() + static_cast<std::size_t>(3) * y * stride_;
      for (int x = 0; x < img.cols; ++x) {
        b[x] = q[3 * x];
        b[stride_ + x] = q[3 * x + 1];
        b[2 * stride_ + x] = q[3 * x + 2];
      }
    }
  }
  const float* Row(int y, int c) const {
    return data_.data() + (static_cast<std::size_t>(3) * y + c) * stride_;
  }

 private:
  int stride_;
  std::vector<float> data_;
};

// SlantedCurve for a step of 1 / phases px (phases <= 4) and at most 8 candidates per phase:
// the candidates k = j phases + phase sample the right row at xr - j, so each phase's bilinear
// weight is shared by its candidates, whose samples are adjacent pixels — 8 of them in one
// vector per channel. The sums run in the same order as SlantedCurve's (per run, by x, channels
// in order); the sample positions equal its to within a float rounding.
constexpr int kLanes = 8;
SP_SIMD_CLONES void SlantedCurvePhased(const cv::Mat3b& left, const PlanarImage& right, cv::Point p,
                                       const Window& win, double first, int phases, double a,
                                       double b, std::vector<double>& cost,
                                       std::vector<double>& sums, std::vector<int>& counts) {
  const int n = static_cast<int>(cost.size());
  const double step = 1.0 / phases;
  sums.assign(n, 0.0);
  counts.assign(n, 0);
  const float w1 = static_cast<float>(left.cols - 1);
  const float dx = static_cast<float>(1 - a);
  // Phases with candidates (all of them unless n < phases), and each one's candidates.
  const int used = std::min(phases, n);
  int lanes[4];
  for (int f = 0; f < used; ++f) lanes[f] = (n - 1 - f) / phases + 1;
  alignas(32) float acc[4][kLanes];
  for (const Run& run : win.runs) {
    const int oy = run.y - p.y;
    const uchar* lrow = left.ptr<uchar>(run.y);
    const float* rc[3] = {right.Row(run.y, 0), right.Row(run.y, 1), right.Row(run.y, 2)};
    float xr0[4];
    int all[4] = {0, 0, 0, 0};  // pixels at which every candidate of the phase compares
    for (int f = 0; f < used; ++f) {
      xr0[f] = static_cast<float>(run.x0 - (first + f * step + a * (run.x0 - p.x) + b * oy));
      for (int q = 0; q < kLanes; ++q) acc[f][q] = 0.f;
    }
    for (int x = run.x0; x <= run.x1; ++x) {
      const float lb = lrow[3 * x], lg = lrow[3 * x + 1], lr = lrow[3 * x + 2];
      for (int f = 0; f < used; ++f) {
        const int nj = lanes[f];
        // Lane q samples xr - (nj - 1 - q): candidate k = (nj - 1 - q) phases + f.
        const float xr = xr0[f] + static_cast<float>(x - run.x0) * dx;
        float* ac = acc[f];
        if (xr < w1 && xr - static_cast<float>(nj - 1) >= 0) {
          const int i = static_cast<int>(xr);
          const float t = xr - static_cast<float>(i);
          const int base = i - (nj - 1);
          const float* r0 = rc[0] + base;
          const float* r1 = rc[1] + base;
          const float* r2 = rc[2] + base;
          for (int q = 0; q < kLanes; ++q) {
            float s = ac[q];
            s += std::abs(r0[q] + t * (r0[q + 1] - r0[q]) - lb);
            s += std::abs(r1[q] + t * (r1[q + 1] - r1[q]) - lg);
            s += std::abs(r2[q] + t * (r2[q + 1] - r2[q]) - lr);
            ac[q] = s;
          }
          ++all[f];
        } else {
          const float lc[3] = {lb, lg, lr};
          for (int j = 0; j < nj; ++j) {
            const float xj = xr - static_cast<float>(j);
            if (!(xj >= 0 && xj < w1)) continue;
            const int i = static_cast<int>(xj);
            const float t = xj - static_cast<float>(i);
            float s = ac[nj - 1 - j];
            for (int c = 0; c < 3; ++c)
              s += std::abs(rc[c][i] + t * (rc[c][i + 1] - rc[c][i]) - lc[c]);
            ac[nj - 1 - j] = s;
            ++counts[j * phases + f];
          }
        }
      }
    }
    for (int f = 0; f < used; ++f) {
      for (int j = 0; j < lanes[f]; ++j) {
        const int k = j * phases + f;
        sums[k] += static_cast<double>(acc[f][lanes[f] - 1 - j]);
        counts[k] += all[f];
      }
    }
  }
  for (int k = 0; k < n; ++k) {
    cost[k] = counts[k] > 0 && 2 * counts[k] >= win.pixels ? sums[k] / (3.0 * counts[k]) : kInf;
  }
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
  CheckOption(cost_cache_mib >= 0, "MatchOptions.cost_cache_mib", cost_cache_mib, "must be >= 0");
  CheckOption(ground_sample_step_px >= 1, "MatchOptions.ground_sample_step_px",
              ground_sample_step_px, "must be >= 1");
  CheckOption(gain_planes_sample_step_px >= 1, "MatchOptions.gain_planes_sample_step_px",
              gain_planes_sample_step_px, "must be >= 1");
}

namespace {

// Mean colour SAD per pixel and channel of `region` under `plane` (bilinear in the right image),
// sampled with `step`, without the pixels for which skip(y, x_right, disparity) is true.
template <class Skip>
double PlaneCostWithout(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                        int region, const DisparityPlane& plane, int step, Skip skip) {
  const cv::Rect box = seg.regions[region].bbox;
  double sum = 0;
  long n = 0;
  for (int y = box.y; y < box.y + box.height; y += step) {
    const int* lab = seg.labels[y];
    for (int x = box.x; x < box.x + box.width; x += step) {
      if (lab[x] != region) continue;
      const double d = plane.At(x, y);
      const double xr = x - d;
      if (skip(x, y, xr, d)) continue;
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

}  // namespace

std::vector<double> HorizontalTexture(const cv::Mat3b& left, const Segmentation& seg) {
  SP_CHECK(left.size() == seg.labels.size());
  const std::size_t n = seg.regions.size();
  std::vector<long> sum(n, 0), count(n, 0);
  for (int y = 0; y < left.rows; ++y) {
    const int* lab = seg.labels[y];
    const cv::Vec3b* row = left[y];
    for (int x = 1; x + 1 < left.cols; ++x) {
      const int l = lab[x];
      if (l < 0 || lab[x - 1] != l || lab[x + 1] != l) continue;
      const cv::Vec3b &a = row[x - 1], &b = row[x + 1];
      sum[l] += std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]);
      ++count[l];
    }
  }
  std::vector<double> out(n, 0);
  for (std::size_t r = 0; r < n; ++r) {
    if (count[r] > 0) out[r] = 0.5 * static_cast<double>(sum[r]) / static_cast<double>(count[r]);
  }
  return out;
}

double RegionPlaneCost(const cv::Mat3b& left, const cv::Mat3b& right, const Segmentation& seg,
                       int region, const DisparityPlane& plane, int step) {
  return PlaneCostWithout(left, right, seg, region, plane, step,
                          [](int, int, double, double) { return false; });
}

RightSpan RightImageSpan(const Segmentation& seg, const std::vector<int>& regions,
                         const DisparityPlane& plane) {
  RightSpan s;
  s.plane = plane;
  s.lo.assign(seg.labels.rows, kInf);
  s.hi.assign(seg.labels.rows, -kInf);
  for (int r : regions) {
    const cv::Rect b = seg.regions[r].bbox;
    for (int y = b.y; y < b.y + b.height; ++y) {
      const int* lab = seg.labels[y];
      for (int x = b.x; x < b.x + b.width; ++x) {
        if (lab[x] != r) continue;
        const double xr = x - plane.At(x, y);
        s.lo[y] = std::min(s.lo[y], xr);
        s.hi[y] = std::max(s.hi[y], xr);
      }
    }
  }
  return s;
}

double RegionPlaneCostNotOccluded(const cv::Mat3b& left, const cv::Mat3b& right,
                                  const Segmentation& seg, int region, const DisparityPlane& plane,
                                  const RightSpan& occluder, int step) {
  SP_CHECK(static_cast<int>(occluder.lo.size()) == seg.labels.rows);
  // Behind the occluder in the right view: within its span there, and the occluder nearer.
  return PlaneCostWithout(
      left, right, seg, region, plane, step, [&](int x, int y, double xr, double d) {
        return xr >= occluder.lo[y] - 1 && xr <= occluder.hi[y] + 1 && occluder.plane.At(x, y) > d;
      });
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
  const int d0 = o.min_disparity_px, d1 = o.max_disparity_px, w = left.cols;
  // The points to match, by image row: the cost rows their windows read are built once.
  std::vector<std::pair<int, int>> todo;  // (point, region)
  for (int r = 0; r < static_cast<int>(seg.regions.size()); ++r) {
    if (!skip.empty() && skip[r]) continue;
    for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) todo.emplace_back(i, r);
  }
  std::stable_sort(todo.begin(), todo.end(), [&](const auto& a, const auto& b) {
    return bnd.points[a.first].px.y < bnd.points[b.first].px.y;
  });
  // A ring holding a window's rows; fewer rows (rebuilt more often, same result) when the
  // search range and image width make that too large.
  const std::size_t row_bytes = RowCostCache::Bytes(w, d0, d1, 1);
  const int ring = static_cast<int>(std::clamp<std::size_t>(
      (static_cast<std::size_t>(o.cost_cache_mib) << 20) / std::max<std::size_t>(row_bytes, 1), 1,
      o.window_max_px + 1));
  const int chunks = std::max(1, std::min(cv::getNumThreads(), static_cast<int>(todo.size())));
  cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& cr) {
    std::vector<double> cost, back;
    std::vector<int> sums, counts;
    Window win;
    // The chunk's windows, all of them, kept for the cross-check's pass.
    std::vector<Run> runs;
    std::vector<std::size_t> first_run;
    RowCover cover;
    for (int c = cr.start; c < cr.end; ++c) {
      RowCostCache cache(left, right, d0, d1, ring);
      const std::size_t begin = todo.size() * c / chunks, end = todo.size() * (c + 1) / chunks;
      // The natural window grows with the region (eq. 3): about a third of its smaller side.
      runs.clear();
      first_run.assign(1, 0);
      cover.Reset(w, left.rows);
      for (std::size_t t = begin; t < end; ++t) {
        const auto [i, r] = todo[t];
        NaturalWindow(seg.labels, seg.regions[r].bbox, r, bnd.points[i].px, o, win);
        if (win.pixels >= 5) {
          for (const Run& run : win.runs) cover.Add(run.y, run.x0, run.x1);
          runs.insert(runs.end(), win.runs.begin(), win.runs.end());
        }
        first_run.push_back(runs.size());
      }
      const auto window = [&](std::size_t t) {
        const std::size_t k = t - begin;
        win.runs.assign(runs.begin() + static_cast<std::ptrdiff_t>(first_run[k]),
                        runs.begin() + static_cast<std::ptrdiff_t>(first_run[k + 1]));
        win.pixels = 0;
        for (const Run& run : win.runs) win.pixels += run.x1 - run.x0 + 1;
      };
      // The left windows searched along the right image.
      cache.Reset(false, &cover);
      std::vector<int> best(end - begin, -1);  // the match's disparity index, to cross-check
      for (std::size_t t = begin; t < end; ++t) {
        const auto [i, r] = todo[t];
        const boundary::InterestPoint& ip = bnd.points[i];
        PointMatch& pm = out[i];
        pm.point = i;
        window(t);
        if (win.pixels < 5) continue;
        CostCurve(cache, win, w, d0, 0, cost, sums, counts);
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
        // Cross-checked below only when the match would otherwise be reliable: the others are
        // not, whatever it says.
        if (pm.confidence > o.max_confidence_ratio || ip.on_border) continue;
        best[t - begin] = b.index;
      }
      // Cross-check: the right patch at x - d searched back into the left image.
      cover.Reset(w, left.rows);
      for (std::size_t t = begin; t < end; ++t) {
        if (best[t - begin] < 0) continue;
        const int shift = d0 + best[t - begin];
        for (std::size_t k = first_run[t - begin]; k < first_run[t - begin + 1]; ++k) {
          const int a = std::max(runs[k].x0 - shift, 0), b = std::min(runs[k].x1 - shift, w - 1);
          if (a <= b) cover.Add(runs[k].y, a, b);
        }
      }
      cache.Reset(true, &cover);
      for (std::size_t t = begin; t < end; ++t) {
        if (best[t - begin] < 0) continue;
        window(t);
        CostCurve(cache, win, w, d0, d0 + best[t - begin], back, sums, counts);
        const Best bb = FindBest(back);
        out[todo[t].first].reliable =
            bb.index >= 0 && std::abs(bb.index - best[t - begin]) <= o.cross_check_tolerance_px;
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
  // A step of 1 / phases px with few enough candidates takes the vectorised curve.
  const int phases = static_cast<int>(std::lround(1.0 / o.rematch_step_px));
  const bool phased = phases >= 1 && phases <= 4 &&
                      std::abs(phases * o.rematch_step_px - 1.0) < 1e-12 &&
                      2 * steps + 1 <= kLanes * phases;
  const std::optional<PlanarImage> planar =
      phased ? std::optional<PlanarImage>(std::in_place, right) : std::nullopt;
  cv::parallel_for_(cv::Range(0, static_cast<int>(seg.regions.size())), [&](const cv::Range& rr) {
    Window win;
    std::vector<double> cost(2 * steps + 1), sums;
    std::vector<int> counts;
    for (int r = rr.start; r < rr.end; ++r) {
      if (!plane[r]) continue;
      const DisparityPlane& pl = *plane[r];
      for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) {
        const boundary::InterestPoint& ip = bnd.points[i];
        PointMatch& pm = out[i];
        pm.point = i;
        if (ip.on_border) continue;
        NaturalWindow(seg.labels, seg.regions[r].bbox, r, ip.px, o, win);
        if (win.pixels < 5) continue;
        const double d0 = pl.At(ip.px.x, ip.px.y);
        if (planar) {
          SlantedCurvePhased(left, *planar, ip.px, win, d0 - steps * o.rematch_step_px, phases,
                             pl.a, pl.b, cost, sums, counts);
        } else {
          SlantedCurve(left, right, ip.px, win, d0 - steps * o.rematch_step_px, o.rematch_step_px,
                       pl.a, pl.b, cost, sums, counts);
        }
        int best = -1;
        for (int k = 0; k <= 2 * steps; ++k) {
          if (std::isfinite(cost[k]) && (best < 0 || cost[k] < cost[best])) best = k;
        }
        // A minimum at the end of the searched interval is not a match near the plane (an
        // occluder's edge, or a plane too far off): the point stays unmatched.
        if (best <= 0 || best >= 2 * steps || !std::isfinite(cost[best - 1]) ||
            !std::isfinite(cost[best + 1])) {
          continue;
        }
        const double c0 = cost[best];
        const double sub = o.rematch_equiangular
                               ? EquiangularVertex(cost[best - 1], c0, cost[best + 1])
                               : ParabolaVertex(cost[best - 1], c0, cost[best + 1]);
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
  SP_CHECK(is_ground.size() <= seg.regions.size());
  std::vector<std::optional<DisparityPlane>> plane(seg.regions.size());
  for (std::size_t r = 0; r < is_ground.size(); ++r) {
    if (is_ground[r]) plane[r] = ground;
  }
  return EstimateGainBiasUnderPlanes(left, right, seg, plane, mo.ground_sample_step_px, mo);
}

GainBias EstimateGainBiasUnderPlanes(const cv::Mat3b& left, const cv::Mat3b& right,
                                     const Segmentation& seg,
                                     const std::vector<std::optional<DisparityPlane>>& plane,
                                     int step, const MatchOptions& mo) {
  mo.Check();
  SP_CHECK(left.size() == right.size());
  SP_CHECK(plane.size() == seg.regions.size());
  SP_CHECK(step >= 1);
  std::vector<std::array<double, 6>> pairs;  // left B G R, right B G R
  double noise_share = 0;                    // of the right samples' noise: (1 - t)^2 + t^2
  const int w = left.cols, h = left.rows;
  for (int y = 1; y + 1 < h; y += step) {
    for (int x = 1; x + 1 < w; x += step) {
      const int l = seg.labels(y, x);
      if (l < 0 || l >= static_cast<int>(plane.size()) || !plane[l]) continue;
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
      const double xr = x - plane[l]->At(x, y);
      const int x0 = static_cast<int>(std::floor(xr));
      if (x0 < 0 || x0 + 1 >= w) continue;
      const double t = xr - x0;
      const cv::Vec3b& a = right(y, x0);
      const cv::Vec3b& b = right(y, x0 + 1);
      pairs.push_back({double(c[0]), double(c[1]), double(c[2]), (1 - t) * a[0] + t * b[0],
                       (1 - t) * a[1] + t * b[1], (1 - t) * a[2] + t * b[2]});
      noise_share += (1 - t) * (1 - t) + t * t;
    }
  }
  GainBias gb;
  if (static_cast<int>(pairs.size()) < mo.gain_min_pixels) return gb;
  noise_share /= static_cast<double>(pairs.size());
  for (int ch = 0; ch < 3; ++ch) {
    double lo = 255, hi = 0;
    for (const auto& p : pairs) lo = std::min(lo, p[ch]), hi = std::max(hi, p[ch]);
    if (hi - lo < 10) return GainBias{};
    // Both images are noisy: a least-squares line of right on left would flatten the gain by
    // var(left) / (var(left) + noise^2) (1.02 for 1.03 on the synthetic floor). Deming's line is
    // not biased that way: equal noise in both cameras, the right one's reduced by the bilinear
    // interpolation to noise_share of its variance (and scaled by the gain).
    double g = 1, o = 0;
    std::vector<double> wts(pairs.size());  // Huber weights of the current line
    for (int it = 0; it < 8; ++it) {
      double sw = 0, sx = 0, sy = 0;
      for (std::size_t i = 0; i < pairs.size(); ++i) {
        const auto& p = pairs[i];
        const double r = p[3 + ch] - (g * p[ch] + o);
        wts[i] = std::abs(r) <= mo.gain_huber_grey ? 1.0 : mo.gain_huber_grey / std::abs(r);
        sw += wts[i];
        sx += wts[i] * p[ch];
        sy += wts[i] * p[3 + ch];
      }
      const double mx = sx / sw, my = sy / sw;
      double cxx = 0, cyy = 0, cxy = 0;
      for (std::size_t i = 0; i < pairs.size(); ++i) {
        const double dx = pairs[i][ch] - mx, dy = pairs[i][3 + ch] - my;
        cxx += wts[i] * dx * dx;
        cyy += wts[i] * dy * dy;
        cxy += wts[i] * dx * dy;
      }
      if (!(std::abs(cxy) > 1e-9)) return GainBias{};
      const double delta = noise_share * g * g;  // right noise variance / left noise variance
      const double e = cyy - delta * cxx;
      g = (e + std::sqrt(e * e + 4 * delta * cxy * cxy)) / (2 * cxy);
      o = my - g * mx;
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
