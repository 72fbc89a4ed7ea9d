#include "stereoplanes/fit/refine.h"

#include <cmath>

#include <Eigen/Dense>

#include "stereoplanes/core/error.h"

namespace stereoplanes::fit {

void RefineOptions::Check() const {
  CheckOption(iterations >= 0, "RefineOptions.iterations", iterations, "must be >= 0");
  CheckOption(huber_grey > 0, "RefineOptions.huber_grey", huber_grey, "must be > 0");
  CheckOption(min_gradient >= 0, "RefineOptions.min_gradient", min_gradient, "must be >= 0");
  CheckOption(sample_step_px >= 1, "RefineOptions.sample_step_px", sample_step_px, "must be >= 1");
  CheckOption(max_step_px > 0, "RefineOptions.max_step_px", max_step_px, "must be > 0");
}

RefineResult RefinePlanePhotometric(const cv::Mat1f& L, const cv::Mat1f& R, const cv::Mat1f& Rx,
                                    const cv::Mat1b& mask, const cv::Rect& box,
                                    const DisparityPlane& initial, const RefineOptions& o) {
  o.Check();
  RefineResult res;
  res.plane = initial;
  // Centre the coordinates for conditioning: d = a (x - x0) + b (y - y0) + c0.
  const double x0 = box.x + 0.5 * box.width, y0 = box.y + 0.5 * box.height;
  Eigen::Matrix<double, 5, 1> p;  // a, b, c0, gain, offset
  p << initial.a, initial.b, initial.At(x0, y0), 1.0, 0.0;
  const double hx = 0.5 * box.width, hy = 0.5 * box.height;
  for (int it = 0; it < o.iterations; ++it) {
    Eigen::Matrix<double, 5, 5> H = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
    double sq = 0, wsum = 0;
    int used = 0;
    for (int y = box.y; y < box.y + box.height; y += o.sample_step_px) {
      const uchar* m = mask[y];
      const float* l = L[y];
      const float* r = R[y];
      const float* rx = Rx[y];
      for (int x = box.x; x < box.x + box.width; x += o.sample_step_px) {
        if (!m[x]) continue;
        const double u = x - x0, v = y - y0;
        const double xr = x - (p[0] * u + p[1] * v + p[2]);
        const int xi = static_cast<int>(std::floor(xr));
        if (xi < 0 || xi + 1 >= R.cols) continue;
        const double t = xr - xi;
        const double grad =
            (1 - t) * static_cast<double>(rx[xi]) + t * static_cast<double>(rx[xi + 1]);
        if (std::abs(grad) < o.min_gradient) continue;
        const double rv = (1 - t) * static_cast<double>(r[xi]) + t * static_cast<double>(r[xi + 1]);
        const double lv = l[x];
        const double res_v = rv - (p[3] * lv + p[4]);
        const double w = std::abs(res_v) <= o.huber_grey ? 1.0 : o.huber_grey / std::abs(res_v);
        // d(res)/d(disparity) = -grad; d(disparity)/d(a, b, c0) = (u, v, 1).
        Eigen::Matrix<double, 5, 1> J;
        J << -grad * u, -grad * v, -grad, -lv, -1.0;
        H.noalias() += w * J * J.transpose();
        g.noalias() += w * J * res_v;
        sq += w * res_v * res_v;
        wsum += w;
        ++used;
      }
    }
    res.pixels = used;
    if (used < 30) return res;
    res.rms_grey = std::sqrt(sq / wsum);
    // Levenberg damping keeps poorly constrained directions (a textureless interior) in place.
    Eigen::Matrix<double, 5, 5> Hd = H;
    for (int k = 0; k < 5; ++k) Hd(k, k) += 0.05 * H(k, k) + 1e-6;
    const Eigen::Matrix<double, 5, 1> step = -Hd.ldlt().solve(g);
    if (!step.allFinite()) return res;
    // Largest disparity change over the box.
    const double move = std::abs(step[0]) * hx + std::abs(step[1]) * hy + std::abs(step[2]);
    const double scale = move > o.max_step_px ? o.max_step_px / move : 1.0;
    p += scale * step;
    if (move * scale < 1e-4) break;
  }
  res.plane = {p[0], p[1], p[2] - p[0] * x0 - p[1] * y0};
  res.gain = p[3];
  res.offset = p[4];
  res.success = res.pixels >= 30 && std::isfinite(res.plane.c);
  return res;
}

}  // namespace stereoplanes::fit
