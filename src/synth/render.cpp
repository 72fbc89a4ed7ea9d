// The ray caster: for every sample the nearest rectangle along the ray, Lambertian shading from
// one point light plus ambient light, procedural textures fixed to the surface (so both cameras
// see the same texture), anti-aliasing by supersampling, then sensor noise and a right-camera
// gain. Ground truth is taken at the pixel centres, where it is exact.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <opencv2/core/utility.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/scene_geometry.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::synth {
namespace {

using Eigen::Vector3d;
constexpr float kInf = std::numeric_limits<float>::infinity();

std::uint64_t Mix(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::uint64_t Hash(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0, std::uint64_t d = 0) {
  return Mix(Mix(Mix(Mix(a) ^ b) ^ c) ^ d);
}

double Unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

// Smooth value noise in [0, 1] on a lattice of cell size 1.
double ValueNoise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  auto at = [&](std::int64_t i, std::int64_t k) {
    return Unit(Hash(seed, static_cast<std::uint64_t>(i), static_cast<std::uint64_t>(k)));
  };
  const double a = at(ix, iy), b = at(ix + 1, iy), c = at(ix, iy + 1), d = at(ix + 1, iy + 1);
  return (a + (b - a) * sx) * (1 - sy) + (c + (d - c) * sx) * sy;
}

// Reflectance factor of a texture at surface coordinates (s, t) metres, around 1.
double TextureFactor(const Surface& surf, double s, double t, std::uint64_t seed) {
  const double cell = surf.texture_scale_m;
  switch (surf.texture) {
    case Texture::kNone:
      return 1.0;
    case Texture::kWeak:
      return 1.0 + 0.06 * (ValueNoise(s / (4 * cell), t / (4 * cell), seed) - 0.5);
    case Texture::kStrong: {
      // Octaves from a quarter cell to nine cells, so the surface has texture at close range.
      const double n = 0.25 * ValueNoise(s / (0.25 * cell), t / (0.25 * cell), seed + 3) +
                       0.35 * ValueNoise(s / cell, t / cell, seed) +
                       0.25 * ValueNoise(s / (3 * cell), t / (3 * cell), seed + 1) +
                       0.15 * ValueNoise(s / (9 * cell), t / (9 * cell), seed + 2);
      return 1.0 + 1.1 * (n - 0.5);
    }
    case Texture::kBricks: {
      const double bh = cell, bw = 2.6 * cell, mortar = 0.14 * cell;
      const double row = std::floor(t / bh);
      const double shifted = s / bw + (static_cast<std::int64_t>(row) % 2 != 0 ? 0.5 : 0.0);
      const double col = std::floor(shifted);
      const double in_t = t - row * bh, in_s = (shifted - col) * bw;
      if (in_t < mortar || in_s < mortar) return 1.25;
      const double brick = Unit(
          Hash(seed, static_cast<std::uint64_t>(row + 1e6), static_cast<std::uint64_t>(col + 1e6)));
      return 0.75 + 0.3 * brick +
             0.12 * (ValueNoise(s / (0.3 * cell), t / (0.3 * cell), seed) - 0.5);
    }
  }
  return 1.0;
}

struct Hit {
  int surface = -1;
  double t = std::numeric_limits<double>::infinity();  // ray parameter (= camera depth)
  double s = 0, r = 0;                                 // surface coordinates
};

class Caster {
 public:
  explicit Caster(const SynthScene& scene) : scene_(scene) {
    for (const Surface& s : scene.surfaces) {
      normals_.push_back(s.u.cross(s.v));
      offsets_.push_back(normals_.back().dot(s.origin_in_world));
    }
  }

  // Nearest hit of origin + t dir, t > 0.
  Hit Cast(const Vector3d& origin, const Vector3d& dir) const {
    Hit best;
    for (std::size_t i = 0; i < normals_.size(); ++i) {
      const double denom = normals_[i].dot(dir);
      if (std::abs(denom) < 1e-12) continue;
      const double t = (offsets_[i] - normals_[i].dot(origin)) / denom;
      if (!(t > 1e-6) || t >= best.t) continue;
      const Surface& s = scene_.surfaces[i];
      const Vector3d rel = origin + t * dir - s.origin_in_world;
      const double su = rel.dot(s.u), sv = rel.dot(s.v);
      if (std::abs(su) > s.half_u_m || std::abs(sv) > s.half_v_m) continue;
      best = {static_cast<int>(i), t, su, sv};
    }
    return best;
  }

  // Radiance (BGR, 0..255 scale before noise) of a hit seen from `eye`.
  Vector3d Shade(const Hit& h, const Vector3d& eye, const Vector3d& dir) const {
    if (h.surface < 0) return Vector3d(20, 20, 20);
    const Surface& s = scene_.surfaces[h.surface];
    const Vector3d p = eye + h.t * dir;
    Vector3d n = normals_[h.surface];
    if (n.dot(dir) > 0) n = -n;  // the side facing the viewer
    const Vector3d to_light = scene_.light_in_world - p;
    const double dist = to_light.norm();
    const double lambert = std::max(0.0, n.dot(to_light / dist));
    const double falloff = 1.0 / (1.0 + (dist / 4.0) * (dist / 4.0));
    const double light = scene_.ambient + (1.0 - scene_.ambient) * 1.6 * lambert * falloff;
    const std::uint64_t tex_seed =
        Hash(scene_.options.seed, 7777, static_cast<std::uint64_t>(h.surface));
    return s.albedo_bgr * (light * TextureFactor(s, h.s, h.r, tex_seed));
  }

 private:
  const SynthScene& scene_;
  std::vector<Vector3d> normals_;
  std::vector<double> offsets_;
};

// Gaussian noise from a counter-based hash: independent of the evaluation order (threads).
double GaussianAt(std::uint64_t key) {
  const double u1 = std::max(Unit(Mix(key)), 1e-300), u2 = Unit(Mix(key ^ 0xABCDEF12345ull));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

struct ViewMaps {
  cv::Mat3b image;
  cv::Mat1f depth;
  cv::Mat1i labels;
};

ViewMaps RenderView(const SynthScene& scene, const Caster& caster, const Pose& world_from_cam,
                    int frame, int camera, double gain, double bias) {
  const SynthOptions& o = scene.options;
  const StereoCalibration& c = scene.calibration;
  ViewMaps v{cv::Mat3b(o.height, o.width), cv::Mat1f(o.height, o.width),
             cv::Mat1i(o.height, o.width)};
  const Eigen::Matrix3d r = world_from_cam.RotationMatrix();
  const Vector3d eye = world_from_cam.translation;
  const int ss = o.supersample;
  cv::parallel_for_(cv::Range(0, o.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < o.width; ++x) {
        const Vector3d centre_dir = r * c.Ray(x, y);
        const Hit centre = caster.Cast(eye, centre_dir);
        v.depth(y, x) = centre.surface >= 0 ? static_cast<float>(centre.t) : kInf;
        v.labels(y, x) = centre.surface;
        Vector3d sum = Vector3d::Zero();
        for (int sy = 0; sy < ss; ++sy) {
          for (int sx = 0; sx < ss; ++sx) {
            // An n-rooks pattern: each of the ss^2 samples has its own column and row of the
            // ss^2 x ss^2 sub-grid, so that a vertical or horizontal edge's coverage takes ss^2 + 1
            // levels (a plain ss x ss grid quantises it to 1 / ss of a pixel, which sub-pixel
            // methods would see) with no sampling noise.
            const int n = ss * ss;
            const double px = x + (sx * ss + sy + 0.5) / n - 0.5;
            const double py = y + (sy * ss + sx + 0.5) / n - 0.5;
            const Vector3d dir = ss == 1 ? centre_dir : Vector3d(r * c.Ray(px, py));
            const Hit h = ss == 1 ? centre : caster.Cast(eye, dir);
            sum += caster.Shade(h, eye, dir);
          }
        }
        sum /= ss * ss;
        for (int ch = 0; ch < 3; ++ch) {
          const std::uint64_t key = Hash(o.seed, static_cast<std::uint64_t>(frame) * 4 + camera,
                                         static_cast<std::uint64_t>(y) * 65536 + x, ch);
          const double value = gain * sum[ch] + bias + o.noise_sigma * GaussianAt(key);
          v.image(y, x)[ch] = cv::saturate_cast<uchar>(std::lround(value));
        }
      }
    }
  });
  return v;
}

cv::Mat1f DisparityFromDepth(const cv::Mat1f& depth, const StereoCalibration& c) {
  cv::Mat1f d(depth.size());
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth(y, x);
      d(y, x) = std::isfinite(z) ? static_cast<float>(c.DisparityFromDepth(z)) : kInf;
    }
  }
  return d;
}

}  // namespace

RenderedFrame RenderFrame(const SynthScene& scene, int index) {
  if (index < 0 || index >= static_cast<int>(scene.world_from_cam.size())) {
    ThrowInvalidArgument("RenderFrame: frame " + std::to_string(index) + " is out of range [0, " +
                         std::to_string(scene.world_from_cam.size()) + ")");
  }
  const Caster caster(scene);
  const SynthOptions& o = scene.options;
  RenderedFrame f;
  f.world_from_cam = scene.world_from_cam[index];
  Pose cam_from_right;  // the right camera sits at +baseline along the left camera's x
  cam_from_right.translation = Vector3d(scene.calibration.baseline_m, 0, 0);
  const Pose world_from_right = f.world_from_cam * cam_from_right;
  ViewMaps left = RenderView(scene, caster, f.world_from_cam, index, 0, 1.0, 0.0);
  ViewMaps right =
      RenderView(scene, caster, world_from_right, index, 1, o.right_gain, o.right_bias);
  f.left = left.image;
  f.right = right.image;
  f.depth_m = left.depth;
  f.disparity_left = DisparityFromDepth(left.depth, scene.calibration);
  f.disparity_right = DisparityFromDepth(right.depth, scene.calibration);

  PlanarScene& gt = f.scene;
  gt.calibration = scene.calibration;
  gt.measured_from = MeasuredFrom::kTruth;
  gt.plane_labels = left.labels;
  const Pose cam_from_world = f.world_from_cam.Inverse();
  gt.up_in_cam = cam_from_world.rotation * Vector3d::UnitZ();
  std::vector<int> count(scene.surfaces.size(), 0);
  for (int l : left.labels) {
    if (l >= 0) ++count[l];
  }
  for (std::size_t i = 0; i < scene.surfaces.size(); ++i) {
    if (count[i] == 0) continue;
    const Surface& s = scene.surfaces[i];
    const Vector3d n = s.u.cross(s.v);
    const auto plane_in_world = Plane::FromNormalOffset(n, -n.dot(s.origin_in_world));
    SP_CHECK(plane_in_world.has_value());
    ScenePlane p;
    p.id = static_cast<int>(i);
    p.name = s.name;
    p.plane_in_cam = plane_in_world->Transformed(cam_from_world);
    p.confidence = 1.0;
    gt.planes.push_back(p);
  }
  DescribeScene(SceneGeometryOptions{}, gt);
  return f;
}

cv::Mat1f SparsifyDepth(const cv::Mat1f& depth_m, double keep, double outliers, std::uint64_t seed,
                        double outlier_min_m, double outlier_max_m) {
  cv::Mat1f out(depth_m.size(), 0.0f);
  for (int i = 0; i < static_cast<int>(depth_m.total()); ++i) {
    const float z = depth_m(i);
    const auto k = static_cast<std::uint64_t>(i);
    if (!std::isfinite(z) || !(z > 0) || Unit(Hash(seed, k, 1)) >= keep) continue;
    out(i) = Unit(Hash(seed, k, 2)) < outliers
                 ? static_cast<float>(outlier_min_m +
                                      (outlier_max_m - outlier_min_m) * Unit(Hash(seed, k, 3)))
                 : z;
  }
  return out;
}

cv::Mat1f SensorDepth(const cv::Mat1f& depth_m, std::uint64_t seed, double max_range_m) {
  std::mt19937 rng(static_cast<std::mt19937::result_type>(seed));
  std::normal_distribution<double> unit(0.0, 1.0);
  cv::Mat1f out = depth_m.clone();
  for (float& z : out) {
    if (!(z > 0) || !std::isfinite(z)) continue;
    const double zd = z;
    if (zd > max_range_m) {
      z = 0;
      continue;
    }
    const double sigma = 0.0012 + 0.0019 * (zd - 0.4) * (zd - 0.4);
    z = static_cast<float>(std::round((zd + sigma * unit(rng)) * 1000.0) / 1000.0);
  }
  return out;
}

}  // namespace stereoplanes::synth
