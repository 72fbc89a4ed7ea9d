// Shared plumbing of the subcommands: exit codes, error reporting, output folders, calibration
// flags. No algorithm lives here.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include <CLI/CLI.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/scene.h"
#include "stereoplanes/core/segmentation.h"
#include "stereoplanes/core/timing.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/registration/registration.h"

namespace stereoplanes::cli {

/// Exit codes (README, "Exit codes").
enum ExitCode : int {
  kExitOk = 0,
  kExitRuntime = 1,   ///< the computation failed
  kExitUsage = 2,     ///< bad command line or option value
  kExitBadInput = 3,  ///< an input file is missing, unreadable or inconsistent
};

/// Runs a subcommand body, turning stereoplanes::Error and other exceptions into one line on
/// stderr ("stereoplanes <cmd>: error: ...") and the matching exit code.
int RunGuarded(const std::string& command, const std::function<void()>& body);

/// Creates `dir` (and parents) when missing; Error(kBadInput) when it is a file.
void EnsureDirectory(const std::string& dir);
/// dir + "/" + name.
std::string Join(const std::string& dir, const std::string& name);

/// Calibration from a file (--calib) or from plain values (--fx --fy --cx --cy --baseline
/// --doffs). Registered on a subcommand with Add().
struct CalibFlags {
  std::string file;
  double fx = 0, fy = 0, cx = -1, cy = -1, baseline_m = 0, doffs_px = 0;
  int kitti_left_camera = -1;
  std::string translation_unit = "m";

  void Add(CLI::App& app);
  /// A calibration file or plain values were given.
  bool Given() const { return !file.empty() || fx != 0 || baseline_m != 0; }
  /// The calibration file's content, or one built from the plain values (a missing --cx / --cy
  /// is the centre of `image_size`). Error(kInvalidArgument) when neither is given or a principal
  /// point is missing without an image size; Error(kBadInput) when the values are bad.
  io::CalibrationFile Load(cv::Size image_size = {}) const;
};

/// The photometric alignment's flags of RegisterOptions (`register`, `map`).
void AddPhotometricFlags(CLI::App& app, registration::RegisterOptions& options);

/// The ground plane from --ground-plane nx,ny,nz,d or --ground-height H [--ground-pitch P
/// --ground-roll R]. Registered on a subcommand with Add().
struct GroundFlags {
  std::vector<double> plane;  // nx ny nz d
  double height_m = 0, pitch_deg = 0, roll_deg = 0;

  void Add(CLI::App& app);
  /// nullopt when neither is given; Error(kInvalidArgument) for a bad plane.
  std::optional<Plane> Get() const;
};

/// A pair as the pipelines take it: rectified, with its rectified calibration when known.
struct StereoPair {
  cv::Mat left, right;
  std::optional<StereoCalibration> calibration;
};

/// Reads both images (Error(kBadInput) naming the file when the sizes differ) and the
/// calibration when `calib` is given (or `require_calibration` is set, which then fails without
/// one); a rig calibration (K, D, R, T) rectifies the pair; a calibration for another image size
/// is refused.
StereoPair LoadPair(const std::string& left, const std::string& right, const CalibFlags& calib,
                    bool require_calibration);

/// The range map colourised over its own depth span (invalid pixels black).
cv::Mat3b DepthPreview(const cv::Mat1f& depth_m);

/// The files every planar command writes into `dir`: planes.json, plane_id.png,
/// depth_color.png, cloud.ply and overlay.png (the caller writes its own depth files).
void WritePlanarOutputs(const std::string& dir, const cv::Mat& image, const Segmentation& seg,
                        const PlanarScene& scene, const cv::Mat1f& depth_m,
                        const StereoCalibration& calib);
/// The table of planes larger than 0.5 % of the image on stdout.
void PrintPlaneTable(const PlanarScene& scene, long image_px);
/// "time T ms: stage t ms ..." and "wrote DIR/" on stdout.
void PrintTimings(const std::vector<StageTime>& timings, const std::string& dir);

}  // namespace stereoplanes::cli
