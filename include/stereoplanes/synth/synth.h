// Procedural planar scenes with exact ground truth, rendered into a rectified stereo pair by a
// deterministic (seeded) ray caster. Real data with plane-level ground truth is scarce; these
// scenes give every stage of the pipeline an exact answer to be tested against.
//
// World frame: x east, y north, z up, metres; the floor is z = 0 (docs/CONVENTIONS.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/pose.h"
#include "stereoplanes/core/scene.h"

namespace stereoplanes::synth {

enum class SceneFamily {
  kRoom,      ///< a room seen from a robot-height camera on the floor
  kCorridor,  ///< a long corridor with doors, robot-height camera
  kWall,      ///< a camera on a wall (a climbing robot) looking along it
  kArm,       ///< an arm camera looking down at objects on a table
};
enum class TextureMode {
  kNone,    ///< uniform colour with shading only (textureless)
  kWeak,    ///< faint procedural noise
  kStrong,  ///< strong noise and bricks
  kMixed,   ///< a realistic mix: textureless walls, textured floor and objects
};
enum class Texture { kNone, kWeak, kStrong, kBricks };

const char* ToString(SceneFamily f);
const char* ToString(TextureMode t);
/// Parse the names ToString gives; Error(kInvalidArgument) otherwise.
SceneFamily SceneFamilyFromString(const std::string& s);
TextureMode TextureModeFromString(const std::string& s);

struct SynthOptions {
  SceneFamily family = SceneFamily::kRoom;
  TextureMode texture = TextureMode::kMixed;
  int width = 640;             ///< pixels, in [16, 8192]
  int height = 480;            ///< pixels, in [16, 8192]
  double fx = 500;             ///< focal length, pixels (fy = fx), > 0
  double baseline_m = 0;       ///< metres, >= 0; 0 = the family's default (0.12, arm 0.065)
  int frames = 1;              ///< frames along the family's trajectory, in [1, 10000]
  double step_m = 0.05;        ///< camera advance per frame, metres, >= 0
  double yaw_step_deg = 0.5;   ///< camera yaw change per frame (oscillating), degrees
  double camera_height_m = 0;  ///< above its support surface; 0 = the family's default
  double pitch_deg = 0;        ///< camera pitch, + looks down, in (-80, 80); arm adds its own
  double noise_sigma = 1.0;    ///< Gaussian image noise, grey levels, in [0, 50]
  double right_gain = 1.03;    ///< right camera gain relative to the left, in [0.5, 2]
  double right_bias = -2.0;    ///< right camera offset, grey levels, in [-50, 50]
  int supersample = 3;         ///< samples per pixel along each axis (anti-aliased edges), [1, 8]
  std::uint64_t seed = 1;      ///< seeds the layout jitter, the textures and the noise
  /// Arm family only. 0: objects scattered on a table seen from above. > 0: the ranging layout
  /// of seed 002 (object ranging): the camera looks horizontally along the table (plus
  /// pitch_deg) from camera_height_m above it (default 0.03 m) and the front face of object1,
  /// centred between the two cameras, is this far in front of the left camera (metres, in
  /// [0.1, 2]). object2 stands behind it, partly hidden in the left view; object3 is cut by the
  /// left image border; object4 stands to the right, fully visible. All are flat (0.3 mm deep)
  /// with fronto-parallel front faces, so each object's range is its front face's depth.
  double object_distance_m = 0;

  void Check() const;
  /// The family's default baseline when baseline_m is 0.
  double EffectiveBaseline() const;
};

/// A rectangle: origin + s u + t v for |s| <= half_u, |t| <= half_v; its normal is u x v.
struct Surface {
  std::string name;
  Eigen::Vector3d origin_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();  ///< unit
  Eigen::Vector3d v = Eigen::Vector3d::UnitY();  ///< unit, orthogonal to u
  double half_u_m = 1;
  double half_v_m = 1;
  Eigen::Vector3d albedo_bgr = Eigen::Vector3d(180, 180, 180);  ///< 0..255
  Texture texture = Texture::kNone;
  double texture_scale_m = 0.05;  ///< size of the finest noise cell / of one brick's height
};

struct SynthScene {
  SynthOptions options;
  StereoCalibration calibration;
  std::vector<Surface> surfaces;  ///< surface index = plane id in the ground truth
  Eigen::Vector3d light_in_world = Eigen::Vector3d(0, 2, 2.4);
  double ambient = 0.35;             ///< share of light that is not directional, [0, 1]
  std::vector<Pose> world_from_cam;  ///< left camera pose per frame
};

/// Builds the scene of a family (deterministic in options.seed). Calls options.Check().
SynthScene MakeScene(const SynthOptions& options);

/// One rendered frame with its exact ground truth.
struct RenderedFrame {
  cv::Mat3b left, right;      ///< rectified pair, BGR
  cv::Mat1f disparity_left;   ///< pixels, +inf where nothing is hit
  cv::Mat1f disparity_right;  ///< of the right view (for occlusion masks)
  cv::Mat1f depth_m;          ///< left view, metres, +inf where nothing is hit
  PlanarScene scene;          ///< visible planes in the left camera frame + plane_labels
  Pose world_from_cam;
};

/// Renders frame `index` (0-based, < number of poses). Pixel centres are sampled for the ground
/// truth; images average supersample^2 samples per pixel.
RenderedFrame RenderFrame(const SynthScene& scene, int index);

/// A sparse, noisy copy of a depth map, as a poor range sensor gives (issue 4's sparse case):
/// each valid pixel is kept with probability `keep`, and a kept one is replaced with probability
/// `outliers` by a depth uniform in [outlier_min_m, outlier_max_m]; the rest is 0 (no range).
/// Deterministic in `seed`.
cv::Mat1f SparsifyDepth(const cv::Mat1f& depth_m, double keep, double outliers, std::uint64_t seed,
                        double outlier_min_m = 0.3, double outlier_max_m = 10.0);

/// A structured-light depth sensor's view of a depth map: axial noise sigma = 1.2 mm + 1.9 mm
/// (z - 0.4 m)^2 (Nguyen, Izadi & Lovell 2012, Kinect v1), millimetre steps as a 16-bit depth
/// PNG stores them, and no range (0) beyond `max_range_m`. Deterministic in `seed`.
cv::Mat1f SensorDepth(const cv::Mat1f& depth_m, std::uint64_t seed, double max_range_m = 4.5);

}  // namespace stereoplanes::synth
