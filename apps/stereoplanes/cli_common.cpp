#include "cli_common.h"

#include <cstdio>
#include <filesystem>
#include <new>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/image_io.h"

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

}  // namespace stereoplanes::cli
