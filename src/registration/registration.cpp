#include "stereoplanes/registration/registration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <numbers>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "stereoplanes/core/error.h"

namespace stereoplanes::registration {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// What registration needs of one plane of a view.
struct Patch {
  int id = -1;
  Plane plane;               // camera frame
  Eigen::Vector3d centroid;  // camera frame
  std::vector<double> hist;  // normalised colour histogram (empty without an image)
  // Points of the plane at pixels spread over its region (camera frame): where the patch is
  // seen, for finding the plane of the other view under it.
  std::vector<Eigen::Vector3d> samples;
};

std::vector<Patch> Patches(const View& v, const RegisterOptions& o, const char* name) {
  const PlanarScene& s = v.scene;
  if (s.plane_labels.empty()) {
    ThrowBadInput(std::string("register: view ") + name + " has no plane labels");
  }
  if (!v.image.empty() && (v.image.size() != s.plane_labels.size() || v.image.depth() != CV_8U ||
                           (v.image.channels() != 1 && v.image.channels() != 3))) {
    ThrowBadInput(std::string("register: the image of view ") + name +
                  " is not 8-bit or not the size of its plane labels");
  }
  if (!v.depth_m.empty() && v.depth_m.size() != s.plane_labels.size()) {
    ThrowBadInput(std::string("register: the depth of view ") + name +
                  " is not the size of its plane labels");
  }
  std::map<int, int> index;
  std::vector<Patch> out;
  for (const ScenePlane& p : s.planes) {
    if (p.area_px < o.min_plane_px) continue;
    index[p.id] = static_cast<int>(out.size());
    // The pair refinement measures the planes' separation at their centroids.
    out.push_back({p.id, p.plane_in_cam, CentroidOnPlane(p), {}, {}});
  }
  // Sample pixels: a grid of every sample_step_px-th pixel and row, then evenly thinned to
  // samples_per_patch.
  std::vector<std::vector<cv::Point>> spots(out.size());
  const int step = o.sample_step_px;
  for (int y = 0; y < s.plane_labels.rows; y += step) {
    const int* lab = s.plane_labels[y];
    for (int x = 0; x < s.plane_labels.cols; x += step) {
      if (const auto it = index.find(lab[x]); it != index.end()) {
        spots[it->second].emplace_back(x, y);
      }
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t n = spots[i].size();
    const std::size_t keep =
        std::min<std::size_t>(n, static_cast<std::size_t>(o.samples_per_patch));
    for (std::size_t k = 0; k < keep; ++k) {
      const cv::Point q = spots[i][k * n / keep];
      if (const auto z = out[i].plane.DepthAtPixel(s.calibration, q.x, q.y)) {
        out[i].samples.push_back(s.calibration.BackProject(q.x, q.y, *z));
      }
    }
    // A region thinner than the sampling grid: its centroid stands for it.
    if (out[i].samples.empty()) out[i].samples.push_back(out[i].centroid);
  }
  if (v.image.empty()) return out;
  const int b = o.histogram_bins, bins = b * b * b, ch = v.image.channels();
  std::vector<std::vector<double>> h(out.size(), std::vector<double>(bins, 0.0));
  for (int y = 0; y < s.plane_labels.rows; y += 2) {
    const int* lab = s.plane_labels[y];
    const uchar* px = v.image.ptr<uchar>(y);
    for (int x = 0; x < s.plane_labels.cols; x += 2) {
      const auto it = index.find(lab[x]);
      if (it == index.end()) continue;
      const uchar* c = px + ch * x;
      const int c0 = c[0] * b / 256, c1 = c[ch > 1 ? 1 : 0] * b / 256,
                c2 = c[ch > 1 ? 2 : 0] * b / 256;
      h[it->second][(c0 * b + c1) * b + c2] += 1;
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    double sum = 0;
    for (double v2 : h[i]) sum += v2;
    if (sum > 0) {
      for (double& v2 : h[i]) v2 /= sum;
    }
    out[i].hist = std::move(h[i]);
  }
  return out;
}

double Hellinger(const std::vector<double>& p, const std::vector<double>& q) {
  if (p.empty() || q.empty()) return 0;
  double bc = 0;
  for (std::size_t k = 0; k < p.size(); ++k) bc += std::sqrt(p[k] * q[k]);
  return std::sqrt(std::max(0.0, 1.0 - bc));
}

// The ground frame of a view: origin at the camera's foot on the ground, z up (the ground
// normal, which points to the camera side), x along the camera's x axis projected on the ground.
Pose CamFromGround(const Plane& g) {
  const Eigen::Vector3d z = g.normal.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z * z.x();
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitZ() - z * z.z();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return Pose::FromRotationTranslation(r, -g.offset_m * z);
}

Pose PlanarMotion(double theta, double tx, double ty) {
  return Pose::FromRotationTranslation(
      Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
      Eigen::Vector3d(tx, ty, 0));
}

// Projects a camera-frame point; false when behind the camera or outside the image.
bool Project(const StereoCalibration& c, const cv::Size& size, const Eigen::Vector3d& p,
             cv::Point* px) {
  if (!(p.z() > 1e-6)) return false;
  const double x = c.fx * p.x() / p.z() + c.cx, y = c.fy * p.y() / p.z() + c.cy;
  if (!(x >= 0 && y >= 0 && x <= size.width - 1 && y <= size.height - 1)) return false;
  *px = cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
  return true;
}

struct Context {
  const View& a;
  const View& b;
  const RegisterOptions& o;
  std::vector<Patch> pa, pb;
  std::map<int, int> b_index;  // ScenePlane id -> index in pb
};

// A measured point belongs to a patch when it lies within 2 cm or 2 % of its depth of the
// patch's plane: pixels the region took from another surface do not count.
bool OnPatch(const Plane& patch, const Eigen::Vector3d& x) {
  return std::abs(patch.SignedDistance(x)) <= std::max(0.02, 0.02 * x.z());
}

// A patch of a moved into b agrees with a patch of b when their normals are within
// agree_angle_deg and the planes are close where they were seen: the mean of each centroid's
// distance to the other plane within agree_offset_m + agree_offset_rel times the centroids' mean
// range. (Not the offsets' difference, which carries a far plane's small tilt error times its
// distance from the camera: see Residuals.)
bool Agrees(const Patch& a, const Patch& b, const Pose& b_from_a, const RegisterOptions& o,
            PlanePair* pair) {
  const Plane moved = a.plane.Transformed(b_from_a);
  const Eigen::Vector3d ca = b_from_a * a.centroid;
  const double angle = moved.AngleToDeg(b.plane);
  const double apart =
      0.5 * (std::abs(moved.SignedDistance(b.centroid)) + std::abs(b.plane.SignedDistance(ca)));
  const double range = 0.5 * (ca.norm() + b.centroid.norm());
  if (pair) {
    pair->angle_deg = angle;
    pair->offset_m = apart;
  }
  return angle <= o.agree_angle_deg && apart <= o.agree_offset_m + o.agree_offset_rel * range;
}

// Every plane of a moved into b, its sample points projected into camera b: the plane of b
// under most of them, when their parameters agree. One-to-one: the better agreement (angle and
// offset, each over its tolerance) keeps a plane of b — a door a few cm in front of its wall and
// merged with it in b does not take the wall's pair.
std::vector<PlanePair> Agreeing(const Context& c, const Pose& b_from_a) {
  std::map<int, std::pair<PlanePair, double>> by_b;
  const cv::Mat1i& lb = c.b.scene.plane_labels;
  std::map<int, int> hits;
  for (const Patch& p : c.pa) {
    hits.clear();
    for (const Eigen::Vector3d& q : p.samples) {
      cv::Point px;
      if (!Project(c.b.scene.calibration, lb.size(), b_from_a * q, &px)) continue;
      if (c.b_index.count(lb(px))) ++hits[lb(px)];
    }
    int label = -1, most = 0;
    for (const auto& [l, n] : hits) {
      if (n > most) label = l, most = n;
    }
    if (label < 0) continue;
    PlanePair pair{p.id, label, 0, 0};
    if (!Agrees(p, c.pb[c.b_index.at(label)], b_from_a, c.o, &pair)) continue;
    const double score = pair.angle_deg / c.o.agree_angle_deg + pair.offset_m / c.o.agree_offset_m;
    auto [slot, inserted] = by_b.try_emplace(pair.b, pair, score);
    if (!inserted && score < slot->second.second) slot->second = {pair, score};
  }
  std::vector<PlanePair> out;
  for (const auto& [id, pr] : by_b) out.push_back(pr.first);
  return out;
}

const Patch& FindA(const Context& c, int id) {
  for (const Patch& p : c.pa) {
    if (p.id == id) return p;
  }
  SP_CHECK(false);
  return c.pa.front();
}

// Planes from stereo (neither view RangeMeasured): the standard deviation of a pair's offset
// difference, 0 with range data or without a baseline. In one view a disparity error sigma_d at
// the patch centroid c (depth Z = c.z()) changes its depth by sigma_d Z^2 / (fx B) and moves it
// across the plane by that times |n . c| / Z = |offset| / Z: sigma_d Z |offset| / (fx B). A wall
// seen at a grazing angle is known far better across than its depth is along the ray. The two
// views' in quadrature.
double StereoSigma(const Context& c, const PlanePair& pair) {
  const double fb_a = c.a.scene.calibration.fx * c.a.scene.calibration.baseline_m,
               fb_b = c.b.scene.calibration.fx * c.b.scene.calibration.baseline_m;
  if (RangeMeasured(c.a) || RangeMeasured(c.b) || !(fb_a > 0) || !(fb_b > 0)) return 0;
  const Patch& pa = FindA(c, pair.a);
  const Patch& pb = c.pb[c.b_index.at(pair.b)];
  const double sa = StereoOffsetSigmaM(c.a.scene.calibration, pa.plane, pa.centroid,
                                       c.o.stereo_disparity_sigma_px),
               sb = StereoOffsetSigmaM(c.b.scene.calibration, pb.plane, pb.centroid,
                                       c.o.stereo_disparity_sigma_px);
  return std::max(1e-6, std::sqrt(sa * sa + sb * sb));  // a plane through the camera: 0
}

// Residuals of a motion over pairs, four per pair: the normal difference (1 rad ~ 1 m) and how
// far apart the planes are where they were seen: the mean of the distance of a's moved patch
// centroid to b's plane and of b's centroid to a's moved plane. (Not the offsets' difference: a
// far plane's offset carries its small tilt error times its distance from the camera, several
// centimetres on a wall 4 m away, where the planes themselves, fitted through the patch's
// points, are within millimetres of each other.)
Eigen::VectorXd Residuals(const Context& c, const std::vector<PlanePair>& pairs,
                          const Pose& b_from_a) {
  Eigen::VectorXd r(4 * static_cast<int>(pairs.size()));
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Patch& pa = FindA(c, pairs[k].a);
    const Patch& pb = c.pb[c.b_index.at(pairs[k].b)];
    const Plane moved = pa.plane.Transformed(b_from_a);
    r.segment<3>(4 * static_cast<int>(k)) = moved.normal - pb.plane.normal;
    r[4 * static_cast<int>(k) + 3] =
        0.5 * (moved.SignedDistance(pb.centroid) - pb.plane.SignedDistance(b_from_a * pa.centroid));
  }
  return r;
}

// A component of the translation held during a refinement: translation . direction_in_b
// (unit) = value_m.
struct Hold {
  Eigen::Vector3d direction_in_b;
  double value_m;
};

// Robust (Geman-McClure-weighted) Gauss-Newton with a numeric Jacobian over a motion: a
// pair that passed the voting gate but agrees worse than the rest (a door 3 cm in front of its
// wall) loses its weight instead of pulling the motion. Residual scale pair_refine_scale_m.
// With `hold`, one more residual keeps that translation component at its value (a stiff
// constraint: 1 mm off weighs as much as a pair 10 cm apart).
template <typename MotionOf>
Eigen::VectorXd Refine(const Context& c, const std::vector<PlanePair>& pairs, Eigen::VectorXd p,
                       MotionOf motion, const std::optional<Hold>& hold = std::nullopt) {
  const int n = static_cast<int>(p.size());
  // Planes fitted to range data (either view has it) or from stereo (neither has).
  const double scale = RangeMeasured(c.a) || RangeMeasured(c.b) ? c.o.pair_refine_scale_m
                                                                : c.o.pair_refine_scale_no_range_m;
  constexpr double kHoldWeight = 100.0;
  auto residuals = [&](const Pose& m) {
    const Eigen::VectorXd r = Residuals(c, pairs, m);
    if (!hold) return r;
    Eigen::VectorXd all(r.size() + 1);
    all << r, kHoldWeight * (m.translation.dot(hold->direction_in_b) - hold->value_m);
    return all;
  };
  for (int it = 0; it < 15; ++it) {
    Eigen::VectorXd r0 = residuals(motion(p));
    Eigen::VectorXd w = Eigen::VectorXd::Ones(r0.size());
    for (int k = 0; k < static_cast<int>(pairs.size()); ++k) {
      const double e2 = r0.segment<4>(4 * k).squaredNorm() / (scale * scale);
      w.segment<4>(4 * k).setConstant(1.0 / (1.0 + e2 / 9.0));
    }
    r0 = r0.cwiseProduct(w);
    Eigen::MatrixXd j(r0.size(), n);
    for (int k = 0; k < n; ++k) {
      Eigen::VectorXd q = p;
      q[k] += 1e-6;
      j.col(k) = (residuals(motion(q)).cwiseProduct(w) - r0) / 1e-6;
    }
    Eigen::MatrixXd h = j.transpose() * j;
    // Damping keeps a direction the pairs do not constrain where it is (it is reported).
    h.diagonal().array() += 1e-6 * (h.trace() / n + 1e-12);
    const Eigen::VectorXd step = -h.ldlt().solve(j.transpose() * r0);
    if (!step.allFinite()) break;
    p += step;
    if (step.norm() < 1e-10) break;
  }
  return p;
}

// Refines a motion over its agreeing pairs, then lets the refined motion find its agreeing
// pairs once more (kept when no fewer), twice. Returns the parameters; `pairs` is updated.
template <typename MotionOf>
Eigen::VectorXd RefineAgreeing(const Context& c, std::vector<PlanePair>& pairs, Eigen::VectorXd p,
                               MotionOf motion) {
  for (int round = 0; round < 2; ++round) {
    p = Refine(c, pairs, p, motion);
    std::vector<PlanePair> again = Agreeing(c, motion(p));
    if (again.size() < pairs.size()) break;
    pairs = std::move(again);
  }
  return p;
}

// The agreeing normals' scatter sum(n n^T / sigma^2) (in b's ground frame, 2D in the ground
// plane, for 3 DOF; sigma 1 without `sigmas`): its smallest eigenvalue, its trace, and that
// eigenvalue's eigenvector in camera a's frame (unit).
struct WeakestConstraint {
  double lambda = 0, trace = 0;
  Eigen::Vector3d direction_in_a = Eigen::Vector3d::Zero();
};

WeakestConstraint Weakest(const std::vector<Eigen::Vector3d>& normals,
                          const std::vector<double>* sigmas, bool planar,
                          const Eigen::Matrix3d& to_a) {
  auto sigma2 = [&](std::size_t k) { return sigmas ? (*sigmas)[k] * (*sigmas)[k] : 1.0; };
  WeakestConstraint w;
  Eigen::Vector3d d;
  if (planar) {
    Eigen::Matrix2d s = Eigen::Matrix2d::Zero();
    for (std::size_t k = 0; k < normals.size(); ++k) {
      s += normals[k].head<2>() * normals[k].head<2>().transpose() / sigma2(k);
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(s);
    w.lambda = es.eigenvalues()[0];
    w.trace = s.trace();
    d << es.eigenvectors()(0, 0), es.eigenvectors()(1, 0), 0;
  } else {
    Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
    for (std::size_t k = 0; k < normals.size(); ++k) {
      s += normals[k] * normals[k].transpose() / sigma2(k);
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s);
    w.lambda = es.eigenvalues()[0];
    w.trace = s.trace();
    d = es.eigenvectors().col(0);
  }
  w.direction_in_a = (to_a * d).normalized();
  return w;
}

// View a's depth for the photometric alignment: its measured range where it has one, else the
// depth of its planes (those taking part in the registration) along each pixel's ray; of stereo
// planes only those that explain their pixels' colours (confidence > 0; a plane `planes` kept on
// its region's matches alone has 0 and a less sure depth).
cv::Mat1f AlignmentDepth(const View& v, const RegisterOptions& o) {
  if (!v.depth_m.empty()) return v.depth_m;
  const PlanarScene& s = v.scene;
  std::map<int, const Plane*> plane_of;
  for (const ScenePlane& p : s.planes) {
    if (s.measured_from == MeasuredFrom::kStereo && !(p.confidence > 0)) continue;
    if (p.area_px >= o.min_plane_px) plane_of[p.id] = &p.plane_in_cam;
  }
  cv::Mat1f depth(s.plane_labels.size(), 0.f);
  for (int y = 0; y < depth.rows; ++y) {
    const int* lab = s.plane_labels[y];
    for (int x = 0; x < depth.cols; ++x) {
      const auto it = plane_of.find(lab[x]);
      if (it == plane_of.end()) continue;
      if (const auto z = it->second->DepthAtPixel(s.calibration, x, y)) {
        depth(y, x) = static_cast<float>(*z);
      }
    }
  }
  return depth;
}

// The photometric alignment from the planes' motion `start`, from no motion and from
// `predicted` when given; `free_in_b`
// (unit, b's frame) a direction the planes left free, whose translation component the start
// does not know. Returns the aligned motion when the rules of RegisterOptions keep it.
std::optional<Pose> AlignByImage(const View& a, const View& b, const RegisterOptions& o,
                                 const Pose& start, const std::optional<Eigen::Vector3d>& free_in_b,
                                 const std::optional<Pose>& predicted, RegisterResult* res) {
  if (o.photometric.iterations == 0 || a.image.empty() || b.image.empty()) return std::nullopt;
  PhotometricInput in;
  in.image_a = a.image;
  in.image_b = b.image;
  in.depth_a = AlignmentDepth(a, o);
  in.calibration = a.scene.calibration;
  if (a.ground_in_cam && b.ground_in_cam) in.ground_normal_in_b = b.ground_in_cam->normal;
  Pose planes = start;
  if (free_in_b) planes.translation -= free_in_b->dot(start.translation) * *free_in_b;
  // Starts: the planes' motion and no motion; along a free direction also the planes' motion
  // with that component at +- photometric_free_probe_m, and the runs that converge must all end
  // at one motion.
  std::vector<Pose> starts{planes, Pose::Identity()};
  if (free_in_b) {
    for (const double f : {1.0, -1.0}) {
      Pose p = planes;
      p.translation += f * o.photometric_free_probe_m * *free_in_b;
      starts.push_back(p);
    }
  }
  // The predicted motion, unless a start already lies where its run would end. In 3 DOF only
  // its part the alignment can move: the turn about the ground's normal (the twist of its
  // rotation's swing-twist decomposition) and the translation across the normal.
  std::optional<Pose> guess = predicted;
  if (guess && in.ground_normal_in_b) {
    const Eigen::Vector3d n = in.ground_normal_in_b->normalized();
    const Eigen::Quaterniond q = guess->rotation.normalized();
    const Eigen::Vector3d along = q.vec().dot(n) * n;
    Eigen::Quaterniond twist(q.w(), along.x(), along.y(), along.z());
    guess->rotation = twist.norm() > 1e-12 ? twist.normalized() : Eigen::Quaterniond::Identity();
    guess->translation -= n.dot(guess->translation) * n;
  }
  if (guess && std::none_of(starts.begin(), starts.end(), [&](const Pose& s) {
        return (s.translation - guess->translation).norm() <= o.photometric_max_sigma_m &&
               (s * guess->Inverse()).RotationAngleDeg() <= o.photometric_agree_deg;
      })) {
    starts.push_back(*guess);
  }
  // The runs that converged: the cost fell, the motion is within the limits, and the residuals'
  // robust scale is near the best run's (a run that ends far above it fell into another
  // minimum: a failed start, not a second reading of the image).
  std::vector<PhotometricResult> runs;
  for (PhotometricResult& pr : AlignPhotometricFrom(in, starts, o.photometric)) {
    if (pr.success && pr.final_cost < pr.initial_cost &&
        pr.b_from_a.RotationAngleDeg() <= o.max_rotation_deg &&
        pr.b_from_a.translation.norm() <= o.max_translation_m) {
      runs.push_back(std::move(pr));
    }
  }
  std::optional<PhotometricResult> best;
  for (const PhotometricResult& pr : runs) {
    if (!best || pr.residual_sigma < best->residual_sigma) best = pr;
  }
  if (free_in_b && best) {
    // At least two converged runs, all at one motion: two readings of the image that fit it
    // equally well at different positions along the direction mean the image does not fix it.
    if (best->points < o.photometric_free_min_points) return std::nullopt;
    int converged = 0;
    for (const PhotometricResult& pr : runs) {
      if (pr.residual_sigma > o.photometric_converged_ratio * best->residual_sigma) continue;
      ++converged;
      const Pose& e = pr.b_from_a;
      if (std::abs(free_in_b->dot(e.translation - best->b_from_a.translation)) >
              o.photometric_max_sigma_m ||
          (e * best->b_from_a.Inverse()).RotationAngleDeg() > o.photometric_agree_deg) {
        res->photometric_sigma_m = best->TranslationSigma(*free_in_b);
        return std::nullopt;
      }
    }
    if (converged < 2) return std::nullopt;
  }
  if (!best) return std::nullopt;
  const Eigen::Vector3d free_dir =
      free_in_b ? *free_in_b : (start.RotationMatrix() * res->weakest_direction).normalized();
  res->photometric_sigma_m = best->TranslationSigma(free_dir);
  if (free_in_b && !(res->photometric_sigma_m <= o.photometric_max_sigma_m)) return std::nullopt;
  res->photometric_points = best->points;
  res->photometric_change_deg = (best->b_from_a * planes.Inverse()).RotationAngleDeg();
  Eigen::Vector3d dt = best->b_from_a.translation - planes.translation;
  if (free_in_b) dt -= free_in_b->dot(dt) * *free_in_b;
  res->photometric_change_m = dt.norm();
  res->photometric_gain = best->brightness_gain;
  res->photometric_offset = best->brightness_offset;
  return best->b_from_a;
}

}  // namespace

void RegisterOptions::Check() const {
  CheckOption(histogram_bins >= 2 && histogram_bins <= 16, "RegisterOptions.histogram_bins",
              histogram_bins, "must be in [2, 16]");
  CheckOption(max_colour_distance >= 0 && max_colour_distance <= 1,
              "RegisterOptions.max_colour_distance", max_colour_distance, "must be in [0, 1]");
  CheckOption(min_plane_px >= 1, "RegisterOptions.min_plane_px", min_plane_px, "must be >= 1");
  CheckOption(max_rotation_deg > 0 && max_rotation_deg <= 180, "RegisterOptions.max_rotation_deg",
              max_rotation_deg, "must be in (0, 180]");
  CheckOption(max_translation_m > 0, "RegisterOptions.max_translation_m", max_translation_m,
              "must be > 0");
  CheckOption(min_pair_angle_deg > 0 && min_pair_angle_deg < 90,
              "RegisterOptions.min_pair_angle_deg", min_pair_angle_deg, "must be in (0, 90)");
  CheckOption(agree_angle_deg > 0, "RegisterOptions.agree_angle_deg", agree_angle_deg,
              "must be > 0");
  CheckOption(agree_offset_m > 0, "RegisterOptions.agree_offset_m", agree_offset_m, "must be > 0");
  CheckOption(agree_offset_rel >= 0, "RegisterOptions.agree_offset_rel", agree_offset_rel,
              "must be >= 0");
  CheckOption(samples_per_patch >= 1, "RegisterOptions.samples_per_patch", samples_per_patch,
              "must be >= 1");
  CheckOption(sample_step_px >= 1, "RegisterOptions.sample_step_px", sample_step_px,
              "must be >= 1");
  CheckOption(std::isfinite(pair_refine_scale_m) && pair_refine_scale_m > 0,
              "RegisterOptions.pair_refine_scale_m", pair_refine_scale_m, "must be > 0");
  CheckOption(std::isfinite(pair_refine_scale_no_range_m) && pair_refine_scale_no_range_m > 0,
              "RegisterOptions.pair_refine_scale_no_range_m", pair_refine_scale_no_range_m,
              "must be > 0");
  CheckOption(min_agreeing >= 2, "RegisterOptions.min_agreeing", min_agreeing, "must be >= 2");
  CheckOption(min_constraint > 0 && min_constraint < 1, "RegisterOptions.min_constraint",
              min_constraint, "must be in (0, 1)");
  CheckOption(std::isfinite(stereo_disparity_sigma_px) && stereo_disparity_sigma_px > 0,
              "RegisterOptions.stereo_disparity_sigma_px", stereo_disparity_sigma_px,
              "must be > 0");
  CheckOption(std::isfinite(max_free_sigma_m) && max_free_sigma_m > 0,
              "RegisterOptions.max_free_sigma_m", max_free_sigma_m, "must be > 0");
  CheckOption(max_hypotheses >= 1, "RegisterOptions.max_hypotheses", max_hypotheses,
              "must be >= 1");
  CheckOption(error_step_px >= 1, "RegisterOptions.error_step_px", error_step_px, "must be >= 1");
  CheckOption(point_refine_iterations >= 0, "RegisterOptions.point_refine_iterations",
              point_refine_iterations, "must be >= 0");
  CheckOption(point_refine_step_px >= 1, "RegisterOptions.point_refine_step_px",
              point_refine_step_px, "must be >= 1");
  CheckOption(point_refine_scale_m > 0, "RegisterOptions.point_refine_scale_m",
              point_refine_scale_m, "must be > 0");
  CheckOption(point_refine_max_m > 0, "RegisterOptions.point_refine_max_m", point_refine_max_m,
              "must be > 0");
  photometric.Check();
  CheckOption(std::isfinite(photometric_free_probe_m) && photometric_free_probe_m >= 0,
              "RegisterOptions.photometric_free_probe_m", photometric_free_probe_m, "must be >= 0");
  CheckOption(photometric_free_min_points >= 1, "RegisterOptions.photometric_free_min_points",
              photometric_free_min_points, "must be >= 1");
  CheckOption(std::isfinite(photometric_converged_ratio) && photometric_converged_ratio >= 1,
              "RegisterOptions.photometric_converged_ratio", photometric_converged_ratio,
              "must be >= 1");
  CheckOption(std::isfinite(photometric_agree_deg) && photometric_agree_deg > 0,
              "RegisterOptions.photometric_agree_deg", photometric_agree_deg, "must be > 0");
  CheckOption(std::isfinite(photometric_max_sigma_m) && photometric_max_sigma_m > 0,
              "RegisterOptions.photometric_max_sigma_m", photometric_max_sigma_m, "must be > 0");
  CheckOption(std::isfinite(photometric_max_error_rise) && photometric_max_error_rise >= 0,
              "RegisterOptions.photometric_max_error_rise", photometric_max_error_rise,
              "must be >= 0");
  CheckOption(point_refine_min_points >= 1, "RegisterOptions.point_refine_min_points",
              point_refine_min_points, "must be >= 1");
}

namespace {

// Point-to-plane refinement of b_from_a: a's measured points on its paired planes, moved into b,
// against the paired plane of b when their projection falls on it (points that move onto another
// plane of b across an occlusion edge are left out). A left perturbation (rotation w about camera
// b's origin, translation t): r = n . (Y + w x Y + t) + d, so dr/dw = Y x n, dr/dt = n. With
// the ground (3 DOF) w = theta g and t = u e1 + v e2 (g b's ground normal, e1, e2 its plane):
// the ground maps onto itself. Returns the points used in the last step (0: too few, nothing
// done).
long PointToPlaneRefine(const Context& c, const std::vector<PlanePair>& pairs,
                        const std::optional<Plane>& ground_b, Pose& b_from_a) {
  const View& a = c.a;
  const RegisterOptions& o = c.o;
  const StereoCalibration& ca = a.scene.calibration;
  const cv::Mat1i& la = a.scene.plane_labels;
  const cv::Mat1i& lb = c.b.scene.plane_labels;
  std::map<int, std::pair<const Plane*, int>> plane_a;  // a id -> (its plane, paired b id)
  for (const PlanePair& p : pairs) plane_a[p.a] = {&FindA(c, p.a).plane, p.b};
  std::vector<std::pair<Eigen::Vector3d, int>> pts;  // point of a, paired b id
  for (int y = 0; y < la.rows; y += o.point_refine_step_px) {
    for (int x = 0; x < la.cols; x += o.point_refine_step_px) {
      const auto it = plane_a.find(la(y, x));
      if (it == plane_a.end()) continue;
      const double z = a.depth_m(y, x);
      if (!(z > 0) || !std::isfinite(z)) continue;
      const Eigen::Vector3d X = ca.BackProject(x, y, z);
      if (!OnPatch(*it->second.first, X)) continue;
      pts.emplace_back(X, it->second.second);
    }
  }
  const bool planar = ground_b.has_value();
  const int n = planar ? 3 : 6;
  Eigen::Vector3d g = Eigen::Vector3d::UnitZ(), e1 = Eigen::Vector3d::UnitX(), e2;
  if (planar) {
    g = ground_b->normal.normalized();
    e1 = (std::abs(g.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY());
    e1 = (e1 - g * g.dot(e1)).normalized();
  }
  e2 = g.cross(e1);
  long used = 0;
  for (int it = 0; it < o.point_refine_iterations; ++it) {
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
    used = 0;
    Eigen::VectorXd j(n);
    for (const auto& [X, paired] : pts) {
      const Eigen::Vector3d Y = b_from_a * X;
      cv::Point px;
      if (!Project(c.b.scene.calibration, lb.size(), Y, &px) || lb(px) != paired) continue;
      const auto bi = c.b_index.find(paired);
      const Plane& pl = c.pb[bi->second].plane;
      // Against b's measured point there, along b's plane normal (the plane's own fit error
      // stays out).
      const double zb = c.b.depth_m(px);
      if (!(zb > 0) || !std::isfinite(zb)) continue;
      const Eigen::Vector3d Xb = c.b.scene.calibration.BackProject(px.x, px.y, zb);
      const double r = pl.normal.dot(Y - Xb);
      if (std::abs(r) > o.point_refine_max_m) continue;
      const Eigen::Vector3d yxn = Y.cross(pl.normal);
      if (planar) {
        j << g.dot(yxn), pl.normal.dot(e1), pl.normal.dot(e2);
      } else {
        j << yxn, pl.normal;
      }
      const double q = r / o.point_refine_scale_m, w = 1.0 / (1.0 + q * q);
      h += w * j * j.transpose();
      rhs += w * r * j;
      ++used;
    }
    if (used < o.point_refine_min_points) return 0;
    h.diagonal().array() += 1e-9 * (h.trace() / n + 1e-12);
    const Eigen::VectorXd d = -h.ldlt().solve(rhs);
    if (!d.allFinite()) return 0;
    const Eigen::Vector3d w = planar ? Eigen::Vector3d(d[0] * g) : Eigen::Vector3d(d.head<3>());
    const Eigen::Vector3d t =
        planar ? Eigen::Vector3d(d[1] * e1 + d[2] * e2) : Eigen::Vector3d(d.tail<3>());
    const Eigen::Matrix3d dr = w.norm() > 0
                                   ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                   : Eigen::Matrix3d::Identity();
    b_from_a = Pose::FromRotationTranslation(dr * b_from_a.RotationMatrix(),
                                             dr * b_from_a.translation + t);
    if (d.norm() < 1e-9) break;
  }
  return used;
}

}  // namespace

double RegistrationError(const View& a, const View& b, const Pose& b_from_a,
                         const std::vector<PlanePair>& pairs, int step, long* points) {
  long n = 0;
  double sum = 0;
  const cv::Mat1i& lb = b.scene.plane_labels;
  const StereoCalibration& c = b.scene.calibration;
  if (!b.depth_m.empty() && !lb.empty()) {
    std::map<int, std::pair<Plane, Plane>> moved;  // b id -> (a's plane moved, b's plane)
    for (const PlanePair& p : pairs) {
      const ScenePlane* sa = a.scene.FindPlane(p.a);
      const ScenePlane* sb = b.scene.FindPlane(p.b);
      if (sa && sb) moved[p.b] = {sa->plane_in_cam.Transformed(b_from_a), sb->plane_in_cam};
    }
    for (int y = 0; y < lb.rows; y += step) {
      for (int x = 0; x < lb.cols; x += step) {
        const auto it = moved.find(lb(y, x));
        if (it == moved.end()) continue;
        const double z = b.depth_m(y, x);
        if (!(z > 0) || !std::isfinite(z)) continue;
        const Eigen::Vector3d X = c.BackProject(x, y, z);
        if (!OnPatch(it->second.second, X)) continue;  // points of b's patch only
        sum += std::abs(it->second.first.SignedDistance(X));
        ++n;
      }
    }
  }
  if (points) *points = n;
  return n ? sum / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN();
}

RegisterResult RegisterViews(const View& a, const View& b, const RegisterOptions& o,
                             const std::optional<Pose>& predicted) {
  o.Check();
  Context c{a, b, o, Patches(a, o, "a"), Patches(b, o, "b"), {}};
  for (std::size_t j = 0; j < c.pb.size(); ++j) c.b_index[c.pb[j].id] = static_cast<int>(j);
  RegisterResult res;
  const bool planar = a.ground_in_cam && b.ground_in_cam;
  res.dof = planar ? 3 : 6;
  // Candidate pairs by colour distribution.
  std::vector<std::pair<int, int>> cand;  // indices into pa, pb
  // A plane's normal turns by at most the rotation between the views and its offset changes by
  // at most the translation: pairs beyond are no candidates, whatever their colours.
  for (std::size_t i = 0; i < c.pa.size(); ++i) {
    for (std::size_t j = 0; j < c.pb.size(); ++j) {
      if (c.pa[i].plane.AngleToDeg(c.pb[j].plane) > o.max_rotation_deg ||
          std::abs(c.pa[i].plane.offset_m - c.pb[j].plane.offset_m) > o.max_translation_m) {
        continue;
      }
      if (Hellinger(c.pa[i].hist, c.pb[j].hist) <= o.max_colour_distance) {
        cand.emplace_back(static_cast<int>(i), static_cast<int>(j));
      }
    }
  }
  res.candidates = static_cast<int>(cand.size());
  const double cos_pair = std::cos(o.min_pair_angle_deg * kDeg);
  Pose best;
  std::vector<PlanePair> best_pairs;
  auto consider = [&](const Pose& m) {
    if (res.hypotheses >= o.max_hypotheses) return;
    if (m.RotationAngleDeg() > o.max_rotation_deg || m.translation.norm() > o.max_translation_m) {
      return;
    }
    ++res.hypotheses;
    std::vector<PlanePair> pairs = Agreeing(c, m);
    if (pairs.size() > best_pairs.size()) {
      best_pairs = std::move(pairs);
      best = m;
    }
  };
  Pose cam_b_from_ground_b, ground_a_from_cam_a;
  std::vector<Plane> ga, gb;  // planes in the ground frames (3 DOF)
  // The refined motion's parametrisation and parameters (empty when there was no refinement).
  std::function<Pose(const Eigen::VectorXd&)> motion_of;
  Eigen::VectorXd params;
  if (planar) {
    cam_b_from_ground_b = CamFromGround(*b.ground_in_cam);
    ground_a_from_cam_a = CamFromGround(*a.ground_in_cam).Inverse();
    const Pose ground_b_from_cam_b = cam_b_from_ground_b.Inverse();
    for (const Patch& p : c.pa) ga.push_back(p.plane.Transformed(ground_a_from_cam_a));
    for (const Patch& p : c.pb) gb.push_back(p.plane.Transformed(ground_b_from_cam_b));
    auto motion = [&](double th, double tx, double ty) {
      return cam_b_from_ground_b * PlanarMotion(th, tx, ty) * ground_a_from_cam_a;
    };
    // Vertical-ish planes only give a yaw and a translation.
    std::vector<std::pair<int, int>> vc;
    std::vector<double> yaw;
    for (const auto& [i, j] : cand) {
      const Eigen::Vector3d na = ga[i].normal, nb = gb[j].normal;
      if (std::abs(na.z()) > 0.5 || std::abs(nb.z()) > 0.5) continue;
      const double th =
          std::atan2(na.x() * nb.y() - na.y() * nb.x(), na.head<2>().dot(nb.head<2>()));
      if (std::abs(th) > o.max_rotation_deg * kDeg) continue;
      vc.emplace_back(i, j);
      yaw.push_back(th);
    }
    for (std::size_t p = 0; p < vc.size(); ++p) {
      for (std::size_t q = p + 1; q < vc.size(); ++q) {
        if (vc[p].first == vc[q].first || vc[p].second == vc[q].second) continue;
        if (std::abs(yaw[p] - yaw[q]) > 2 * o.agree_angle_deg * kDeg) continue;
        const Eigen::Vector2d n1 = gb[vc[p].second].normal.head<2>().normalized(),
                              n2 = gb[vc[q].second].normal.head<2>().normalized();
        if (std::abs(n1.dot(n2)) > cos_pair) continue;
        const double th = 0.5 * (yaw[p] + yaw[q]);
        // n' . t = d_a - d_b for both pairs, n' = R n_a (horizontal part).
        const Eigen::Rotation2Dd r(th);
        Eigen::Matrix2d m;
        Eigen::Vector2d rhs;
        const std::size_t k[2] = {p, q};
        for (int e = 0; e < 2; ++e) {
          const Eigen::Vector2d nn = r * ga[vc[k[e]].first].normal.head<2>();
          m.row(e) = nn.transpose();
          rhs[e] = ga[vc[k[e]].first].offset_m - gb[vc[k[e]].second].offset_m;
        }
        const Eigen::Vector2d t = m.colPivHouseholderQr().solve(rhs);
        if (!t.allFinite()) continue;
        consider(motion(th, t.x(), t.y()));
      }
    }
    if (res.hypotheses == 0) {
      // No two pairs with independent normals (parallel walls): single pairs, translated along
      // their normal only, so that the missing constraint is found and reported below.
      for (std::size_t p = 0; p < vc.size(); ++p) {
        const Eigen::Vector2d nn = Eigen::Rotation2Dd(yaw[p]) * ga[vc[p].first].normal.head<2>();
        const Eigen::Vector2d t =
            nn * (ga[vc[p].first].offset_m - gb[vc[p].second].offset_m) / nn.squaredNorm();
        consider(motion(yaw[p], t.x(), t.y()));
      }
    }
    if (static_cast<int>(best_pairs.size()) >= o.min_agreeing) {
      // Least squares over the agreeing pairs, then the agreement once more.
      const Pose g = cam_b_from_ground_b.Inverse() * best * ground_a_from_cam_a.Inverse();
      const double th0 = std::atan2(g.RotationMatrix()(1, 0), g.RotationMatrix()(0, 0));
      Eigen::VectorXd p0(3);
      p0 << th0, g.translation.x(), g.translation.y();
      motion_of = [motion](const Eigen::VectorXd& v) { return motion(v[0], v[1], v[2]); };
      params = RefineAgreeing(c, best_pairs, p0, motion_of);
      best = motion_of(params);
    }
  } else {
    for (std::size_t p = 0; p < cand.size(); ++p) {
      for (std::size_t q = p + 1; q < cand.size(); ++q) {
        for (std::size_t s = q + 1; s < cand.size() && res.hypotheses < o.max_hypotheses; ++s) {
          const auto& A = cand[p];
          const auto& B = cand[q];
          const auto& C = cand[s];
          if (A.first == B.first || A.first == C.first || B.first == C.first ||
              A.second == B.second || A.second == C.second || B.second == C.second) {
            continue;
          }
          Eigen::Matrix3d na, nb;
          na << c.pa[A.first].plane.normal, c.pa[B.first].plane.normal, c.pa[C.first].plane.normal;
          nb << c.pb[A.second].plane.normal, c.pb[B.second].plane.normal,
              c.pb[C.second].plane.normal;
          const double s2 = std::sin(o.min_pair_angle_deg * kDeg);
          if (std::abs(na.determinant()) < s2 * s2 * s2 ||
              std::abs(nb.determinant()) < s2 * s2 * s2) {
            continue;
          }
          // Rotation by Kabsch on the normals, translation from the offsets.
          const Eigen::JacobiSVD<Eigen::Matrix3d> svd(nb * na.transpose(),
                                                      Eigen::ComputeFullU | Eigen::ComputeFullV);
          Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
          if (r.determinant() < 0) {
            Eigen::Matrix3d u = svd.matrixU();
            u.col(2) *= -1;
            r = u * svd.matrixV().transpose();
          }
          bool consistent = true;
          for (int e = 0; e < 3; ++e) {
            consistent &= (r * na.col(e)).dot(nb.col(e)) >= std::cos(2 * o.agree_angle_deg * kDeg);
          }
          if (!consistent) continue;
          Eigen::Matrix3d m;
          Eigen::Vector3d rhs;
          const std::pair<int, int>* trip[3] = {&A, &B, &C};
          for (int e = 0; e < 3; ++e) {
            m.row(e) = (r * na.col(e)).transpose();
            rhs[e] = c.pa[trip[e]->first].plane.offset_m - c.pb[trip[e]->second].plane.offset_m;
          }
          const Eigen::Vector3d t = m.colPivHouseholderQr().solve(rhs);
          if (!t.allFinite()) continue;
          consider(Pose::FromRotationTranslation(r, t));
        }
      }
    }
    if (static_cast<int>(best_pairs.size()) >= o.min_agreeing) {
      const Eigen::Matrix3d start = best.RotationMatrix();
      motion_of = [start](const Eigen::VectorXd& v) {
        const Eigen::Vector3d w = v.head<3>();
        const Eigen::Matrix3d dr =
            w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                         : Eigen::Matrix3d::Identity();
        return Pose::FromRotationTranslation(dr * start, v.tail<3>());
      };
      Eigen::VectorXd p0(6);
      p0 << 0, 0, 0, best.translation;
      params = RefineAgreeing(c, best_pairs, p0, motion_of);
      best = motion_of(params);
    }
  }
  // The votes and the constraint tests are those of the pairs that agree with the refined
  // motion: a pair the refinement left outside the gate (a wall turned 3.4 degrees by a far box
  // face's yaw) no longer fixes anything.
  if (motion_of) {
    std::erase_if(best_pairs, [&](const PlanePair& p) {
      PlanePair q = p;
      return !Agrees(FindA(c, p.a), c.pb[c.b_index.at(p.b)], best, o, &q);
    });
  }
  res.votes = static_cast<int>(best_pairs.size());
  if (res.hypotheses == 0) {
    res.failure = planar ? "no pair of planes seen in both views stands off the ground"
                         : "fewer than three planes with independent normals are seen in both "
                           "views: the motion is not determined";
    return res;
  }
  if (res.votes < o.min_agreeing) {
    res.failure = "no motion is supported by " + std::to_string(o.min_agreeing) +
                  " agreeing planes (" + std::to_string(res.hypotheses) + " hypotheses from " +
                  std::to_string(res.candidates) + " candidate pairs; best " +
                  std::to_string(res.votes) + ")";
    return res;
  }
  // Is every direction of the translation constrained by the agreeing planes?
  std::vector<Eigen::Vector3d> normals;
  for (const PlanePair& p : best_pairs) {
    const Plane& t = c.pb[c.b_index.at(p.b)].plane;
    normals.push_back(planar ? t.Transformed(cam_b_from_ground_b.Inverse()).normal : t.normal);
  }
  const Eigen::Matrix3d to_a = planar ? (best.Inverse() * cam_b_from_ground_b).RotationMatrix()
                                      : best.Inverse().RotationMatrix();
  const WeakestConstraint share = Weakest(normals, nullptr, planar, to_a);
  res.weakest_share = share.trace > 0 ? share.lambda / share.trace : 0;
  res.weakest_direction = share.direction_in_a;
  bool free = res.weakest_share < o.min_constraint;
  std::vector<double> sigmas;
  for (const PlanePair& p : best_pairs) sigmas.push_back(StereoSigma(c, p));
  if (!free && !sigmas.empty() && sigmas.front() > 0) {
    // Planes from stereo: the translation's deviation along its least known direction, from the
    // planes' offsets' (decimetres at 10 m where millimetres at 1 m).
    const WeakestConstraint info = Weakest(normals, &sigmas, planar, to_a);
    res.weakest_sigma_m =
        info.lambda > 0 ? 1 / std::sqrt(info.lambda) : std::numeric_limits<double>::infinity();
    if (res.weakest_sigma_m > o.max_free_sigma_m) {
      free = true;
      res.weakest_direction = info.direction_in_a;
    }
  }
  res.b_from_a = best;
  res.pairs = best_pairs;
  for (PlanePair& p : res.pairs) {
    Agrees(FindA(c, p.a), c.pb[c.b_index.at(p.b)], best, o, &p);
  }
  if (free) {
    const Eigen::Vector3d& d = res.weakest_direction;
    const Eigen::Vector3d free_in_b = (best.RotationMatrix() * d).normalized();
    if (motion_of) {
      // The refinement left the free component where the winning hypothesis put it (metres off
      // when two nearly parallel walls made it), and planes not quite parallel to the direction
      // carried that error into the others. Solved again with it held at the predicted motion's
      // (none: no motion along it), the motion is right in every other direction.
      const double held = predicted ? predicted->translation.dot(free_in_b) : 0.0;
      // Without the far planes that seemed to fix the direction: held elsewhere, their
      // decimetres of disagreement would turn the motion.
      std::vector<PlanePair> near;
      for (std::size_t k = 0; k < best_pairs.size(); ++k) {
        if (!(sigmas[k] > o.max_free_sigma_m)) near.push_back(best_pairs[k]);
      }
      params = Refine(c, near, params, motion_of, Hold{free_in_b, held});
      best = motion_of(params);
      res.b_from_a = best;
      for (PlanePair& p : res.pairs) Agrees(FindA(c, p.a), c.pb[c.b_index.at(p.b)], best, o, &p);
    }
    if (const auto aligned = AlignByImage(a, b, o, best, free_in_b, predicted, &res)) {
      // The image determines what the planes left free.
      best = *aligned;
      res.b_from_a = best;
      res.photometric = true;
      for (PlanePair& p : res.pairs) Agrees(FindA(c, p.a), c.pb[c.b_index.at(p.b)], best, o, &p);
      res.registration_error_m =
          RegistrationError(a, b, best, res.pairs, o.error_step_px, &res.error_points);
      res.success = true;
      return res;
    }
    char why[120];
    if (res.weakest_share < o.min_constraint) {
      std::snprintf(why, sizeof why, "share %.3f of the constraint", res.weakest_share);
    } else {
      std::snprintf(why, sizeof why, "only far planes fix it, to %.2f m", res.weakest_sigma_m);
    }
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  "the planes leave the motion along (%.2f, %.2f, %.2f) in camera a "
                  "unconstrained (%s)%s",
                  d.x(), d.y(), d.z(), why,
                  o.photometric.iterations > 0 && !a.image.empty() && !b.image.empty()
                      ? ", and the images do not determine it"
                      : "");
    res.failure = buf;
    res.unconstrained = true;
    return res;
  }
  res.registration_error_m =
      RegistrationError(a, b, best, res.pairs, o.error_step_px, &res.error_points);
  if (o.point_refine_iterations > 0 && !a.depth_m.empty() && !b.depth_m.empty()) {
    // Kept when it lowers the paper's error: a's moved patches against b's measured points,
    // not the residual the refinement minimised (b's points along b's plane normals).
    Pose refined = best;
    const long used =
        PointToPlaneRefine(c, res.pairs, planar ? b.ground_in_cam : std::nullopt, refined);
    long points = 0;
    const double err = RegistrationError(a, b, refined, res.pairs, o.error_step_px, &points);
    if (used > 0 && err < res.registration_error_m) {
      res.b_from_a = refined;
      res.registration_error_m = err;
      res.error_points = points;
      res.refine_points = used;
      for (PlanePair& p : res.pairs) {
        Agrees(FindA(c, p.a), c.pb[c.b_index.at(p.b)], refined, o, &p);
      }
    }
  }
  if (const auto aligned = AlignByImage(a, b, o, res.b_from_a, std::nullopt, predicted, &res)) {
    long points = 0;
    const double err = RegistrationError(a, b, *aligned, res.pairs, o.error_step_px, &points);
    // With range data the paper's error is the judge, as for the point refinement: within the
    // noise of its mean when the image gave the alignment enough pixels, else strictly.
    const double rise =
        res.photometric_points >= o.photometric_free_min_points ? o.photometric_max_error_rise : 0;
    if (!std::isfinite(res.registration_error_m) || err <= (1 + rise) * res.registration_error_m) {
      res.b_from_a = *aligned;
      res.registration_error_m = err;
      res.error_points = points;
      res.photometric = true;
      for (PlanePair& p : res.pairs) {
        Agrees(FindA(c, p.a), c.pb[c.b_index.at(p.b)], *aligned, o, &p);
      }
    }
  }
  res.success = true;
  return res;
}

bool RangeMeasured(const View& v) {
  return !v.depth_m.empty() || v.scene.measured_from == MeasuredFrom::kRange ||
         v.scene.measured_from == MeasuredFrom::kTruth;
}

double StereoOffsetSigmaM(const StereoCalibration& calibration, const Plane& plane,
                          const Eigen::Vector3d& centroid, double sigma_px) {
  const double fb = calibration.fx * calibration.baseline_m;
  if (!(fb > 0)) return 0;
  return sigma_px * std::abs(centroid.z() * plane.offset_m) / fb;
}

}  // namespace stereoplanes::registration
