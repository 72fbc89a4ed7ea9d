#include "stereoplanes/io/calib_io.h"

#include <cmath>
#include <map>
#include <sstream>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"

namespace stereoplanes::io {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Parses numbers separated by spaces, commas, semicolons or brackets.
std::vector<double> ParseNumbers(const std::string& path, const std::string& key,
                                 const std::string& text) {
  std::string cleaned = text;
  for (char& c : cleaned) {
    if (c == '[' || c == ']' || c == ';' || c == ',') c = ' ';
  }
  std::istringstream s(cleaned);
  std::vector<double> out;
  std::string tok;
  while (s >> tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (*end != '\0') ThrowBadInput(path + ": " + key + " has a non-numeric value '" + tok + "'");
    if (!std::isfinite(v))
      ThrowBadInput(path + ": " + key + " has a non-finite value '" + tok + "'");
    out.push_back(v);
  }
  return out;
}

// key=value (Middlebury) or key: value (KITTI) lines.
std::map<std::string, std::string> ParseKeyValues(const std::string& text, char sep) {
  std::map<std::string, std::string> kv;
  std::istringstream s(text);
  std::string line;
  while (std::getline(s, line)) {
    const auto p = line.find(sep);
    if (p == std::string::npos) continue;
    kv[Trim(line.substr(0, p))] = Trim(line.substr(p + 1));
  }
  return kv;
}

const std::string& Require(const std::map<std::string, std::string>& kv, const std::string& path,
                           const std::string& key) {
  const auto it = kv.find(key);
  if (it == kv.end()) ThrowBadInput(path + ": missing entry '" + key + "'");
  return it->second;
}

std::vector<double> RequireNumbers(const std::map<std::string, std::string>& kv,
                                   const std::string& path, const std::string& key,
                                   std::size_t count) {
  std::vector<double> v = ParseNumbers(path, key, Require(kv, path, key));
  if (v.size() != count) {
    ThrowBadInput(path + ": " + key + " has " + std::to_string(v.size()) + " numbers, " +
                  std::to_string(count) + " expected");
  }
  return v;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

// Rectified calibration from two 3x4 projection matrices of a rectified pair.
StereoCalibration FromProjections(const std::string& path, const std::vector<double>& pl,
                                  const std::vector<double>& pr) {
  StereoCalibration c;
  c.fx = pl[0];
  c.cx = pl[2];
  c.fy = pl[5];
  c.cy = pl[6];
  if (!(c.fx > 0)) ThrowBadInput(path + ": left projection has focal length " + Num(c.fx));
  // P = K [R | t]: P(0,3) = fx tx + cx tz and P(2,3) = tz (KITTI's rectified projections carry a
  // small tz), so the camera offset along x is tx = (P(0,3) - cx P(2,3)) / fx.
  const double tx_left = (pl[3] - pl[2] * pl[11]) / c.fx;
  const double tx_right = (pr[3] - pr[2] * pr[11]) / pr[0];
  c.baseline_m = tx_left - tx_right;
  c.doffs_px = pr[2] - pl[2];
  return c;
}

}  // namespace

StereoCalibration ReadMiddleburyCalib(const std::string& path) {
  const auto kv = ParseKeyValues(ReadFile(path), '=');
  const std::vector<double> cam0 = RequireNumbers(kv, path, "cam0", 9);
  const std::vector<double> cam1 = RequireNumbers(kv, path, "cam1", 9);
  StereoCalibration c;
  c.fx = cam0[0];
  c.fy = cam0[4];
  c.cx = cam0[2];
  c.cy = cam0[5];
  c.baseline_m = RequireNumbers(kv, path, "baseline", 1)[0] / 1000.0;  // file: millimetres
  c.doffs_px = kv.count("doffs") ? RequireNumbers(kv, path, "doffs", 1)[0] : cam1[2] - cam0[2];
  if (kv.count("width")) c.width = static_cast<int>(RequireNumbers(kv, path, "width", 1)[0]);
  if (kv.count("height")) c.height = static_cast<int>(RequireNumbers(kv, path, "height", 1)[0]);
  if (kv.count("ndisp")) c.ndisp = static_cast<int>(RequireNumbers(kv, path, "ndisp", 1)[0]);
  c.Check(path.c_str());
  return c;
}

void WriteMiddleburyCalib(const std::string& path, const StereoCalibration& c) {
  std::ostringstream s;
  s << "cam0=[" << Num(c.fx) << " 0 " << Num(c.cx) << "; 0 " << Num(c.fy) << " " << Num(c.cy)
    << "; 0 0 1]\n";
  s << "cam1=[" << Num(c.fx) << " 0 " << Num(c.cx + c.doffs_px) << "; 0 " << Num(c.fy) << " "
    << Num(c.cy) << "; 0 0 1]\n";
  s << "doffs=" << Num(c.doffs_px) << "\n";
  s << "baseline=" << Num(c.baseline_m * 1000.0) << "\n";
  s << "width=" << c.width << "\nheight=" << c.height << "\nndisp=" << c.ndisp << "\n";
  WriteFileAtomically(path, s.str());
}

StereoCalibration ReadKittiCalib(const std::string& path, int left_camera) {
  const auto kv = ParseKeyValues(ReadFile(path), ':');
  const bool raw = kv.count("P_rect_00") || kv.count("P_rect_02");
  if (left_camera < 0) left_camera = raw ? 2 : 0;
  if (left_camera != 0 && left_camera != 2) {
    ThrowInvalidArgument(path + ": KITTI left camera must be 0 or 2, not " +
                         std::to_string(left_camera));
  }
  const std::string prefix = raw ? "P_rect_0" : "P";
  const auto pl = RequireNumbers(kv, path, prefix + std::to_string(left_camera), 12);
  const auto pr = RequireNumbers(kv, path, prefix + std::to_string(left_camera + 1), 12);
  StereoCalibration c = FromProjections(path, pl, pr);
  const std::string size_key = "S_rect_0" + std::to_string(left_camera);
  if (raw && kv.count(size_key)) {
    const auto s = RequireNumbers(kv, path, size_key, 2);
    c.width = static_cast<int>(s[0]);
    c.height = static_cast<int>(s[1]);
  }
  c.Check(path.c_str());
  return c;
}

void WriteKittiCalib(const std::string& path, const StereoCalibration& c) {
  auto line = [&](const char* key, bool right) {
    std::ostringstream s;
    s << key << ": " << Num(c.fx) << " 0 " << Num(c.cx + (right ? c.doffs_px : 0)) << " "
      << Num(right ? -c.fx * c.baseline_m : 0.0) << " 0 " << Num(c.fy) << " " << Num(c.cy)
      << " 0 0 0 1 0\n";
    return s.str();
  };
  WriteFileAtomically(path,
                      line("P0", false) + line("P1", true) + line("P2", false) + line("P3", true));
}

CalibrationFile ReadOpenCvStereo(const std::string& path, double unit_m) {
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    ThrowBadInput(path + ": not a readable OpenCV YAML/XML file (" + e.err + ")");
  }
  if (!fs.isOpened()) ThrowBadInput(path + ": not a readable OpenCV YAML/XML file");
  auto read_mat = [&](std::initializer_list<const char*> names) {
    cv::Mat m;
    for (const char* n : names) {
      const cv::FileNode node = fs[n];
      if (!node.empty()) {
        try {
          node >> m;
        } catch (const cv::Exception&) {
          ThrowBadInput(path + ": entry '" + n + "' is not a matrix");
        }
        if (!m.empty()) {
          m.convertTo(m, CV_64F);
          if (!cv::checkRange(m)) ThrowBadInput(path + ": entry '" + n + "' has non-finite values");
          return m;
        }
      }
    }
    return m;
  };
  auto require_shape = [&](const cv::Mat& m, const char* name, int rows, int cols) {
    if (m.rows != rows || m.cols != cols) {
      ThrowBadInput(path + ": " + name + " must be " + std::to_string(rows) + "x" +
                    std::to_string(cols));
    }
  };
  const cv::Mat k1 = read_mat({"K1", "M1", "cameraMatrix1"});
  const cv::Mat k2 = read_mat({"K2", "M2", "cameraMatrix2"});
  const cv::Mat p1 = read_mat({"P1"});
  const cv::Mat p2 = read_mat({"P2"});
  cv::Size size;
  if (!fs["image_width"].empty() && !fs["image_height"].empty()) {
    size = cv::Size(static_cast<int>(fs["image_width"]), static_cast<int>(fs["image_height"]));
  } else if (!fs["image_size"].empty()) {
    const cv::Mat s = read_mat({"image_size"});
    if (s.total() == 2)
      size = cv::Size(static_cast<int>(s.at<double>(0)), static_cast<int>(s.at<double>(1)));
  }
  CalibrationFile out;
  out.format = "opencv";
  const bool rectified_flag = !fs["rectified"].empty() && static_cast<int>(fs["rectified"]) != 0;
  if (!p1.empty() && !p2.empty() && (k1.empty() || rectified_flag)) {
    require_shape(p1, "P1", 3, 4);
    require_shape(p2, "P2", 3, 4);
    std::vector<double> l(p1.begin<double>(), p1.end<double>());
    std::vector<double> r(p2.begin<double>(), p2.end<double>());
    // Projection translations are in T's unit; convert the baseline to metres.
    StereoCalibration c = FromProjections(path, l, r);
    c.baseline_m *= unit_m;
    c.width = size.width;
    c.height = size.height;
    c.Check(path.c_str());
    out.rectified = c;
    return out;
  }
  if (k1.empty() || k2.empty()) {
    ThrowBadInput(path + ": needs K1 and K2 (with D1 D2 R T), or P1 and P2 of a rectified pair");
  }
  require_shape(k1, "K1", 3, 3);
  require_shape(k2, "K2", 3, 3);
  const cv::Mat r = read_mat({"R"});
  const cv::Mat t = read_mat({"T"});
  if (r.empty() || t.empty()) ThrowBadInput(path + ": an unrectified rig needs R and T");
  require_shape(r, "R", 3, 3);
  if (t.total() != 3) ThrowBadInput(path + ": T must have 3 elements");
  StereoRig rig;
  rig.K1 = cv::Matx33d(k1);
  rig.K2 = cv::Matx33d(k2);
  rig.D1 = read_mat({"D1"});
  rig.D2 = read_mat({"D2"});
  rig.R = cv::Matx33d(r);
  rig.T = cv::Vec3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)) * unit_m;
  rig.image_size = size;
  if (rig.K1(0, 0) <= 0 || rig.K2(0, 0) <= 0 || rig.K1(1, 1) <= 0 || rig.K2(1, 1) <= 0) {
    ThrowBadInput(path + ": K1/K2 focal lengths must be > 0");
  }
  if (cv::norm(rig.T) <= 0) ThrowBadInput(path + ": T is zero: the baseline must be > 0");
  out.rig = rig;
  return out;
}

void WriteOpenCvStereo(const std::string& path, const StereoCalibration& c) {
  WriteAtomically(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened()) ThrowRuntime(path + ": cannot be written");
    const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    const cv::Matx33d k2(c.fx, 0, c.cx + c.doffs_px, 0, c.fy, c.cy, 0, 0, 1);
    const cv::Matx34d p1(c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0);
    const cv::Matx34d p2(c.fx, 0, c.cx + c.doffs_px, -c.fx * c.baseline_m, 0, c.fy, c.cy, 0, 0, 0,
                         1, 0);
    // Q maps (x, y, disparity, 1) to homogeneous 3D, as cv::stereoRectify writes it.
    const cv::Matx44d q(1, 0, 0, -c.cx, 0, 1, 0, -c.cy, 0, 0, 0, c.fx, 0, 0, 1.0 / c.baseline_m,
                        c.doffs_px / c.baseline_m);
    fs << "image_width" << c.width << "image_height" << c.height << "rectified" << 1;
    fs << "K1" << cv::Mat(k) << "D1" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "K2" << cv::Mat(k2) << "D2" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "R" << cv::Mat(cv::Matx33d::eye()) << "T" << cv::Mat(cv::Vec3d(-c.baseline_m, 0, 0));
    fs << "P1" << cv::Mat(p1) << "P2" << cv::Mat(p2) << "Q" << cv::Mat(q);
    fs << "ndisp" << c.ndisp;
    fs.release();
  });
}

CalibrationFile ReadCalibrationFile(const std::string& path, const CalibReadOptions& options) {
  const std::string text = ReadFile(path);
  const std::string ext = LowerExtension(path);
  CalibrationFile out;
  const bool opencv = ext == "yml" || ext == "yaml" || ext == "xml" ||
                      text.rfind("%YAML", 0) == 0 || text.rfind("<?xml", 0) == 0;
  if (opencv) {
    out = ReadOpenCvStereo(path, options.opencv_translation_unit_m);
  } else if (text.find("cam0=") != std::string::npos || text.find("cam0 =") != std::string::npos) {
    out.format = "middlebury";
    out.rectified = ReadMiddleburyCalib(path);
  } else if (text.find("P_rect_0") != std::string::npos) {
    out.format = "kitti_raw";
    out.rectified = ReadKittiCalib(path, options.kitti_left_camera);
  } else if (text.rfind("P0:", 0) == 0 || text.rfind("P2:", 0) == 0 ||
             text.find("\nP1:") != std::string::npos) {
    out.format = "kitti";
    out.rectified = ReadKittiCalib(path, options.kitti_left_camera);
  } else {
    ThrowBadInput(path +
                  ": unrecognised calibration format (expected Middlebury calib.txt, "
                  "KITTI calib.txt / calib_cam_to_cam.txt or OpenCV YAML/XML)");
  }
  return out;
}

Rectification RectifyRig(const StereoRig& rig, cv::Size size) {
  if (size.width <= 0 || size.height <= 0) {
    ThrowBadInput("rectification: image size " + std::to_string(size.width) + "x" +
                  std::to_string(size.height) + " is empty");
  }
  if (cv::norm(rig.T) <= 0) ThrowBadInput("rectification: the baseline T is zero");
  cv::Mat r1, r2, p1, p2, q;
  const cv::Mat d1 = rig.D1.empty() ? cv::Mat::zeros(1, 5, CV_64F) : rig.D1;
  const cv::Mat d2 = rig.D2.empty() ? cv::Mat::zeros(1, 5, CV_64F) : rig.D2;
  cv::stereoRectify(cv::Mat(rig.K1), d1, cv::Mat(rig.K2), d2, size, cv::Mat(rig.R), cv::Mat(rig.T),
                    r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0, size);
  if (std::abs(p2.at<double>(1, 3)) > 1e-6 * std::abs(p2.at<double>(0, 3))) {
    ThrowBadInput(
        "rectification: the rig's baseline is vertical; stereoplanes needs a "
        "horizontal (left-right) pair");
  }
  Rectification rect;
  std::vector<double> l(p1.begin<double>(), p1.end<double>());
  std::vector<double> r(p2.begin<double>(), p2.end<double>());
  rect.calibration = FromProjections("rectification", l, r);
  rect.calibration.width = size.width;
  rect.calibration.height = size.height;
  rect.calibration.Check("rectification");
  rect.R1 = cv::Matx33d(r1);
  rect.R2 = cv::Matx33d(r2);
  rect.P1 = cv::Matx34d(p1);
  rect.P2 = cv::Matx34d(p2);
  cv::initUndistortRectifyMap(cv::Mat(rig.K1), d1, r1, p1, size, CV_32FC1, rect.map_left_x,
                              rect.map_left_y);
  cv::initUndistortRectifyMap(cv::Mat(rig.K2), d2, r2, p2, size, CV_32FC1, rect.map_right_x,
                              rect.map_right_y);
  return rect;
}

void RectifyPair(const Rectification& rect, const cv::Mat& left, const cv::Mat& right,
                 cv::Mat& left_rect, cv::Mat& right_rect) {
  if (left.size() != rect.map_left_x.size() || right.size() != rect.map_right_x.size()) {
    ThrowBadInput("rectification: the images are not the size the rectification was made for");
  }
  cv::remap(left, left_rect, rect.map_left_x, rect.map_left_y, cv::INTER_LINEAR,
            cv::BORDER_CONSTANT);
  cv::remap(right, right_rect, rect.map_right_x, rect.map_right_y, cv::INTER_LINEAR,
            cv::BORDER_CONSTANT);
}

}  // namespace stereoplanes::io
