// Helpers the bench programs share: medians, elapsed times, the process set-up.
#pragma once

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

namespace stereoplanes::bench {

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Milliseconds since `start`.
inline double Ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

/// One OpenCV thread (the figures are single-thread), and large buffers kept in the heap as the
/// CLI does (apps/stereoplanes/main.cpp): page faults on fresh buffers cost more than some
/// stages on virtual machines.
inline void SetUpProcess() {
  cv::setNumThreads(1);
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

/// The first of `names` that exists in `dir`, or "".
inline std::string FirstExisting(const std::filesystem::path& dir,
                                 std::initializer_list<const char*> names) {
  for (const char* n : names) {
    if (std::filesystem::exists(dir / n)) return (dir / n).string();
  }
  return "";
}

/// The Middlebury 2014 scenes under `root`, sorted: every folder holding im0.png, im1.png,
/// calib.txt and disp0.pfm (or disp0GT.pfm).
inline std::vector<std::filesystem::path> Middlebury2014Scenes(const std::string& root) {
  std::vector<std::filesystem::path> dirs;
  if (!std::filesystem::is_directory(root)) return dirs;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    if (e.is_directory() && std::filesystem::exists(e.path() / "im0.png") &&
        std::filesystem::exists(e.path() / "im1.png") &&
        std::filesystem::exists(e.path() / "calib.txt") &&
        !FirstExisting(e.path(), {"disp0.pfm", "disp0GT.pfm"}).empty()) {
      dirs.push_back(e.path());
    }
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

}  // namespace stereoplanes::bench
