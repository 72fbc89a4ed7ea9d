// stereoplanes calib: reads any supported calibration, rectifies a rig when needed, prints the
// rectified calibration and optionally converts it to another format.
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"

namespace stereoplanes::cli {
namespace {

struct CalibCmdFlags {
  CalibFlags calib;
  int width = 0, height = 0;
  std::string left, right, out, to = "middlebury", out_left, out_right;
};

int Run(const CalibCmdFlags& f) {
  cv::Size size(f.width, f.height);
  cv::Mat left, right;
  if (!f.left.empty() || !f.right.empty()) {
    if (f.left.empty() || f.right.empty()) ThrowInvalidArgument("give both --left and --right");
    left = io::ReadImage(f.left);
    right = io::ReadImage(f.right);
    if (left.size() != right.size()) {
      ThrowBadInput(f.right + ": " + std::to_string(right.cols) + "x" + std::to_string(right.rows) +
                    " differs from the left image " + std::to_string(left.cols) + "x" +
                    std::to_string(left.rows));
    }
    size = left.size();
  }
  const io::CalibrationFile file = f.calib.Load(size);
  StereoCalibration c;
  if (file.rectified) {
    c = *file.rectified;
    if (!left.empty() && !f.out_left.empty()) {
      io::WriteImage(f.out_left, left);
      io::WriteImage(f.out_right, right);
    }
  } else {
    cv::Size rect_size = size.area() > 0 ? size : file.rig->image_size;
    if (rect_size.area() <= 0) {
      ThrowInvalidArgument(
          "the rig must be rectified for an image size: give --width/--height "
          "or --left/--right");
    }
    const io::Rectification rect = io::RectifyRig(*file.rig, rect_size);
    c = rect.calibration;
    if (!left.empty() && !f.out_left.empty()) {
      cv::Mat lr, rr;
      io::RectifyPair(rect, left, right, lr, rr);
      io::WriteImage(f.out_left, lr);
      io::WriteImage(f.out_right, rr);
    }
  }
  std::printf(
      "format %s%s\nfx %.6f fy %.6f cx %.6f cy %.6f baseline %.6f m doffs %.6f px "
      "size %dx%d ndisp %d\n",
      file.format.c_str(), file.rig ? " (rectified here)" : "", c.fx, c.fy, c.cx, c.cy,
      c.baseline_m, c.doffs_px, c.width, c.height, c.ndisp);
  if (!f.out.empty()) {
    if (f.to == "middlebury") io::WriteMiddleburyCalib(f.out, c);
    if (f.to == "kitti") io::WriteKittiCalib(f.out, c);
    if (f.to == "opencv") io::WriteOpenCvStereo(f.out, c);
    if (f.to == "json") io::WriteJson(f.out, io::CalibrationToJson(c));
  }
  return kExitOk;
}

}  // namespace

void AddCalibCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<CalibCmdFlags>();
  CLI::App* c = app.add_subcommand("calib", "read, rectify and convert a stereo calibration");
  f->calib.Add(*c);
  c->add_option("--width", f->width, "image width for rectification");
  c->add_option("--height", f->height, "image height for rectification");
  c->add_option("--left", f->left, "left image (its size is used; rectified with --out-left)");
  c->add_option("--right", f->right, "right image");
  c->add_option("--out-left", f->out_left, "write the rectified left image");
  c->add_option("--out-right", f->out_right, "write the rectified right image");
  c->add_option("--out", f->out, "write the rectified calibration");
  c->add_option("--to", f->to, "output format: middlebury, kitti, opencv, json")
      ->check(CLI::IsMember({"middlebury", "kitti", "opencv", "json"}))
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("calib", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
