#include "stereoplanes/registration/photometric.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/stats.h"

namespace stereoplanes::registration {
namespace {

cv::Mat1f Grey(const cv::Mat& img) {
  cv::Mat grey;
  if (img.channels() == 3) {
    cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = img;
  }
  cv::Mat1f f;
  grey.convertTo(f, CV_32F);
  return f;
}

// Bilinear sample at (x, y); the caller keeps (x, y) within [0, cols - 1) x [0, rows - 1).
float Sample(const cv::Mat1f& m, double x, double y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* r0 = m[y0];
  const float* r1 = m[y0 + 1];
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

double Huber(double r, double c) {
  const double a = std::abs(r);
  return a <= c ? 0.5 * r * r : c * (a - 0.5 * c);
}

// The cost of one of a's pixels that does not land in b: that of a residual at 1.5 c, a
// moderate outlier. A mean over the pixels that land in b alone would make a motion that pushes
// the hard pixels out of view look better (steps on the coarse levels had lost a fifth of their
// pixels and been accepted for a lower mean).
double OutOfViewCost(double c) { return c * c; }

// The Huber mean at threshold c over `total` pixels of a: `residuals` of those landing in b,
// the others at OutOfViewCost.
double HuberMean(const std::vector<double>& residuals, double c, std::size_t total) {
  double sum = 0;
  for (double r : residuals) sum += Huber(r, c);
  const std::size_t n = std::max(total, residuals.size());
  if (n > residuals.size()) sum += static_cast<double>(n - residuals.size()) * OutOfViewCost(c);
  return n == 0 ? 0.0 : sum / static_cast<double>(n);
}

struct Level {
  cv::Mat1f a, b, bgx, bgy;
  double fx, fy, cx, cy;
  std::vector<Eigen::Vector3d> points;  // a's selected pixels in camera a
  std::vector<float> values;            // their intensities in a
};

// The basis of the allowed twists (translation, rotation): all six, or with a ground normal the
// rotation about it and the translations across it.
Eigen::Matrix<double, 6, Eigen::Dynamic> Basis(const std::optional<Eigen::Vector3d>& n) {
  if (!n) return Eigen::Matrix<double, 6, 6>::Identity();
  const Eigen::Vector3d u = n->normalized();
  const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
  Eigen::Matrix<double, 6, Eigen::Dynamic> b = Eigen::Matrix<double, 6, 3>::Zero();
  b.block<3, 1>(0, 0) = e1;
  b.block<3, 1>(0, 1) = e2;
  b.block<3, 1>(3, 2) = u;
  return b;
}

// The motion and the brightness transfer b -> a (a's intensity ~ gain * b's + offset).
struct Motion {
  Pose pose;
  double gain = 1, offset = 0;
};

// The pixels of a level under a motion: the residuals of those landing in b and, when wanted,
// their Jacobians (k per pixel: the basis's coordinates of the twist, then gain and offset when
// the brightness transfer is estimated), from which the normal equations are assembled at any
// Huber scale without sampling the images again.
struct Linearised {
  std::vector<double> residuals;
  std::vector<double> jacobians;  // k per residual, when computed
  int k = 0;
  long used = 0;
};

template <int K, bool kAffine>
Linearised LineariseK(const Level& lv, const Motion& m,
                      const Eigen::Matrix<double, 6, Eigen::Dynamic>& basis_in, bool jacobians) {
  constexpr int D = K + (kAffine ? 2 : 0);
  Linearised out;
  out.k = D;
  const Eigen::Matrix<double, 6, K> basis = basis_in;
  const Eigen::Matrix3d r = m.pose.RotationMatrix();
  const Eigen::Vector3d& t = m.pose.translation;
  const double wmax = lv.b.cols - 2.0, hmax = lv.b.rows - 2.0;
  out.residuals.reserve(lv.points.size());
  if (jacobians) out.jacobians.reserve(D * lv.points.size());
  for (std::size_t i = 0; i < lv.points.size(); ++i) {
    const Eigen::Vector3d x = r * lv.points[i] + t;
    if (x.z() < 1e-3) continue;
    const double iz = 1.0 / x.z();
    const double u = lv.fx * x.x() * iz + lv.cx, v = lv.fy * x.y() * iz + lv.cy;
    if (!(u >= 1 && v >= 1 && u < wmax && v < hmax)) continue;
    const double ib = Sample(lv.b, u, v);
    out.residuals.push_back(m.gain * ib + m.offset - static_cast<double>(lv.values[i]));
    ++out.used;
    if (!jacobians) continue;
    const double gx = m.gain * static_cast<double>(Sample(lv.bgx, u, v));
    const double gy = m.gain * static_cast<double>(Sample(lv.bgy, u, v));
    Eigen::Matrix<double, 1, 6> j;
    const Eigen::Vector3d jt(gx * lv.fx * iz, gy * lv.fy * iz,
                             -(gx * lv.fx * x.x() + gy * lv.fy * x.y()) * iz * iz);
    j.head<3>() = jt.transpose();
    j.tail<3>() = x.cross(jt).transpose();  // d/d omega of jt . (omega x X)
    const Eigen::Matrix<double, 1, K> jb = j * basis;
    for (int c = 0; c < K; ++c) out.jacobians.push_back(jb[c]);
    if constexpr (kAffine) {
      out.jacobians.push_back(ib);
      out.jacobians.push_back(1.0);
    }
  }
  return out;
}

Linearised Linearise(const Level& lv, const Motion& m,
                     const Eigen::Matrix<double, 6, Eigen::Dynamic>& basis, bool affine,
                     bool jacobians) {
  if (basis.cols() == 3) {
    return affine ? LineariseK<3, true>(lv, m, basis, jacobians)
                  : LineariseK<3, false>(lv, m, basis, jacobians);
  }
  return affine ? LineariseK<6, true>(lv, m, basis, jacobians)
                : LineariseK<6, false>(lv, m, basis, jacobians);
}

struct NormalEquations {
  Eigen::MatrixXd h;
  Eigen::VectorXd g;
};

template <int D>
NormalEquations AssembleK(const Linearised& lin, double c) {
  Eigen::Matrix<double, D, D> h = Eigen::Matrix<double, D, D>::Zero();
  Eigen::Matrix<double, D, 1> g = Eigen::Matrix<double, D, 1>::Zero();
  for (std::size_t i = 0; i < lin.residuals.size(); ++i) {
    const double res = lin.residuals[i];
    const Eigen::Map<const Eigen::Matrix<double, 1, D>> jb(&lin.jacobians[D * i]);
    const double w = std::abs(res) <= c ? 1.0 : c / std::abs(res);
    h.noalias() += w * jb.transpose() * jb;
    g.noalias() += w * res * jb.transpose();
  }
  return {h, g};
}

// The Huber-weighted normal equations at threshold c of a Linearised with Jacobians.
NormalEquations Assemble(const Linearised& lin, double c) {
  switch (lin.k) {
    case 3:
      return AssembleK<3>(lin, c);
    case 5:
      return AssembleK<5>(lin, c);
    case 6:
      return AssembleK<6>(lin, c);
    default:
      return AssembleK<8>(lin, c);
  }
}

Pose Step(const Pose& m, const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d w = xi.tail<3>();
  const Eigen::Matrix3d dr = w.norm() > 0
                                 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                 : Eigen::Matrix3d::Identity();
  return Pose::FromRotationTranslation(dr * m.RotationMatrix(), dr * m.translation + xi.head<3>());
}

// The inverse of a Gauss-Newton Hessian on the directions the data determine, and the matching
// covariance: the Hessian scaled to unit diagonal, eigen-decomposed, and inverted on the
// eigenvalues above a relative floor. Along the others the step does not move and the variance
// is kUndetermined; a parameter with no information at all (zero diagonal) is undetermined too.
constexpr double kUndetermined = 1e12;
Eigen::MatrixXd DeterminedInverse(const Eigen::MatrixXd& h, bool covariance) {
  const int k = static_cast<int>(h.rows());
  const double max_diag = h.diagonal().maxCoeff();
  Eigen::VectorXd s(k);  // D^-1/2, 0 for a parameter without information
  for (int i = 0; i < k; ++i) s[i] = h(i, i) > 1e-12 * max_diag ? 1.0 / std::sqrt(h(i, i)) : 0.0;
  const Eigen::MatrixXd hn = s.asDiagonal() * h * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(hn);
  const double floor = 1e-9 * std::max(1.0, es.eigenvalues()[k - 1]);
  Eigen::MatrixXd inv = Eigen::MatrixXd::Zero(k, k);
  for (int j = 0; j < k; ++j) {
    const double l = es.eigenvalues()[j];
    const Eigen::VectorXd v = es.eigenvectors().col(j);
    if (l > floor) {
      inv += (1.0 / l) * v * v.transpose();
    } else if (covariance) {
      inv += kUndetermined * v * v.transpose();
    }
  }
  inv = s.asDiagonal() * inv * s.asDiagonal();
  if (covariance) {
    for (int i = 0; i < k; ++i) {
      if (s[i] == 0) inv(i, i) = kUndetermined;
    }
  }
  return inv;
}

double RobustSigma(std::vector<double> residuals, double floor) {
  for (double& v : residuals) v = std::abs(v);
  return std::max(floor, 1.4826 * UpperMedian(residuals));
}

// Depth over 2^l x 2^l blocks of the full-resolution depth: its minimum, maximum and sum, 0 in
// all three where a pixel of the block has no depth or lies outside the image.
struct DepthBlocks {
  cv::Mat1f zmin, zmax;
  cv::Mat1d zsum;
};

DepthBlocks DepthLevel0(const cv::Mat1f& depth) {
  DepthBlocks d{cv::Mat1f(depth.size(), 0.f), cv::Mat1f(depth.size(), 0.f),
                cv::Mat1d(depth.size(), 0.0)};
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth(y, x);
      if (!(z > 0) || !std::isfinite(z)) continue;
      d.zmin(y, x) = d.zmax(y, x) = z;
      d.zsum(y, x) = z;
    }
  }
  return d;
}

DepthBlocks DepthHalf(const DepthBlocks& f) {
  const int w = (f.zmin.cols + 1) / 2, h = (f.zmin.rows + 1) / 2;
  DepthBlocks d{cv::Mat1f(h, w, 0.f), cv::Mat1f(h, w, 0.f), cv::Mat1d(h, w, 0.0)};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (2 * x + 1 >= f.zmin.cols || 2 * y + 1 >= f.zmin.rows) continue;
      float lo = 1e30f, hi = 0;
      double sum = 0;
      bool valid = true;
      for (int dy = 0; dy < 2 && valid; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const float m = f.zmin(2 * y + dy, 2 * x + dx);
          if (!(m > 0)) {
            valid = false;
            break;
          }
          lo = std::min(lo, m);
          hi = std::max(hi, f.zmax(2 * y + dy, 2 * x + dx));
          sum += f.zsum(2 * y + dy, 2 * x + dx);
        }
      }
      if (!valid) continue;
      d.zmin(y, x) = lo;
      d.zmax(y, x) = hi;
      d.zsum(y, x) = sum;
    }
  }
  return d;
}

// The pyramid, finest level first, with each level's pixels of a.
std::vector<Level> BuildLevels(const PhotometricInput& in, const PhotometricOptions& o) {
  std::vector<Level> levels;
  cv::Mat1f a = Grey(in.image_a), b = Grey(in.image_b);
  DepthBlocks blocks = DepthLevel0(in.depth_a);
  for (int l = 0; l < o.levels; ++l) {
    if (l > 0) {
      if (a.cols < 40 || a.rows < 30) break;
      cv::Mat1f a2, b2;
      cv::pyrDown(a, a2);
      cv::pyrDown(b, b2);
      a = a2;
      b = b2;
      blocks = DepthHalf(blocks);
    }
    Level lv;
    lv.a = a;
    lv.b = b;
    cv::Sobel(b, lv.bgx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(b, lv.bgy, CV_32F, 0, 1, 3, 1.0 / 8);
    cv::Mat1f agx, agy;
    cv::Sobel(a, agx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(a, agy, CV_32F, 0, 1, 3, 1.0 / 8);
    const int s = 1 << l;
    lv.fx = in.calibration.fx / s;
    lv.fy = in.calibration.fy / s;
    lv.cx = (in.calibration.cx + 0.5) / s - 0.5;
    lv.cy = (in.calibration.cy + 0.5) / s - 0.5;
    // Pixels of strong gradient with a depth and no depth edge under the gradient's 3x3 support
    // (at full resolution, the 3s x 3s block around the pixel's own s x s block): a pixel next to
    // an occluding edge has the edge's gradient but either surface's depth, and the edge moves
    // with the nearer surface, not with the pixel's own.
    std::vector<cv::Point> cand;
    std::vector<double> cand_z;
    const double g2 = o.min_gradient * o.min_gradient;
    const int bw = blocks.zmin.cols, bh = blocks.zmin.rows;
    for (int y = 2; y < a.rows - 2 && y + 1 < bh; ++y) {
      for (int x = 2; x < a.cols - 2 && x + 1 < bw; ++x) {
        const double gx = agx(y, x), gy = agy(y, x);
        if (gx * gx + gy * gy < g2) continue;
        float lo = 1e30f, hi = 0;
        bool valid = true;
        for (int yy = y - 1; valid && yy <= y + 1; ++yy) {
          for (int xx = x - 1; xx <= x + 1; ++xx) {
            const float m = blocks.zmin(yy, xx);
            if (!(m > 0)) {
              valid = false;
              break;
            }
            lo = std::min(lo, m);
            hi = std::max(hi, blocks.zmax(yy, xx));
          }
        }
        if (!valid || static_cast<double>(hi) > o.max_depth_ratio * static_cast<double>(lo))
          continue;
        cand.emplace_back(x, y);
        cand_z.push_back(blocks.zsum(y, x) / (s * s));
      }
    }
    const std::size_t n = cand.size();
    const std::size_t keep = std::min<std::size_t>(n, static_cast<std::size_t>(o.max_points));
    for (std::size_t i = 0; i < keep; ++i) {
      const std::size_t j = i * n / keep;
      const double z = cand_z[j];
      lv.points.emplace_back((cand[j].x - lv.cx) / lv.fx * z, (cand[j].y - lv.cy) / lv.fy * z, z);
      lv.values.push_back(a(cand[j].y, cand[j].x));
    }
    levels.push_back(std::move(lv));
  }
  return levels;
}

// Coarse to fine from `start`.
PhotometricResult AlignFrom(const std::vector<Level>& levels,
                            const Eigen::Matrix<double, 6, Eigen::Dynamic>& basis,
                            const Pose& start_pose, const PhotometricOptions& o) {
  PhotometricResult res;
  res.b_from_a = start_pose;
  if (static_cast<long>(levels.front().points.size()) < o.min_points) {
    res.failure = "too few textured pixels of view a have depth (PhotometricOptions.min_points)";
    return res;
  }
  const bool affine = o.affine_brightness;
  const int k = static_cast<int>(basis.cols());
  // The start's cost on the finest level, at the start's own robust scale.
  const std::size_t n0 = levels.front().points.size();
  Motion m{start_pose, 1.0, 0.0};
  const Linearised start = Linearise(levels.front(), m, basis, affine, false);
  if (start.used < o.min_points) {
    res.failure =
        "too few textured pixels of view a land in view b (PhotometricOptions.min_points)";
    return res;
  }
  const double start_sigma = RobustSigma(start.residuals, o.min_sigma);
  const double start_c = o.huber_k * start_sigma;
  res.initial_cost = HuberMean(start.residuals, start_c, n0);
  for (int l = static_cast<int>(levels.size()) - 1; l >= 0; --l) {
    const Level& lv = levels[l];
    const std::size_t n = lv.points.size();
    if (static_cast<long>(n) < o.min_points) continue;
    const Motion entry = m;
    bool moved = false;
    // The residuals and Jacobians at the current motion: those of the last accepted step's
    // trial (the same motion), else computed.
    Linearised pre = Linearise(lv, m, basis, affine, true);
    for (int it = 0; it < o.iterations; ++it) {
      if (pre.used < o.min_points) break;
      const double sigma = RobustSigma(pre.residuals, o.min_sigma);
      const double c = o.huber_k * sigma;
      const NormalEquations ne = Assemble(pre, c);
      if (!(ne.h.diagonal().maxCoeff() > 0)) break;
      const Eigen::VectorXd delta = -DeterminedInverse(ne.h, false) * ne.g;
      if (!delta.allFinite()) break;
      const Eigen::Matrix<double, 6, 1> xi = basis * delta.head(k);
      Motion next{Step(m.pose, xi), m.gain, m.offset};
      if (affine) {
        next.gain += delta[k];
        next.offset += delta[k + 1];
        // A camera's exposure does not change by more than this between two frames.
        if (!(next.gain > 1 / o.max_brightness_gain && next.gain < o.max_brightness_gain)) break;
      }
      Linearised after = Linearise(lv, next, basis, affine, true);
      if (after.used < o.min_points ||
          HuberMean(after.residuals, c, n) > HuberMean(pre.residuals, c, n)) {
        break;  // no descent: this level is done
      }
      m = next;
      moved = true;
      if (xi.norm() < o.min_step) break;
      pre = std::move(after);
    }
    // A coarse level's motion must fit the next finer level at least as well as the motion it
    // started from. A few hundred blurred pixels can leave a valley (a turn traded for a sideways
    // shift, seen on far structure) along which their cost falls away from a right start.
    if (l > 0 && moved) {
      const Level& finer = levels[l - 1];
      const Linearised at_entry = Linearise(finer, entry, basis, affine, false);
      if (at_entry.used >= o.min_points) {
        const double c = o.huber_k * RobustSigma(at_entry.residuals, o.min_sigma);
        const std::size_t nf = finer.points.size();
        const double cost_entry = HuberMean(at_entry.residuals, c, nf);
        const double cost_now =
            HuberMean(Linearise(finer, m, basis, affine, false).residuals, c, nf);
        if (cost_now > cost_entry) m = entry;
      }
    }
  }
  // The result's cost, scale and covariance on the finest level.
  const Linearised last = Linearise(levels.front(), m, basis, affine, true);
  if (last.used < o.min_points) {
    res.failure = "the aligned motion moves view a's pixels out of view b";
    return res;
  }
  const double last_sigma = RobustSigma(last.residuals, o.min_sigma);
  const NormalEquations ne = Assemble(last, o.huber_k * last_sigma);
  res.final_cost = HuberMean(last.residuals, start_c, n0);
  if (!(ne.h.diagonal().maxCoeff() > 0)) {
    res.failure = "the image does not constrain the motion (no gradient where a's pixels land)";
    return res;
  }
  // The twist's covariance with the brightness transfer marginalised out (the top-left block of
  // the whole inverse).
  const Eigen::MatrixXd cov_all = last_sigma * last_sigma * DeterminedInverse(ne.h, true);
  const Eigen::MatrixXd cov_k = cov_all.topLeftCorner(k, k);
  res.covariance = basis * cov_k * basis.transpose();
  res.residual_sigma = last_sigma;
  res.points = last.used;
  res.b_from_a = m.pose;
  res.brightness_gain = m.gain;
  res.brightness_offset = m.offset;
  res.success = true;
  return res;
}

}  // namespace

void PhotometricOptions::Check() const {
  CheckOption(iterations >= 0, "PhotometricOptions.iterations", iterations, "must be >= 0");
  CheckOption(levels >= 1 && levels <= 6, "PhotometricOptions.levels", levels, "must be in [1, 6]");
  CheckOption(min_points >= 3, "PhotometricOptions.min_points", min_points, "must be >= 3");
  CheckOption(std::isfinite(max_brightness_gain) && max_brightness_gain > 1,
              "PhotometricOptions.max_brightness_gain", max_brightness_gain, "must be > 1");
  CheckOption(max_points >= min_points, "PhotometricOptions.max_points", max_points,
              "must be >= min_points");
  CheckOption(std::isfinite(max_depth_ratio) && max_depth_ratio >= 1,
              "PhotometricOptions.max_depth_ratio", max_depth_ratio, "must be >= 1");
  CheckOption(std::isfinite(min_gradient) && min_gradient >= 0, "PhotometricOptions.min_gradient",
              min_gradient, "must be >= 0");
  CheckOption(std::isfinite(huber_k) && huber_k > 0, "PhotometricOptions.huber_k", huber_k,
              "must be > 0");
  CheckOption(std::isfinite(min_sigma) && min_sigma > 0, "PhotometricOptions.min_sigma", min_sigma,
              "must be > 0");
  CheckOption(std::isfinite(min_step) && min_step > 0, "PhotometricOptions.min_step", min_step,
              "must be > 0");
}

double PhotometricResult::TranslationSigma(const Eigen::Vector3d& d) const {
  const Eigen::Vector3d u = d.normalized();
  return std::sqrt(std::max(0.0, u.dot(covariance.topLeftCorner<3, 3>() * u)));
}

std::vector<PhotometricResult> AlignPhotometricFrom(const PhotometricInput& in,
                                                    const std::vector<Pose>& starts,
                                                    const PhotometricOptions& o) {
  o.Check();
  in.calibration.Check("photometric alignment");
  for (const cv::Mat* m : {&in.image_a, &in.image_b}) {
    if (m->empty() || m->depth() != CV_8U || (m->channels() != 1 && m->channels() != 3)) {
      ThrowBadInput("photometric alignment: the images must be 8-bit grey or BGR and not empty");
    }
  }
  if (in.image_a.size() != in.image_b.size() || in.depth_a.size() != in.image_a.size()) {
    ThrowBadInput("photometric alignment: the images and the depth of view a differ in size");
  }
  std::vector<PhotometricResult> out;
  if (o.iterations == 0) {
    for (const Pose& start : starts) {
      PhotometricResult res;
      res.b_from_a = start;
      res.failure = "no iterations";
      out.push_back(res);
    }
    return out;
  }
  const Eigen::Matrix<double, 6, Eigen::Dynamic> basis = Basis(in.ground_normal_in_b);
  const std::vector<Level> levels = BuildLevels(in, o);
  for (const Pose& start : starts) out.push_back(AlignFrom(levels, basis, start, o));
  return out;
}

PhotometricResult AlignPhotometric(const PhotometricInput& in, const PhotometricOptions& o) {
  return AlignPhotometricFrom(in, {in.b_from_a}, o).front();
}

}  // namespace stereoplanes::registration
