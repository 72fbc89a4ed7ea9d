// Helpers the bench programs share: medians, elapsed times, the process set-up.
#pragma once

#include <malloc.h>

#include <algorithm>
#include <chrono>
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

}  // namespace stereoplanes::bench
