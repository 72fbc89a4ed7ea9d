// Per-stage wall-clock times that pipelines report in their results (no printing here).
#pragma once

#include <chrono>
#include <cstring>
#include <vector>

namespace stereoplanes {

struct StageTime {
  const char* stage;  ///< a string literal naming the stage
  double ms;
};

/// Appends the time since the previous lap (or construction) to `out` under a stage name; a
/// stage run again (a second pass) adds to its entry.
class Stopwatch {
 public:
  explicit Stopwatch(std::vector<StageTime>& out) : out_(out) {}
  void Lap(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    for (StageTime& t : out_) {
      if (!std::strcmp(t.stage, stage)) {
        t.ms += ms;
        return;
      }
    }
    out_.push_back({stage, ms});
  }

 private:
  std::vector<StageTime>& out_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace stereoplanes
