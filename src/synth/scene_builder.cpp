// Scene families of the synthetic renderer: rooms, corridors, a wall seen by a climbing robot and
// a table seen by an arm camera. Sizes and positions are jittered by the seed so that a test can
// draw many different scenes of one family.
#include <cmath>
#include <numbers>
#include <random>

#include "stereoplanes/core/error.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::synth {
namespace {

using Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

const Vector3d kX = Vector3d::UnitX(), kY = Vector3d::UnitY(), kZ = Vector3d::UnitZ();

// Uniform jitter from a seeded engine (std::mt19937_64 is fully specified by the standard; the
// value is taken from raw draws so that no library distribution is involved).
class Jitter {
 public:
  explicit Jitter(std::uint64_t seed) : engine_(seed * 0x9E3779B97F4A7C15ull + 17) {}
  /// Uniform in [lo, hi].
  double Uniform(double lo, double hi) {
    const double u = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    return lo + (hi - lo) * u;
  }
  /// value * (1 + Uniform(-rel, rel)).
  double Around(double value, double rel) { return value * (1.0 + Uniform(-rel, rel)); }

 private:
  std::mt19937_64 engine_;
};

struct Palette {
  TextureMode mode;
  // The texture a surface of a given role gets under each mode.
  Texture For(Texture mixed_choice) const {
    switch (mode) {
      case TextureMode::kNone:
        return Texture::kNone;
      case TextureMode::kWeak:
        return Texture::kWeak;
      case TextureMode::kStrong:
        return mixed_choice == Texture::kBricks ? Texture::kBricks : Texture::kStrong;
      case TextureMode::kMixed:
        break;
    }
    return mixed_choice;
  }
};

class Builder {
 public:
  Builder(SynthScene& scene, Palette palette) : scene_(scene), palette_(palette) {}

  /// A rectangle centred at `centre` with outward normal `normal` and first axis `axis_u`.
  void Rect(const std::string& name, const Vector3d& centre, const Vector3d& normal,
            const Vector3d& axis_u, double half_u, double half_v, const Vector3d& albedo,
            Texture mixed_texture, double texture_scale = 0.05) {
    Surface s;
    s.name = name;
    s.origin_in_world = centre;
    s.u = axis_u.normalized();
    s.v = normal.normalized().cross(s.u);
    s.half_u_m = half_u;
    s.half_v_m = half_v;
    s.albedo_bgr = albedo;
    s.texture = palette_.For(mixed_texture);
    s.texture_scale_m = texture_scale;
    scene_.surfaces.push_back(s);
  }

  /// An axis-aligned (up to a yaw about z) box standing on z = base_z. Its bottom face is left
  /// out when it stands on something (it cannot be seen).
  void Box(const std::string& name, const Vector3d& bottom_centre, const Vector3d& size,
           double yaw_deg, const Vector3d& albedo, Texture mixed_texture, bool with_bottom,
           bool with_back = true) {
    const double yaw = yaw_deg * kPi / 180.0;
    const Vector3d ex(std::cos(yaw), std::sin(yaw), 0), ey(-std::sin(yaw), std::cos(yaw), 0);
    const Vector3d c = bottom_centre + 0.5 * size.z() * kZ;
    const double hx = 0.5 * size.x(), hy = 0.5 * size.y(), hz = 0.5 * size.z();
    // Faces get slightly different albedos, as real boxes do under paint and wear.
    Rect(name + ".top", c + hz * kZ, kZ, ex, hx, hy, albedo, mixed_texture);
    Rect(name + ".front", c - hy * ey, -ey, ex, hx, hz, albedo * 0.97, mixed_texture);
    if (with_back) Rect(name + ".back", c + hy * ey, ey, -ex, hx, hz, albedo * 0.95, mixed_texture);
    Rect(name + ".left", c - hx * ex, -ex, -ey, hy, hz, albedo * 0.92, mixed_texture);
    Rect(name + ".right", c + hx * ex, ex, ey, hy, hz, albedo * 0.9, mixed_texture);
    if (with_bottom)
      Rect(name + ".bottom", c - hz * kZ, -kZ, ex, hx, hy, albedo * 0.8, mixed_texture);
  }

  /// Floor, ceiling and four walls of the box x in [x0, x1], y in [y0, y1], z in [0, h].
  void Room(double x0, double x1, double y0, double y1, double h, Jitter& j) {
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1), hx = 0.5 * (x1 - x0),
                 hy = 0.5 * (y1 - y0), hz = 0.5 * h;
    Rect("floor", {cx, cy, 0}, kZ, kX, hx, hy, Vector3d(95, 125, 160) * j.Around(1, 0.1),
         Texture::kStrong, 0.04);
    Rect("ceiling", {cx, cy, h}, -kZ, kX, hx, hy, Vector3d(235, 235, 235), Texture::kNone);
    Rect("wall_west", {x0, cy, hz}, kX, kY, hy, hz, Vector3d(200, 215, 222) * j.Around(1, 0.05),
         Texture::kNone);
    Rect("wall_east", {x1, cy, hz}, -kX, kY, hy, hz, Vector3d(170, 200, 205) * j.Around(1, 0.05),
         Texture::kBricks, 0.075);
    Rect("wall_north", {cx, y1, hz}, -kY, kX, hx, hz, Vector3d(185, 190, 230) * j.Around(1, 0.05),
         Texture::kNone);
    Rect("wall_south", {cx, y0, hz}, kY, kX, hx, hz, Vector3d(205, 205, 205), Texture::kNone);
  }

 private:
  SynthScene& scene_;
  Palette palette_;
};

Eigen::Matrix3d AxisAngle(const Vector3d& axis, double deg) {
  return Eigen::AngleAxisd(deg * kPi / 180.0, axis.normalized()).toRotationMatrix();
}

// Camera rotation whose optical axis is `forward` and whose image "down" is `down` (world).
Eigen::Matrix3d LookRotation(const Vector3d& forward, const Vector3d& down) {
  Eigen::Matrix3d r;
  const Vector3d z = forward.normalized();
  const Vector3d y = (down - down.dot(z) * z).normalized();
  r.col(0) = y.cross(z);
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

// Poses along a straight path with a yaw that swings one way for the first half and back.
std::vector<Pose> Trajectory(const SynthOptions& o, const Vector3d& start,
                             const Eigen::Matrix3d& base_rotation, const Vector3d& support_up) {
  std::vector<Pose> poses;
  Vector3d position = start;
  double yaw = 0;
  for (int k = 0; k < o.frames; ++k) {
    if (k > 0) {
      yaw += (k <= o.frames / 2 ? 1 : -1) * o.yaw_step_deg;
      const Vector3d forward = AxisAngle(support_up, yaw) * base_rotation.col(2);
      const Vector3d along = (forward - forward.dot(support_up) * support_up).normalized();
      position += o.step_m * along;
    }
    const Eigen::Matrix3d pitch = AxisAngle(Vector3d::UnitX(), -o.pitch_deg);
    const Eigen::Matrix3d r = AxisAngle(support_up, yaw) * base_rotation * pitch;
    poses.push_back(Pose::FromRotationTranslation(r, position));
  }
  return poses;
}

}  // namespace

const char* ToString(SceneFamily f) {
  switch (f) {
    case SceneFamily::kRoom:
      return "room";
    case SceneFamily::kCorridor:
      return "corridor";
    case SceneFamily::kWall:
      return "wall";
    case SceneFamily::kArm:
      return "arm";
  }
  return "room";
}

const char* ToString(TextureMode t) {
  switch (t) {
    case TextureMode::kNone:
      return "none";
    case TextureMode::kWeak:
      return "weak";
    case TextureMode::kStrong:
      return "strong";
    case TextureMode::kMixed:
      return "mixed";
  }
  return "mixed";
}

SceneFamily SceneFamilyFromString(const std::string& s) {
  for (auto f :
       {SceneFamily::kRoom, SceneFamily::kCorridor, SceneFamily::kWall, SceneFamily::kArm}) {
    if (s == ToString(f)) return f;
  }
  ThrowInvalidArgument("scene family '" + s + "' is not one of room, corridor, wall, arm");
}

TextureMode TextureModeFromString(const std::string& s) {
  for (auto t :
       {TextureMode::kNone, TextureMode::kWeak, TextureMode::kStrong, TextureMode::kMixed}) {
    if (s == ToString(t)) return t;
  }
  ThrowInvalidArgument("texture '" + s + "' is not one of none, weak, strong, mixed");
}

void SynthOptions::Check() const {
  CheckOption(width >= 16 && width <= 8192, "SynthOptions.width", width, "must be in [16, 8192]");
  CheckOption(height >= 16 && height <= 8192, "SynthOptions.height", height,
              "must be in [16, 8192]");
  CheckOption(std::isfinite(fx) && fx > 0, "SynthOptions.fx", fx, "must be > 0");
  CheckOption(std::isfinite(baseline_m) && baseline_m >= 0 && baseline_m <= 10,
              "SynthOptions.baseline_m", baseline_m, "must be in [0, 10] (0 = family default)");
  CheckOption(frames >= 1 && frames <= 10000, "SynthOptions.frames", frames,
              "must be in [1, 10000]");
  CheckOption(std::isfinite(step_m) && step_m >= 0 && step_m <= 1, "SynthOptions.step_m", step_m,
              "must be in [0, 1]");
  CheckOption(std::isfinite(yaw_step_deg) && std::abs(yaw_step_deg) <= 10,
              "SynthOptions.yaw_step_deg", yaw_step_deg, "must be in [-10, 10]");
  CheckOption(std::isfinite(camera_height_m) && camera_height_m >= 0 && camera_height_m <= 2,
              "SynthOptions.camera_height_m", camera_height_m,
              "must be in [0, 2] (0 = family default)");
  CheckOption(std::isfinite(pitch_deg) && std::abs(pitch_deg) < 80, "SynthOptions.pitch_deg",
              pitch_deg, "must be in (-80, 80)");
  CheckOption(std::isfinite(noise_sigma) && noise_sigma >= 0 && noise_sigma <= 50,
              "SynthOptions.noise_sigma", noise_sigma, "must be in [0, 50]");
  CheckOption(std::isfinite(right_gain) && right_gain >= 0.5 && right_gain <= 2,
              "SynthOptions.right_gain", right_gain, "must be in [0.5, 2]");
  CheckOption(std::isfinite(right_bias) && std::abs(right_bias) <= 50, "SynthOptions.right_bias",
              right_bias, "must be in [-50, 50]");
  CheckOption(std::isfinite(object_distance_m) &&
                  (object_distance_m == 0 || (object_distance_m >= 0.1 && object_distance_m <= 2)),
              "SynthOptions.object_distance_m", object_distance_m,
              "must be 0 (table layout) or in [0.1, 2] metres");
  CheckOption(object_distance_m == 0 || family == SceneFamily::kArm,
              "SynthOptions.object_distance_m", object_distance_m, "is for the arm family only");
  CheckOption(supersample >= 1 && supersample <= 8, "SynthOptions.supersample", supersample,
              "must be in [1, 8]");
}

double SynthOptions::EffectiveBaseline() const {
  if (baseline_m > 0) return baseline_m;
  return family == SceneFamily::kArm ? 0.065 : 0.12;
}

SynthScene MakeScene(const SynthOptions& o) {
  o.Check();
  SynthScene scene;
  scene.options = o;
  StereoCalibration& c = scene.calibration;
  c.fx = c.fy = o.fx;
  c.cx = 0.5 * (o.width - 1);
  c.cy = 0.5 * (o.height - 1);
  c.baseline_m = o.EffectiveBaseline();
  c.width = o.width;
  c.height = o.height;
  Jitter j(o.seed);
  Builder b(scene, Palette{o.texture});
  const Vector3d brown(60, 90, 140), grey_blue(170, 150, 120), wood(70, 120, 170),
      cardboard(90, 150, 190);
  Vector3d start;
  Eigen::Matrix3d base;
  Vector3d support_up = kZ;
  switch (o.family) {
    case SceneFamily::kRoom:
    case SceneFamily::kWall: {
      const double w = j.Around(5.0, 0.1), depth_end = j.Around(6.0, 0.1), h = j.Around(2.6, 0.05);
      b.Room(-w / 2, w / 2, -1.0, depth_end, h, j);
      b.Rect("door", {j.Around(0.8, 0.3), depth_end - 0.03, 1.0}, -kY, kX, 0.45, 1.0, brown,
             Texture::kWeak);
      b.Box("cabinet", {-w / 2 + 0.3, j.Around(3.5, 0.1), 0}, {0.6, 1.0, 1.8}, 0, grey_blue,
            Texture::kNone, false, false);
      const Vector3d table(j.Around(1.1, 0.1), j.Around(2.6, 0.1), 0);
      b.Box("table", table + Vector3d(0, 0, 0.71), {1.2, 0.8, 0.04}, 0, wood, Texture::kWeak, true);
      for (int sx : {-1, 1}) {
        for (int sy : {-1, 1}) {
          b.Box("table.leg" + std::to_string((sx + 1) + (sy + 1) / 2),
                table + Vector3d(sx * 0.55, sy * 0.35, 0), {0.05, 0.05, 0.71}, 0, wood * 0.8,
                Texture::kNone, false);
        }
      }
      b.Box("box1", {j.Around(-0.7, 0.2), j.Around(2.0, 0.1), 0}, {0.5, 0.4, 0.35},
            j.Uniform(10, 30), cardboard, Texture::kStrong, false);
      b.Box("box2", {j.Around(0.4, 0.2), j.Around(4.3, 0.05), 0}, {0.6, 0.6, 0.6},
            j.Uniform(-20, -5), cardboard * 0.9, Texture::kWeak, false);
      scene.light_in_world = Vector3d(0.3, 2.5, h - 0.1);
      if (o.family == SceneFamily::kRoom) {
        const double height = o.camera_height_m > 0 ? o.camera_height_m : 0.25;
        start = Vector3d(j.Uniform(-0.3, 0.3), 0.0, height);
        base = LookRotation(kY, -kZ);
      } else {
        // A climbing robot on the west wall: its support normal is +x, it looks north along the
        // wall with the wall at the bottom of the image.
        const double height = o.camera_height_m > 0 ? o.camera_height_m : 0.12;
        start = Vector3d(-w / 2 + height, 0.3, j.Around(1.1, 0.1));
        base = LookRotation(kY, -kX);
        support_up = kX;
      }
      break;
    }
    case SceneFamily::kCorridor: {
      const double w = j.Around(2.0, 0.1), len = 20.0, h = j.Around(2.5, 0.05);
      b.Room(-w / 2, w / 2, -1.0, len, h, j);
      for (int k = 0; k < 4; ++k) {
        const double y = 2.0 + 4.0 * k + j.Uniform(-0.4, 0.4);
        const bool west = k % 2 == 0;
        const double x = west ? -w / 2 + 0.03 : w / 2 - 0.03;
        b.Rect("door" + std::to_string(k + 1), {x, y, 1.0}, west ? kX : -kX, kY, 0.45, 1.0,
               brown * j.Around(1, 0.1), Texture::kWeak);
      }
      b.Box("box1", {w / 2 - 0.35, j.Around(5.0, 0.1), 0}, {0.5, 0.6, 0.45}, 0, cardboard,
            Texture::kStrong, false);
      scene.light_in_world = Vector3d(0, 4.0, h - 0.1);
      const double height = o.camera_height_m > 0 ? o.camera_height_m : 0.25;
      start = Vector3d(j.Uniform(-0.3, 0.3), 0.0, height);
      base = LookRotation(kY, -kZ);
      break;
    }
    case SceneFamily::kArm: {
      const double table_z = 0.75;
      b.Room(-2.0, 2.0, -1.5, 2.5, 2.6, j);
      if (o.object_distance_m > 0) {
        // The ranging layout (seed 002): a horizontal rig centred on x = 0, looking north.
        const double dist = o.object_distance_m, half_b = 0.5 * c.baseline_m;
        const double tan_half_fov = c.cx / c.fx;
        b.Box("table", {0, 1.0, table_z - 0.04}, {3.0, 2.4, 0.04}, 0, wood, Texture::kWeak, true);
        const Vector3d colours[] = {{40, 40, 200}, {200, 80, 40}, {60, 180, 60}, {160, 60, 160}};
        auto hue = [&](int k) { return colours[k] * j.Around(1, 0.08); };
        // Each object's bottom centre is given by its front face's centre line.
        auto object = [&](int k, double x, double front_y, const Vector3d& size) {
          b.Box("object" + std::to_string(k + 1), {x, front_y + 0.5 * size.y(), table_z}, size, 0,
                hue(k), k == 3 ? Texture::kWeak : Texture::kNone, false);
        };
        // All objects are flat, 0.3 mm (cards, paper targets): a deeper object seen off its axis
        // shows a side face, a silhouette side is then its back edge, and the outline's range
        // exceeds the front's by the depth (3 mm made 1 % at 29 cm, 1 mm 0.55 % at 18 cm).
        // object1: between the cameras, its front face at `dist`.
        object(0, 0.0, dist, {0.05, 0.0003, 0.06});
        // object2: behind object1, its left half hidden in the left view (on the ray from the
        // left camera past object1's right edge) but whole in the right view.
        const double y2 = 1.5 * dist + 0.05;
        object(1, -half_b + (0.025 + half_b) * y2 / dist, y2, {0.05, 0.0003, 0.08});
        // object3: 90 % inside the left image's left border (about 35 % inside the right
        // image's).
        const double y3 = 1.2 * dist, w3 = 0.12;
        object(2, -half_b - tan_half_fov * y3 + 0.4 * w3, y3, {w3, 0.0003, 0.05});
        // object4: to the right, fully visible.
        const double y4 = 0.8 * dist + 0.2;
        object(3, -half_b + 0.85 * tan_half_fov * y4, y4, {0.05, 0.0003, 0.05});
        scene.light_in_world = Vector3d(0.3, -0.5, 2.0);
        const double height = o.camera_height_m > 0 ? o.camera_height_m : 0.03;
        start = Vector3d(-half_b, 0.0, table_z + height);
        base = LookRotation(kY, -kZ);
        break;
      }
      b.Box("table", {0, 0.5, table_z - 0.04}, {1.6, 1.2, 0.04}, 0, wood, Texture::kWeak, true);
      const Vector3d colours[] = {
          {40, 40, 200}, {200, 80, 40}, {60, 180, 60}, {30, 200, 220}, {160, 60, 160}};
      for (int k = 0; k < 5; ++k) {
        const Vector3d size(j.Uniform(0.05, 0.12), j.Uniform(0.05, 0.12), j.Uniform(0.04, 0.12));
        const Vector3d pos(-0.3 + 0.15 * k + j.Uniform(-0.03, 0.03), 0.35 + j.Uniform(-0.1, 0.2),
                           table_z);
        b.Box("object" + std::to_string(k + 1), pos, size, j.Uniform(-30, 30), colours[k],
              k % 2 ? Texture::kWeak : Texture::kNone, false);
      }
      scene.light_in_world = Vector3d(0.2, 0.3, 2.4);
      const double height = o.camera_height_m > 0 ? o.camera_height_m : 0.45;
      start = Vector3d(0, 0.0, table_z + height);
      // Looking north and 50 degrees down at the table.
      base = LookRotation(kY, -kZ) * AxisAngle(kX, -50);
      break;
    }
  }
  scene.world_from_cam = Trajectory(o, start, base, support_up);
  return scene;
}

}  // namespace stereoplanes::synth
