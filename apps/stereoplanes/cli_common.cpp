#include "cli_common.h"

#include <cstdio>
#include <filesystem>
#include <new>

#include "stereoplanes/core/error.h"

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

}  // namespace stereoplanes::cli
