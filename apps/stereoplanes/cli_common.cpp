#include "cli_common.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <new>
#include <sstream>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/ply_io.h"
#include "stereoplanes/planes/planes.h"
#include "stereoplanes/viz/viz.h"

namespace stereoplanes::cli {

int RunGuarded(const std::string& command, const std::function<void()>& body) {
  const std::string prefix = "stereoplanes " + command + ": error: ";
  try {
    body();
    return kExitOk;
  } catch (const Error& e) {
    std::fprintf(stderr, "%s%s\n", prefix.c_str(), e.what());
    switch (e.kind()) {
      case ErrorKind::kInvalidArgument:
        return kExitUsage;
      case ErrorKind::kBadInput:
        return kExitBadInput;
      case ErrorKind::kRuntime:
        return kExitRuntime;
    }
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%sout of memory\n", prefix.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s%s\n", prefix.c_str(), e.what());
  }
  return kExitRuntime;
}

void EnsureDirectory(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    ThrowBadInput(dir + ": exists and is not a directory");
  }
  fs::create_directories(dir, ec);
  if (ec) ThrowRuntime(dir + ": cannot be created (" + ec.message() + ")");
}

std::string Join(const std::string& dir, const std::string& name) {
  return (std::filesystem::path(dir) / name).string();
}

void CalibFlags::Add(CLI::App& app) {
  app.add_option("--calib", file,
                 "calibration file: Middlebury calib.txt, KITTI calib.txt or "
                 "calib_cam_to_cam.txt, OpenCV YAML/XML");
  app.add_option("--fx", fx, "focal length in pixels (instead of --calib)");
  app.add_option("--fy", fy, "vertical focal length in pixels (default: --fx)");
  app.add_option("--cx", cx, "principal point x in pixels (default: image centre)");
  app.add_option("--cy", cy, "principal point y in pixels (default: image centre)");
  app.add_option("--baseline", baseline_m, "baseline in metres");
  app.add_option("--doffs", doffs_px, "principal point difference cx_right - cx_left, pixels");
  app.add_option("--kitti-camera", kitti_left_camera,
                 "KITTI: left camera of the pair, 0 (P0/P1) or 2 (P2/P3)")
      ->check(CLI::IsMember({-1, 0, 2}));
  app.add_option("--calib-units", translation_unit, "OpenCV files: unit of T, m or mm")
      ->check(CLI::IsMember({"m", "mm"}));
}

void AddPhotometricFlags(CLI::App& app, registration::RegisterOptions& o) {
  app.add_option("--photometric", o.photometric.iterations,
                 "photometric alignment steps per pyramid level with both views' images, after "
                 "the planes' motion (0 = off)")
      ->capture_default_str();
  app.add_option("--photometric-levels", o.photometric.levels,
                 "photometric alignment: pyramid levels")
      ->capture_default_str();
  app.add_option("--photometric-gradient", o.photometric.min_gradient,
                 "photometric alignment: pixels of at least this gradient, grey levels per pixel")
      ->capture_default_str();
  app.add_flag("--photometric-affine", o.photometric.affine_brightness,
               "photometric alignment: estimate the brightness change between the images (gain "
               "and offset; for auto-exposure cameras)");
  app.add_option("--photometric-max-sigma", o.photometric_max_sigma_m,
                 "a direction the planes leave free is taken from the image when its standard "
                 "deviation is at most this, m")
      ->capture_default_str();
  app.add_option("--photometric-max-error-rise", o.photometric_max_error_rise,
                 "with both views' range, the aligned motion is kept when it raises the "
                 "registration error by at most this share")
      ->capture_default_str();
}

io::CalibrationFile CalibFlags::Load(cv::Size image_size) const {
  if (!file.empty()) {
    io::CalibReadOptions o;
    o.kitti_left_camera = kitti_left_camera;
    o.opencv_translation_unit_m = translation_unit == "mm" ? 0.001 : 1.0;
    return io::ReadCalibrationFile(file, o);
  }
  if (fx == 0 && baseline_m == 0) {
    ThrowInvalidArgument("no calibration: give --calib FILE or --fx and --baseline");
  }
  StereoCalibration c;
  c.fx = fx;
  c.fy = fy != 0 ? fy : fx;
  c.cx = cx >= 0 ? cx : 0.5 * (image_size.width - 1);
  c.cy = cy >= 0 ? cy : 0.5 * (image_size.height - 1);
  if ((cx < 0 || cy < 0) && image_size.area() <= 0) {
    ThrowInvalidArgument("--cx and --cy are needed when the image size is not known");
  }
  c.width = image_size.width;
  c.height = image_size.height;
  c.baseline_m = baseline_m;
  c.doffs_px = doffs_px;
  c.Check("command-line calibration");
  io::CalibrationFile out;
  out.format = "command-line";
  out.rectified = c;
  return out;
}

namespace {
// A number > 0, with a message that says so (CLI::PositiveNumber prints its range up to the
// largest double).
const CLI::Validator kPositive(
    [](std::string& text) {
      double v = 0;
      std::istringstream in(text);
      in >> v;
      return !in.fail() && in.eof() && v > 0 && std::isfinite(v)
                 ? std::string()
                 : "must be a finite number > 0, not " + text;
    },
    "> 0");
}  // namespace

void GroundFlags::Add(CLI::App& app) {
  app.add_option("--ground-plane", plane, "ground plane in the camera frame: nx,ny,nz,d")
      ->delimiter(',')
      ->expected(4);
  app.add_option("--ground-height", height_m, "camera height above the ground, m")
      ->check(kPositive);
  app.add_option("--ground-pitch", pitch_deg, "camera pitch, degrees, + looks down");
  app.add_option("--ground-roll", roll_deg, "camera roll, degrees");
}

std::optional<Plane> GroundFlags::Get() const {
  if (!plane.empty()) {
    if (plane.size() != 4) ThrowInvalidArgument("--ground-plane needs nx,ny,nz,d");
    const auto g = Plane::FromNormalOffset({plane[0], plane[1], plane[2]}, plane[3]);
    if (!g || !(g->offset_m > 0)) {
      ThrowInvalidArgument(
          "--ground-plane: needs a finite, non-zero normal and a finite, non-zero d");
    }
    return g;
  }
  if (height_m > 0) return planes::GroundPlaneFromAttitude(height_m, pitch_deg, roll_deg);
  return std::nullopt;
}

StereoPair LoadPair(const std::string& left, const std::string& right, const CalibFlags& calib,
                    bool require_calibration) {
  StereoPair p;
  const cv::Mat left_raw = io::ReadImage(left), right_raw = io::ReadImage(right);
  if (left_raw.size() != right_raw.size()) {
    ThrowBadInput(right + ": " + std::to_string(right_raw.cols) + "x" +
                  std::to_string(right_raw.rows) + " differs from the left image " + left + " (" +
                  std::to_string(left_raw.cols) + "x" + std::to_string(left_raw.rows) + ")");
  }
  if (!require_calibration && !calib.Given()) {
    p.left = left_raw;
    p.right = right_raw;
    return p;
  }
  const io::CalibrationFile cf = calib.Load(left_raw.size());
  if (cf.rectified) {
    p.calibration = *cf.rectified;
    p.left = left_raw;
    p.right = right_raw;
  } else {
    const io::Rectification rect = io::RectifyRig(*cf.rig, left_raw.size());
    p.calibration = rect.calibration;
    io::RectifyPair(rect, left_raw, right_raw, p.left, p.right);
  }
  if (p.calibration->width > 0 &&
      (p.calibration->width != left_raw.cols || p.calibration->height != left_raw.rows)) {
    ThrowBadInput(left + ": image is " + std::to_string(left_raw.cols) + "x" +
                  std::to_string(left_raw.rows) + " but the calibration is for " +
                  std::to_string(p.calibration->width) + "x" +
                  std::to_string(p.calibration->height));
  }
  return p;
}

cv::Mat3b DepthPreview(const cv::Mat1f& depth_m) {
  double zmin = 1e9, zmax = 0;
  for (float z : depth_m) {
    if (!IsValidDepth(z)) continue;
    zmin = std::min(zmin, static_cast<double>(z));
    zmax = std::max(zmax, static_cast<double>(z));
  }
  return viz::ColorizeDepth(depth_m, zmin, zmax);
}

void WritePlanarOutputs(const std::string& dir, const cv::Mat& image, const Segmentation& seg,
                        const PlanarScene& scene, const cv::Mat1f& depth_m,
                        const StereoCalibration& calib) {
  io::WriteJson(Join(dir, "planes.json"), io::SceneToJson(scene));
  io::WriteLabelImage(Join(dir, "plane_id.png"), scene.plane_labels);
  io::WriteImage(Join(dir, "depth_color.png"), DepthPreview(depth_m));
  io::WritePly(Join(dir, "cloud.ply"),
               viz::MakePointCloud(depth_m, image, scene.plane_labels, calib));
  io::WriteImage(Join(dir, "overlay.png"),
                 viz::DrawOverlay(image, seg, scene, static_cast<int>(image.total() / 100)));
}

void PrintPlaneTable(const PlanarScene& scene, long image_px) {
  std::printf("  %-4s %-8s %-24s %8s %8s %8s %5s %11s %7s %7s  %s\n", "id", "class",
              "normal (a, b, c)", "dist_m", "area_m2", "area_px", "conf", "inliers/pts", "rms_mm",
              "sig_deg", "orientation");
  int smaller = 0;
  for (const ScenePlane& p : scene.planes) {
    if (p.area_px * 200 < image_px) {  // the table: planes of >= 0.5 %
      ++smaller;
      continue;
    }
    std::string orientation = ToString(p.orientation);
    if (p.orientation_reference >= 0)
      orientation += " to " + std::to_string(p.orientation_reference);
    std::string fit = "-", rms = "-", sig = "-";  // not fitted: a given ground plane
    if (p.fit_points > 0) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.1f", 1000 * p.fit_rms_m);
      rms = buf;
      std::snprintf(buf, sizeof buf, "%.2f", p.fit_normal_sigma_deg);
      sig = buf;
      fit = std::to_string(p.fit_inliers) + "/" + std::to_string(p.fit_points);
    }
    std::printf("  %-4d %-8s (%6.3f, %6.3f, %6.3f) %8.3f %8.3f %8d %5.2f %11s %7s %7s  %s\n", p.id,
                ToString(p.plane_class), p.plane_in_cam.normal.x(), p.plane_in_cam.normal.y(),
                p.plane_in_cam.normal.z(), p.distance_m, p.area_m2, p.area_px, p.confidence,
                fit.c_str(), rms.c_str(), sig.c_str(), orientation.c_str());
  }
  if (smaller > 0) {
    std::printf(
        "  (%d smaller plane%s, under 0.5 %% of the image, not listed: planes.json has all)\n",
        smaller, smaller == 1 ? "" : "s");
  }
}

void PrintTimings(const std::vector<StageTime>& timings, const std::string& dir) {
  std::ostringstream t;
  double total = 0;
  for (const auto& s : timings) {
    t << " " << s.stage << " " << std::lround(10 * s.ms) / 10.0 << "ms";
    total += s.ms;
  }
  std::printf("time %.1f ms:%s\nwrote %s/\n", total, t.str().c_str(), dir.c_str());
}

}  // namespace stereoplanes::cli
