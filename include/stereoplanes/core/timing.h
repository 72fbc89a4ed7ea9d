// Per-stage wall-clock times that pipelines report in their results (no printing here).
#pragma once

#include <chrono>
#include <vector>

namespace stereoplanes {

struct StageTime {
  const char* stage;  ///< a string literal naming the stage
  double ms;
};

/// Appends the time since the previous lap (or construction) to `out` under a stage name.
class Stopwatch {
 public:
  explicit Stopwatch(std::vector<StageTime>& out) : out_(out) {}
  void Lap(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    out_.push_back({stage, std::chrono::duration<double, std::milli>(now - last_).count()});
    last_ = now;
  }

 private:
  std::vector<StageTime>& out_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace stereoplanes
