#include "stereoplanes/io/sequence_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/trajectory_io.h"

namespace stereoplanes::io {
namespace {

namespace fs = std::filesystem;

std::string Join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

std::vector<std::string> SortedNames(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    names.push_back(e.path().filename().string());
  if (ec) ThrowBadInput(dir + ": cannot list the folder (" + ec.message() + ")");
  std::sort(names.begin(), names.end());
  return names;
}

// "<prefix><digits><suffix>" (std::regex's GCC 12 headers warn under -O2).
bool Numbered(const std::string& n, const std::string& prefix, const std::string& suffix) {
  if (n.size() <= prefix.size() + suffix.size() || n.compare(0, prefix.size(), prefix) != 0 ||
      n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return false;
  }
  for (std::size_t i = prefix.size(); i < n.size() - suffix.size(); ++i) {
    if (n[i] < '0' || n[i] > '9') return false;
  }
  return true;
}

bool IsImageName(const std::string& n) {
  std::string ext = fs::path(n).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".ppm" || ext == ".pgm" ||
         ext == ".bmp" || ext == ".tif" || ext == ".tiff";
}

void RequireFile(const std::string& path, const std::string& what) {
  if (!fs::is_regular_file(path)) ThrowBadInput(path + ": " + what + " missing");
}

// Lines split into whitespace-separated tokens; blank lines and '#' comments skipped. The line
// number of each (1-based) for messages.
std::vector<std::pair<int, std::vector<std::string>>> TokenLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowBadInput(path + ": cannot open");
  std::vector<std::pair<int, std::vector<std::string>>> out;
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::vector<std::string> tok;
    for (std::string t; ss >> t;) tok.push_back(t);
    if (!tok.empty()) out.emplace_back(no, std::move(tok));
  }
  return out;
}

std::optional<double> ParseNumber(const std::string& s) {
  std::size_t used = 0;
  try {
    const double v = std::stod(s, &used);
    if (used == s.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

// One number per line (KITTI's times.txt); empty when absent or unreadable.
std::vector<double> ReadNumbers(const std::string& path) {
  std::vector<double> out;
  if (!fs::is_regular_file(path)) return out;
  for (const auto& [no, tok] : TokenLines(path)) {
    const auto v = ParseNumber(tok[0]);
    if (!v) return {};
    out.push_back(*v);
  }
  return out;
}

void SetTimestamps(Sequence& s, const std::vector<double>& t) {
  if (t.size() < s.frames.size()) return;  // not one a frame: not these frames' times
  for (std::size_t k = 0; k < s.frames.size(); ++k) s.frames[k].timestamp_s = t[k];
}

std::string IfFile(const std::string& path) { return fs::is_regular_file(path) ? path : ""; }

// synth's frame_NNNNNN/ folders, each holding `a` and `b`.
bool ListSynth(const std::string& dir, const std::string& a, const std::string& b, bool depth,
               Sequence& s) {
  for (const std::string& n : SortedNames(dir)) {
    const std::string p = Join(dir, n);
    if (!Numbered(n, "frame_", "") || !fs::is_directory(p)) continue;
    SequenceFrame f;
    f.image = Join(p, a);
    (depth ? f.depth : f.right) = Join(p, b);
    RequireFile(f.image, "the frame's " + a);
    RequireFile(depth ? f.depth : f.right, "the frame's " + b);
    s.frames.push_back(f);
  }
  if (s.frames.empty()) return false;
  s.layout = SequenceLayout::kSynth;
  s.calibration_file = IfFile(Join(dir, "calib.txt"));
  if (const std::string poses = Join(dir, "poses.txt"); fs::is_regular_file(poses)) {
    SetTimestamps(s, ReadTumTrajectory(poses).timestamps_s);
  }
  return true;
}

// Two folders of images with the same names.
void ListPairedFolders(const std::string& left, const std::string& right, Sequence& s) {
  for (const std::string& n : SortedNames(left)) {
    if (!IsImageName(n)) continue;
    SequenceFrame f;
    f.image = Join(left, n);
    f.right = Join(right, n);
    RequireFile(f.right, "the right image of " + f.image);
    s.frames.push_back(f);
  }
  if (s.frames.empty()) ThrowBadInput(left + ": no images");
}

// "timestamp path" lines.
std::vector<std::pair<double, std::string>> ReadStampedList(const std::string& path) {
  std::vector<std::pair<double, std::string>> out;
  for (const auto& [no, tok] : TokenLines(path)) {
    const auto t = ParseNumber(tok[0]);
    if (tok.size() < 2 || !t) {
      ThrowBadInput(path + ":" + std::to_string(no) + ": expected \"timestamp path\"");
    }
    out.emplace_back(*t, tok[1]);
  }
  return out;
}

}  // namespace

const char* ToString(SequenceLayout layout) {
  switch (layout) {
    case SequenceLayout::kSynth:
      return "synth";
    case SequenceLayout::kKittiOdometry:
      return "kitti-odometry";
    case SequenceLayout::kLeftRightFolders:
      return "left-right-folders";
    case SequenceLayout::kListFile:
      return "list-file";
    case SequenceLayout::kSevenScenes:
      return "7-scenes";
    case SequenceLayout::kTum:
      return "tum-rgbd";
  }
  return "?";
}

Sequence ListStereoSequence(const std::string& path) {
  Sequence s;
  if (fs::is_regular_file(path)) {
    s.layout = SequenceLayout::kListFile;
    const std::string base = fs::path(path).parent_path().string();
    auto resolve = [&](const std::string& p) {
      return fs::path(p).is_absolute() ? p : Join(base.empty() ? "." : base, p);
    };
    for (const auto& [no, tok] : TokenLines(path)) {
      SequenceFrame f;
      const std::string where = path + ":" + std::to_string(no);
      if (tok.size() == 2) {
        f.image = resolve(tok[0]);
        f.right = resolve(tok[1]);
      } else if (tok.size() == 3 && ParseNumber(tok[0])) {
        f.timestamp_s = ParseNumber(tok[0]);
        f.image = resolve(tok[1]);
        f.right = resolve(tok[2]);
      } else {
        ThrowBadInput(where + ": expected \"left right\" or \"timestamp left right\"");
      }
      RequireFile(f.image, "the left image of " + where);
      RequireFile(f.right, "the right image of " + where);
      s.frames.push_back(f);
    }
    if (s.frames.empty()) ThrowBadInput(path + ": lists no frames");
    s.calibration_file = IfFile(Join(base.empty() ? "." : base, "calib.txt"));
    return s;
  }
  if (!fs::is_directory(path)) ThrowBadInput(path + ": no such folder or list file");
  if (ListSynth(path, "left.png", "right.png", false, s)) return s;
  for (const auto& [l, r, cam] : {std::tuple{"image_2", "image_3", 2}, {"image_0", "image_1", 0}}) {
    if (!fs::is_directory(Join(path, l)) || !fs::is_directory(Join(path, r))) continue;
    s.layout = SequenceLayout::kKittiOdometry;
    ListPairedFolders(Join(path, l), Join(path, r), s);
    s.calibration_file = IfFile(Join(path, "calib.txt"));
    s.kitti_left_camera = cam;
    SetTimestamps(s, ReadNumbers(Join(path, "times.txt")));
    return s;
  }
  if (fs::is_directory(Join(path, "left")) && fs::is_directory(Join(path, "right"))) {
    s.layout = SequenceLayout::kLeftRightFolders;
    ListPairedFolders(Join(path, "left"), Join(path, "right"), s);
    s.calibration_file = IfFile(Join(path, "calib.txt"));
    return s;
  }
  ThrowBadInput(path +
                ": no stereo sequence (frame_NNNNNN/ folders, KITTI image_0/ + image_1/ or "
                "image_2/ + image_3/, left/ + right/, or a list file)");
}

Sequence ListRgbdSequence(const std::string& path) {
  Sequence s;
  if (!fs::is_directory(path)) ThrowBadInput(path + ": no such folder");
  if (ListSynth(path, "left.png", "depth.png", true, s)) return s;
  if (fs::is_regular_file(Join(path, "rgb.txt")) && fs::is_regular_file(Join(path, "depth.txt"))) {
    s.layout = SequenceLayout::kTum;
    s.depth_units_per_m = 5000;
    const auto rgb = ReadStampedList(Join(path, "rgb.txt"));
    const auto depth = ReadStampedList(Join(path, "depth.txt"));
    // associate.py: every pair within 0.02 s, closest first, each image used once.
    constexpr double kMaxDifference = 0.02;
    std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < rgb.size(); ++i) {
      // depth.txt is in time order in TUM's sequences, but do not rely on it.
      for (std::size_t j = 0; j < depth.size(); ++j) {
        const double dt = std::abs(rgb[i].first - depth[j].first);
        if (dt < kMaxDifference) pairs.emplace_back(dt, i, j);
      }
    }
    std::sort(pairs.begin(), pairs.end());
    std::vector<int> depth_of(rgb.size(), -1);
    std::vector<char> used(depth.size(), 0);
    for (const auto& [dt, i, j] : pairs) {
      if (depth_of[i] >= 0 || used[j]) continue;
      depth_of[i] = static_cast<int>(j);
      used[j] = 1;
    }
    std::vector<std::size_t> order(rgb.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return rgb[a].first < rgb[b].first; });
    for (const std::size_t i : order) {
      if (depth_of[i] < 0) continue;
      SequenceFrame f;
      f.image = Join(path, rgb[i].second);
      f.depth = Join(path, depth[static_cast<std::size_t>(depth_of[i])].second);
      f.timestamp_s = rgb[i].first;
      RequireFile(f.image, "the colour image listed in rgb.txt");
      RequireFile(f.depth, "the depth image listed in depth.txt");
      s.frames.push_back(f);
    }
    if (s.frames.empty()) {
      ThrowBadInput(path + ": no colour image of rgb.txt has a depth image within 0.02 s");
    }
    s.intrinsics_file = IfFile(Join(path, "camera-intrinsics.txt"));
    return s;
  }
  for (const std::string& n : SortedNames(path)) {
    if (!Numbered(n, "frame-", ".color.png")) continue;
    const std::string stem = n.substr(0, n.size() - std::string(".color.png").size());
    SequenceFrame f;
    f.image = Join(path, n);
    f.depth = Join(path, stem + ".depth.png");
    RequireFile(f.depth, "the depth image of " + f.image);
    s.frames.push_back(f);
  }
  if (!s.frames.empty()) {
    s.layout = SequenceLayout::kSevenScenes;
    s.intrinsics_file = IfFile(Join(path, "camera-intrinsics.txt"));
    return s;
  }
  ThrowBadInput(path +
                ": no image + depth sequence (frame_NNNNNN/ folders, 7-Scenes "
                "frame-NNNNNN.color.png + .depth.png, or TUM rgb.txt + depth.txt)");
}

CameraMatrix ReadCameraMatrix(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowBadInput(path + ": cannot open");
  std::vector<double> k;
  for (double v; in >> v;) k.push_back(v);
  if (k.size() != 9 || !(k[0] > 0) || !(k[4] > 0) || k[1] != 0 || k[3] != 0 || k[6] != 0 ||
      k[7] != 0 || k[8] != 1) {
    ThrowBadInput(path + ": expected a 3x3 camera matrix (fx 0 cx / 0 fy cy / 0 0 1)");
  }
  return {k[0], k[4], k[2], k[5]};
}

}  // namespace stereoplanes::io
