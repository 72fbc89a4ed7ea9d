#include "stereoplanes/patches/range_planes.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/simd.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

namespace stereoplanes::patches {

void RangePlanesOptions::Check() const {
  CheckOption(cell_px >= 4 && cell_px <= 64, "RangePlanesOptions.cell_px", cell_px,
              "must be in [4, 64]");
  CheckOption(min_cell_valid > 0 && min_cell_valid <= 1, "RangePlanesOptions.min_cell_valid",
              min_cell_valid, "must be in (0, 1]");
  CheckOption(std::isfinite(noise_abs_m) && noise_abs_m > 0, "RangePlanesOptions.noise_abs_m",
              noise_abs_m, "must be > 0");
  CheckOption(std::isfinite(noise_quad_per_m) && noise_quad_per_m >= 0,
              "RangePlanesOptions.noise_quad_per_m", noise_quad_per_m, "must be >= 0");
  CheckOption(std::isfinite(cell_rms_factor) && cell_rms_factor > 0,
              "RangePlanesOptions.cell_rms_factor", cell_rms_factor, "must be > 0");
  CheckOption(std::isfinite(grow_rms_factor) && grow_rms_factor > 0,
              "RangePlanesOptions.grow_rms_factor", grow_rms_factor, "must be > 0");
  CheckOption(max_incidence_deg > 0 && max_incidence_deg < 90,
              "RangePlanesOptions.max_incidence_deg", max_incidence_deg, "must be in (0, 90)");
  CheckOption(std::isfinite(speckle_factor) && speckle_factor >= 0,
              "RangePlanesOptions.speckle_factor", speckle_factor, "must be >= 0");
  CheckOption(grow_angle_deg > 0 && grow_angle_deg < 90, "RangePlanesOptions.grow_angle_deg",
              grow_angle_deg, "must be in (0, 90)");
  CheckOption(merge_angle_deg > 0 && merge_angle_deg < 90, "RangePlanesOptions.merge_angle_deg",
              merge_angle_deg, "must be in (0, 90)");
  CheckOption(std::isfinite(merge_max_extra) && merge_max_extra >= 0,
              "RangePlanesOptions.merge_max_extra", merge_max_extra, "must be >= 0");
  CheckOption(min_plane_cells >= 1, "RangePlanesOptions.min_plane_cells", min_plane_cells,
              "must be >= 1");
  CheckOption(min_own_share >= 0 && min_own_share <= 1, "RangePlanesOptions.min_own_share",
              min_own_share, "must be in [0, 1]");
  CheckOption(std::isfinite(inlier_factor) && inlier_factor > 0, "RangePlanesOptions.inlier_factor",
              inlier_factor, "must be > 0");
  CheckOption(min_plane_inliers >= 3, "RangePlanesOptions.min_plane_inliers", min_plane_inliers,
              "must be >= 3");
}

namespace {

// Moment sums of one cell (or one plane's inliers), kept flat for the pixel passes: the point
// count and the sums of each point weighted by its inverse noise variance w = 1 / sigma(z)^2, so
// that fits are weighted least squares and a mean squared distance over the weights compares
// with the harmonic mean variance n / sum(w) (a chi-square test).
struct Sums {
  double n = 0, w = 0, x = 0, y = 0, z = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;

  void AddArray(const double* v) {
    n += v[0], w += v[1], x += v[2], y += v[3], z += v[4];
    xx += v[5], xy += v[6], xz += v[7], yy += v[8], yz += v[9], zz += v[10];
  }
  void Add(const Sums& o) {
    n += o.n, w += o.w, x += o.x, y += o.y, z += o.z;
    xx += o.xx, xy += o.xy, xz += o.xz, yy += o.yy, yz += o.yz, zz += o.zz;
  }
  PlaneMoments Moments() const {
    Eigen::Matrix3d outer;
    outer << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    return PlaneMoments::FromSums(static_cast<long>(n), w, {x, y, z}, outer);
  }
  double MeanSigma2() const { return w > 0 ? n / w : 0; }
};

struct Region {
  Sums sums;
  Plane plane;
  int cells = 0;
  int refit_at = 2;  // cell count at which the plane is next refitted
};

// The pixel kernel: the moment sums of a rectangle of pixels, with or without a plane's band.
// Four lanes of partial sums (lane = column mod 4 from the rectangle's left edge, a column left
// over past the last full group of four in lane 0), reduced as (l0 + l1) + (l2 + l3); the AVX2
// path and the portable one do the same operations in the same order (multiplies and adds, no
// fused multiply-add), so the sums, and every result, are the same on any x86-64.
struct KernelArgs {
  const cv::Mat1f* depth;
  const double* rx;  // per column
  const double* ry;  // per row
  int u0, u1, v0, v1;
  double a, b;  // sigma(z) = a + b z^2
  // kBand: only the points whose depth is within band_f sigma of the plane's along their ray
  // count; labels get plane_label, the other ranged pixels outlier_label, the pixels without
  // range hole_label. kLabel: the pixels labelled plane_label count.
  const Plane* plane = nullptr;
  double band_f = 0;
  int plane_label = -1, outlier_label = -1, hole_label = -1;
  cv::Mat1i* labels = nullptr;
  bool simd = true;
};

constexpr int kSums = 11;  // n, w, then w x, w y, w z, w xx, w xy, w xz, w yy, w yz, w zz

// kAll: every ranged pixel counts. kBand: those within the band of k.plane (depth along the
// ray), and the labels are written. kLabel: those whose label (read) is k.plane_label.
enum class Mode { kAll, kBand, kLabel };

// One pixel into lane j of acc, the portable way.
template <Mode kMode>
inline void AddPixel(const KernelArgs& k, const float* row, int* lrow, double ry, int u, int j,
                     double (*acc)[4]) {
  const float zf = row[u];
  const bool ranged = zf > 0 && zf <= FLT_MAX;
  double z = ranged ? static_cast<double>(zf) : 0.0;
  double x = k.rx[u] * z, y = ry * z;
  double t = k.b * z;
  t = t * z;
  t = k.a + t;
  bool in = ranged;
  if constexpr (kMode == Mode::kLabel) {
    in = ranged && lrow[u] == k.plane_label;
    if (!in) x = y = z = 0;
  }
  if constexpr (kMode == Mode::kBand) {
    double dist = k.plane->normal.x() * x;
    dist = dist + k.plane->normal.y() * y;
    dist = dist + k.plane->normal.z() * z;
    dist = dist + k.plane->offset_m;
    // The residual along the ray (the sensor's axial noise): n.p + d = (n.r)(z - z_plane).
    double nr = k.plane->normal.x() * k.rx[u];
    nr = nr + k.plane->normal.y() * ry;
    nr = nr + k.plane->normal.z();
    in = ranged && std::abs(dist) <= (k.band_f * t) * std::abs(nr);
    lrow[u] = ranged ? (in ? k.plane_label : k.outlier_label) : k.hole_label;
    if (!in) x = y = z = 0;
  }
  const double m = in ? 1.0 : 0.0;
  const double mw = in ? 1.0 / (t * t) : 0.0;
  const double wx = mw * x, wy = mw * y, wz = mw * z;
  acc[0][j] += m, acc[1][j] += mw, acc[2][j] += wx, acc[3][j] += wy, acc[4][j] += wz;
  acc[5][j] += wx * x, acc[6][j] += wx * y, acc[7][j] += wx * z;
  acc[8][j] += wy * y, acc[9][j] += wy * z, acc[10][j] += wz * z;
}

template <Mode kMode>
void KernelPortable(const KernelArgs& k, double* out) {
  double acc[kSums][4] = {};
  const int full = k.u1 - (k.u1 - k.u0) % 4;
  for (int v = k.v0; v < k.v1; ++v) {
    const float* row = k.depth->ptr<float>(v);
    int* lrow = kMode != Mode::kAll ? k.labels->ptr<int>(v) : nullptr;
    for (int u = k.u0; u < k.u1; ++u) {
      AddPixel<kMode>(k, row, lrow, k.ry[v], u, u < full ? (u - k.u0) % 4 : 0, acc);
    }
  }
  for (int q = 0; q < kSums; ++q) out[q] = (acc[q][0] + acc[q][1]) + (acc[q][2] + acc[q][3]);
}

#if defined(__GNUC__) && defined(__x86_64__)
template <Mode kMode>
__attribute__((target("avx2"))) void KernelAvx2(const KernelArgs& k, double* out) {
  __m256d acc[kSums];
  for (auto& r : acc) r = _mm256_setzero_pd();
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
  const __m256d fmax = _mm256_set1_pd(FLT_MAX), va = _mm256_set1_pd(k.a), vb = _mm256_set1_pd(k.b);
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d nx = zero, ny = zero, nz = zero, vd = zero, vf = zero;
  const __m128i target = _mm_set1_epi32(k.plane_label);
  if constexpr (kMode == Mode::kBand) {
    nx = _mm256_set1_pd(k.plane->normal.x()), ny = _mm256_set1_pd(k.plane->normal.y());
    nz = _mm256_set1_pd(k.plane->normal.z()), vd = _mm256_set1_pd(k.plane->offset_m);
    vf = _mm256_set1_pd(k.band_f);
  }
  const int full = k.u1 - (k.u1 - k.u0) % 4;  // groups of four end here
  for (int v = k.v0; v < k.v1; ++v) {
    const float* row = k.depth->ptr<float>(v);
    int* lrow = kMode != Mode::kAll ? k.labels->ptr<int>(v) : nullptr;
    const __m256d ry = _mm256_set1_pd(k.ry[v]);
    for (int u = k.u0; u < full; u += 4) {
      const __m256d zr = _mm256_cvtps_pd(_mm_loadu_ps(row + u));
      // Ordered comparisons: NaN is not ranged.
      const __m256d ranged =
          _mm256_and_pd(_mm256_cmp_pd(zr, zero, _CMP_GT_OQ), _mm256_cmp_pd(zr, fmax, _CMP_LE_OQ));
      __m256d z = _mm256_and_pd(ranged, zr);
      __m256d x = _mm256_mul_pd(_mm256_loadu_pd(k.rx + u), z);
      __m256d y = _mm256_mul_pd(ry, z);
      __m256d t = _mm256_mul_pd(vb, z);
      t = _mm256_mul_pd(t, z);
      t = _mm256_add_pd(va, t);
      __m256d in = ranged;
      if constexpr (kMode == Mode::kLabel) {
        const __m128i l = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lrow + u));
        const __m256d same = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm_cmpeq_epi32(l, target)));
        in = _mm256_and_pd(ranged, same);
        x = _mm256_and_pd(in, x), y = _mm256_and_pd(in, y), z = _mm256_and_pd(in, z);
      }
      if constexpr (kMode == Mode::kBand) {
        __m256d dist = _mm256_mul_pd(nx, x);
        dist = _mm256_add_pd(dist, _mm256_mul_pd(ny, y));
        dist = _mm256_add_pd(dist, _mm256_mul_pd(nz, z));
        dist = _mm256_add_pd(dist, vd);
        dist = _mm256_andnot_pd(sign, dist);
        __m256d nr = _mm256_mul_pd(nx, _mm256_loadu_pd(k.rx + u));
        nr = _mm256_add_pd(nr, _mm256_mul_pd(ny, ry));
        nr = _mm256_add_pd(nr, nz);
        nr = _mm256_andnot_pd(sign, nr);
        const __m256d band = _mm256_mul_pd(_mm256_mul_pd(vf, t), nr);
        in = _mm256_and_pd(ranged, _mm256_cmp_pd(dist, band, _CMP_LE_OQ));
        const int r = _mm256_movemask_pd(ranged), i = _mm256_movemask_pd(in);
        for (int j = 0; j < 4; ++j) {
          lrow[u + j] =
              (r >> j & 1) ? ((i >> j & 1) ? k.plane_label : k.outlier_label) : k.hole_label;
        }
        x = _mm256_and_pd(in, x), y = _mm256_and_pd(in, y), z = _mm256_and_pd(in, z);
      }
      const __m256d m = _mm256_and_pd(in, one);
      const __m256d mw = _mm256_and_pd(in, _mm256_div_pd(one, _mm256_mul_pd(t, t)));
      const __m256d wx = _mm256_mul_pd(mw, x), wy = _mm256_mul_pd(mw, y);
      const __m256d wz = _mm256_mul_pd(mw, z);
      acc[0] = _mm256_add_pd(acc[0], m);
      acc[1] = _mm256_add_pd(acc[1], mw);
      acc[2] = _mm256_add_pd(acc[2], wx);
      acc[3] = _mm256_add_pd(acc[3], wy);
      acc[4] = _mm256_add_pd(acc[4], wz);
      acc[5] = _mm256_add_pd(acc[5], _mm256_mul_pd(wx, x));
      acc[6] = _mm256_add_pd(acc[6], _mm256_mul_pd(wx, y));
      acc[7] = _mm256_add_pd(acc[7], _mm256_mul_pd(wx, z));
      acc[8] = _mm256_add_pd(acc[8], _mm256_mul_pd(wy, y));
      acc[9] = _mm256_add_pd(acc[9], _mm256_mul_pd(wy, z));
      acc[10] = _mm256_add_pd(acc[10], _mm256_mul_pd(wz, z));
    }
    if (full < k.u1) {  // the columns left over: lane 0, the portable way
      alignas(32) double l[kSums][4];
      for (int q = 0; q < kSums; ++q) _mm256_store_pd(l[q], acc[q]);
      for (int u = full; u < k.u1; ++u) AddPixel<kMode>(k, row, lrow, k.ry[v], u, 0, l);
      for (int q = 0; q < kSums; ++q) acc[q] = _mm256_load_pd(l[q]);
    }
  }
  for (int q = 0; q < kSums; ++q) {
    alignas(32) double l[4];
    _mm256_store_pd(l, acc[q]);
    out[q] = (l[0] + l[1]) + (l[2] + l[3]);
  }
}
#endif

template <Mode kMode>
void Kernel(const KernelArgs& k, double* out) {
#if defined(__GNUC__) && defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2 && k.simd) return KernelAvx2<kMode>(k, out);
#endif
  KernelPortable<kMode>(k, out);
}

// One row without its speckles (RangePlanesOptions::speckle_factor): a pixel is kept when it
// agrees with a neighbour within f sigma (a pixel at a depth edge agrees with one side), or lies
// on the line through both in inverse depth, which is affine along a plane (a steeply receding
// surface changes depth fast along a row); else it becomes 0 (no range). NaN (no range) fails
// every comparison. Elementwise float arithmetic, the same vectorised or not.
inline float Despeckle(float z, float zl, float zr, float f, float a, float b) {
  const float t = f * (a + b * z * z);
  const bool keep = (std::abs(z - zl) <= t) | (std::abs(z - zr) <= t) |
                    (std::abs(2.0f / z - 1.0f / zl - 1.0f / zr) <= 2.0f * t / (z * z));
  return keep ? z : 0.0f;
}

SP_SIMD_CLONES void DespeckleRow(const float* in, float* out, int w, float f, float a, float b) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (w == 1) {
    out[0] = Despeckle(in[0], nan, nan, f, a, b);
    return;
  }
  out[0] = Despeckle(in[0], nan, in[1], f, a, b);
  for (int u = 1; u + 1 < w; ++u) out[u] = Despeckle(in[u], in[u - 1], in[u + 1], f, a, b);
  out[w - 1] = Despeckle(in[w - 1], in[w - 2], nan, f, a, b);
}

double CosDeg(double deg) { return std::cos(deg * std::numbers::pi / 180.0); }

int Find(std::vector<int>& parent, int k) {
  while (parent[k] != k) k = parent[k] = parent[parent[k]];
  return k;
}

}  // namespace

RangePlanesResult ExtractRangePlanes(const cv::Mat1f& depth, const StereoCalibration& calib,
                                     const RangePlanesOptions& o) {
  o.Check();
  if (depth.empty()) ThrowBadInput("range planes: the range map is empty");
  calib.Check("range planes calibration");
  RangePlanesResult res;
  Stopwatch clock(res.timings);
  const int w = depth.cols, h = depth.rows, c = o.cell_px;
  const int gw = (w + c - 1) / c, gh = (h + c - 1) / c, ncell = gw * gh;
  res.cells = ncell;

  // Viewing-ray factors: X = (u - cx) / fx * z, Y = (v - cy) / fy * z.
  std::vector<double> rx(w), ry(h);
  for (int u = 0; u < w; ++u) rx[u] = (u - calib.cx) / calib.fx;
  for (int v = 0; v < h; ++v) ry[v] = (v - calib.cy) / calib.fy;
  const double a = o.noise_abs_m, b = o.noise_quad_per_m;

  // 1. Cell sums, one pass, over the range without its speckles.
  cv::Mat1f clean = depth;
  if (o.speckle_factor > 0) {
    clean = cv::Mat1f(h, w);
    for (int v = 0; v < h; ++v) {
      DespeckleRow(depth.ptr<float>(v), clean.ptr<float>(v), w,
                   static_cast<float>(o.speckle_factor), static_cast<float>(a),
                   static_cast<float>(b));
    }
  }
  std::vector<Sums> cell(ncell);
  for (int gy = 0; gy < gh; ++gy) {
    for (int gx = 0; gx < gw; ++gx) {
      KernelArgs k{&clean,
                   rx.data(),
                   ry.data(),
                   gx * c,
                   std::min(w, (gx + 1) * c),
                   gy * c,
                   std::min(h, (gy + 1) * c),
                   a,
                   b};
      k.simd = o.use_simd;
      double part[kSums];
      Kernel<Mode::kAll>(k, part);
      cell[gy * gw + gx].AddArray(part);
    }
  }

  // 2. Planar cells.
  std::vector<std::optional<Plane>> cell_plane(ncell);
  std::vector<double> cell_score(ncell, 0);  // MSE / sigma^2: lower = more planar
  const double cell_f2 = o.cell_rms_factor * o.cell_rms_factor;
  const double cos_incidence = CosDeg(o.max_incidence_deg);
  for (int gy = 0; gy < gh; ++gy) {
    for (int gx = 0; gx < gw; ++gx) {
      const int k = gy * gw + gx;
      const int px = (std::min(w, (gx + 1) * c) - gx * c) * (std::min(h, (gy + 1) * c) - gy * c);
      const Sums& s = cell[k];
      if (s.n < std::max(3.0, o.min_cell_valid * px)) continue;
      const auto fit = s.Moments().FitPlane(PlaneMoments::Solver::kClosedForm);
      if (!fit) continue;
      const double sigma2 = s.MeanSigma2();
      const double score = fit->rms_m * fit->rms_m / sigma2;
      if (score > cell_f2) continue;
      if (std::abs(fit->plane.normal.dot(s.Moments().Mean().normalized())) < cos_incidence) {
        continue;
      }
      cell_plane[k] = fit->plane;
      cell_score[k] = score;
      ++res.planar_cells;
    }
  }
  clock.Lap("cells");

  // 3. Region growing from the most planar cells.
  std::vector<int> seeds;
  for (int k = 0; k < ncell; ++k) {
    if (cell_plane[k]) seeds.push_back(k);
  }
  std::stable_sort(seeds.begin(), seeds.end(),
                   [&](int p, int q) { return cell_score[p] < cell_score[q]; });
  std::vector<int> cell_region(ncell, -1);
  std::vector<Region> regions;
  const double grow_f2 = o.grow_rms_factor * o.grow_rms_factor;
  const double cos_grow = CosDeg(o.grow_angle_deg);
  std::vector<int> queue;
  for (int seed : seeds) {
    if (cell_region[seed] >= 0) continue;
    const int id = static_cast<int>(regions.size());
    Region reg;
    reg.sums = cell[seed];
    reg.plane = *cell_plane[seed];
    reg.cells = 1;
    cell_region[seed] = id;
    queue.assign(1, seed);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const int k = queue[qi];
      const int gx = k % gw, gy = k / gw;
      const int nb[4] = {gx > 0 ? k - 1 : -1, gx + 1 < gw ? k + 1 : -1, gy > 0 ? k - gw : -1,
                         gy + 1 < gh ? k + gw : -1};
      for (int m : nb) {
        if (m < 0 || cell_region[m] >= 0 || !cell_plane[m]) continue;
        if (std::abs(cell_plane[m]->normal.dot(reg.plane.normal)) < cos_grow) continue;
        const Sums& s = cell[m];
        if (s.Moments().MeanSquaredDistance(reg.plane) > grow_f2 * s.MeanSigma2()) continue;
        cell_region[m] = id;
        reg.sums.Add(s);
        ++reg.cells;
        queue.push_back(m);
        if (reg.cells >= reg.refit_at) {
          if (const auto fit = reg.sums.Moments().FitPlane()) reg.plane = fit->plane;
          reg.refit_at *= 2;
        }
      }
    }
    if (const auto fit = reg.sums.Moments().FitPlane()) reg.plane = fit->plane;
    regions.push_back(reg);
  }
  clock.Lap("grow");

  // 4. Merge adjacent regions whose planes agree, until nothing merges.
  const int nreg = static_cast<int>(regions.size());
  std::vector<int> parent(nreg);
  for (int r = 0; r < nreg; ++r) parent[r] = r;
  const double cos_merge = CosDeg(o.merge_angle_deg);
  for (bool changed = true; changed;) {
    changed = false;
    for (int k = 0; k < ncell; ++k) {
      if (cell_region[k] < 0) continue;
      const int gx = k % gw, gy = k / gw;
      for (int m : {gx + 1 < gw ? k + 1 : -1, gy + 1 < gh ? k + gw : -1}) {
        if (m < 0 || cell_region[m] < 0) continue;
        const int ra = Find(parent, cell_region[k]), rb = Find(parent, cell_region[m]);
        if (ra == rb) continue;
        Region &pa = regions[ra], &pb = regions[rb];
        if (std::abs(pa.plane.normal.dot(pb.plane.normal)) < cos_merge) continue;
        Sums both = pa.sums;
        both.Add(pb.sums);
        const auto fit = both.Moments().FitPlane();
        if (!fit) continue;
        // Merging must not raise the residuals (their sum of squares in sigma units) by more
        // than merge_max_extra a point of the smaller region: a door 3 cm proud of its wall, or a
        // small box face, does not hide in the wall's average.
        const auto fa = pa.sums.Moments().FitPlane(), fb = pb.sums.Moments().FitPlane();
        if (!fa || !fb) continue;
        const double extra = both.w * fit->rms_m * fit->rms_m - pa.sums.w * fa->rms_m * fa->rms_m -
                             pb.sums.w * fb->rms_m * fb->rms_m;
        if (extra > o.merge_max_extra * std::min(pa.sums.n, pb.sums.n)) continue;
        const int keep = std::min(ra, rb), gone = std::max(ra, rb);
        parent[gone] = keep;
        regions[keep].sums = both;
        regions[keep].plane = fit->plane;
        regions[keep].cells = pa.cells + pb.cells;
        changed = true;
      }
    }
  }
  // Final regions: roots with enough cells, in order of first appearance.
  std::vector<int> final_of(nreg, -1);
  std::vector<Plane> planes;
  for (int r = 0; r < nreg; ++r) {
    if (Find(parent, r) == r && regions[r].cells >= o.min_plane_cells) {
      final_of[r] = static_cast<int>(planes.size());
      planes.push_back(regions[r].plane);
    }
  }
  std::vector<int> cell_label(ncell, -1);
  for (int k = 0; k < ncell; ++k) {
    if (cell_region[k] >= 0) cell_label[k] = final_of[Find(parent, cell_region[k])];
  }
  std::vector<int> plane_cells(planes.size(), 0);
  for (int k = 0; k < ncell; ++k) {
    if (cell_label[k] >= 0) ++plane_cells[cell_label[k]];
  }
  clock.Lap("merge");

  // 5. Pixels: each takes the nearest plane of its cell's 3x3 neighbourhood when within the band.
  const int np = static_cast<int>(planes.size());
  cv::Mat1i labels(h, w);
  std::vector<Sums> inl(np);
  const double in_f = o.inlier_factor;
  // A plane that keeps under min_own_share of its own cells' points is dropped and the pixels
  // labelled again without it: a line of cells along a crease, each with points of both
  // surfaces, fits a chamfer whose pixels go to the two surfaces.
  for (int pass = 0;; ++pass) {
    labels.setTo(-1);
    std::fill(inl.begin(), inl.end(), Sums{});
    for (int gy = 0; gy < gh; ++gy) {
      for (int gx = 0; gx < gw; ++gx) {
        const int k = gy * gw + gx;
        int cand[9], nc = 0;
        bool interior = cell_label[k] >= 0;  // the cell and all its neighbours on one plane
        bool ring = true;                    // its neighbours on one plane, whatever the cell's
        int ring_label = -2;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = gx + dx, y = gy + dy;
            if (x < 0 || y < 0 || x >= gw || y >= gh) continue;
            const int l = cell_label[y * gw + x];
            if (l != cell_label[k]) interior = false;
            if (dx != 0 || dy != 0) {
              ring = ring && l >= 0 && (ring_label == -2 || l == ring_label);
              ring_label = l;
            }
            if (l < 0 || std::find(cand, cand + nc, l) != cand + nc) continue;
            // Kept ascending, so that ties go to the lower index whatever the scan order.
            int i = nc++;
            for (; i > 0 && cand[i - 1] > l; --i) cand[i] = cand[i - 1];
            cand[i] = l;
          }
        }
        if (nc == 0) continue;
        const int own = cell_label[k];
        // Pixels without range take the cell's plane, or the plane all around a cell that has too
        // little range to be tested (a hole in a wall); they are filled later.
        const int hole = own >= 0 ? own : (ring && ring_label >= 0 ? ring_label : -1);
        const int u0 = gx * c, u1 = std::min(w, u0 + c), v1 = std::min(h, (gy + 1) * c);
        if (nc == 1) {  // one plane around: the vectorised kernel
          KernelArgs ka{&depth, rx.data(), ry.data(), u0, u1, gy * c, v1, a, b};
          ka.plane = &planes[cand[0]];
          ka.band_f = in_f;
          ka.plane_label = cand[0];
          ka.outlier_label = interior ? own : -1;
          ka.hole_label = hole;
          ka.labels = &labels;
          ka.simd = o.use_simd;
          double part[kSums];
          Kernel<Mode::kBand>(ka, part);
          inl[cand[0]].AddArray(part);
          continue;
        }
        // Several planes around: each pixel takes the nearest within the band, then each plane's
        // pixels are summed by the vectorised kernel.
        for (int v = gy * c; v < v1; ++v) {
          const float* row = depth.ptr<float>(v);
          int* lrow = labels.ptr<int>(v);
          for (int u = u0; u < u1; ++u) {
            const float zf = row[u];
            if (!(zf > 0 && zf <= FLT_MAX)) {
              lrow[u] = hole;
              continue;
            }
            const double z = zf;
            const Eigen::Vector3d p(rx[u] * z, ry[v] * z, z);
            int best = -1;
            double best_d = in_f * (a + b * z * z);
            const Eigen::Vector3d ray(rx[u], ry[v], 1.0);
            for (int i = 0; i < nc; ++i) {
              // The residual along the ray: |n.p + d| / |n.r| = |z - z_plane|.
              const double nr = std::abs(planes[cand[i]].normal.dot(ray));
              const double dist = std::abs(planes[cand[i]].SignedDistance(p)) / std::max(nr, 1e-12);
              if (dist <= best_d) {
                best_d = dist;
                best = cand[i];
              }
            }
            lrow[u] = best;
          }
        }
        for (int i = 0; i < nc; ++i) {
          KernelArgs ka{&depth, rx.data(), ry.data(), u0, u1, gy * c, v1, a, b};
          ka.plane_label = cand[i];
          ka.labels = &labels;
          ka.simd = o.use_simd;
          double part[kSums];
          Kernel<Mode::kLabel>(ka, part);
          inl[cand[i]].AddArray(part);
        }
      }
    }
    if (pass > 0) break;
    std::vector<double> own(np, 0);
    for (int k = 0; k < ncell; ++k) {
      if (cell_label[k] >= 0) own[cell_label[k]] += cell[k].n;
    }
    bool dropped = false;
    for (int i = 0; i < np; ++i) {
      if (own[i] > 0 && inl[i].n < o.min_own_share * own[i]) {
        for (int& l : cell_label) l = l == i ? -1 : l;
        dropped = true;
      }
    }
    if (!dropped) break;
  }

  // Final fits on the inliers; planes too small dropped; ordered by inliers.
  std::vector<int> order;
  std::vector<RangePlane> out(np);
  for (int i = 0; i < np; ++i) {
    const auto fit = inl[i].Moments().FitPlane();
    if (!fit || inl[i].n < o.min_plane_inliers) continue;
    out[i].plane = fit->plane;
    out[i].rms_m = fit->rms_m;
    out[i].normal_sigma_deg = fit->normal_sigma_rad * 180.0 / std::numbers::pi;
    out[i].inliers = static_cast<int>(inl[i].n);
    out[i].cells = plane_cells[i];
    out[i].centroid = inl[i].Moments().Mean();
    order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int p, int q) { return out[p].inliers > out[q].inliers; });
  std::vector<int> lut(np + 1, -1);  // lut[l + 1]
  for (std::size_t r = 0; r < order.size(); ++r) {
    lut[order[r] + 1] = static_cast<int>(r);
    res.planes.push_back(out[order[r]]);
  }
  // Relabelled in order, with each plane's pixel counts (by runs of one label).
  std::vector<long> area(order.size() + 1, 0), ranged(order.size() + 1, 0);  // [label + 1]
  for (int v = 0; v < h; ++v) {
    int* lrow = labels.ptr<int>(v);
    const float* row = depth.ptr<float>(v);
    for (int u = 0; u < w;) {
      const int from = lrow[u];
      const int l = lut[from + 1];
      long run = 0, run_ranged = 0;
      for (; u < w && lrow[u] == from; ++u) {
        lrow[u] = l;
        ++run;
        run_ranged += row[u] > 0 && row[u] <= FLT_MAX;
      }
      area[l + 1] += run;
      ranged[l + 1] += run_ranged;
    }
  }
  for (std::size_t r = 0; r <= order.size(); ++r) res.ranged_px += ranged[r];
  for (std::size_t r = 0; r < order.size(); ++r) {
    res.planes[r].area_px = static_cast<int>(area[r + 1]);
    res.planes[r].ranged_px = static_cast<int>(ranged[r + 1]);
  }
  res.labels = labels;
  clock.Lap("pixels");
  return res;
}

}  // namespace stereoplanes::patches
