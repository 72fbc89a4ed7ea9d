// Helpers shared by the tests: a temporary folder removed at the end of the test.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::testing {

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("sp_") + (info ? info->test_suite_name() : "t") + "_" +
                       (info ? info->name() : "x") + "_" + std::to_string(::getpid());
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  std::string str() const { return path_.string(); }
  /// Names of the entries in the folder (to check that nothing partial was left).
  std::size_t Count() const {
    std::size_t n = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(path_)) ++n;
    return n;
  }

 private:
  std::filesystem::path path_;
};

/// The default room rendered small and fast (160x120, fx 130, one sample a pixel), frame 0: the
/// evaluation tests' ground truth.
inline synth::RenderedFrame TinyRoomFrame() {
  synth::SynthOptions o;
  o.width = 160;
  o.height = 120;
  o.fx = 130;
  o.supersample = 1;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

/// The bench scenes' rectified rig: 640x480, fx = fy = 500, centred, 12 cm baseline.
inline StereoCalibration VgaCalibration() {
  StereoCalibration c;
  c.fx = c.fy = 500;
  c.cx = 319.5;
  c.cy = 239.5;
  c.width = 640;
  c.height = 480;
  c.baseline_m = 0.12;
  return c;
}

/// The small synthetic frames' rectified rig: 320x240, fx = fy = 250, centred, 12 cm baseline.
inline StereoCalibration SmallCalibration() {
  StereoCalibration c;
  c.fx = c.fy = 250;
  c.cx = 159.5;
  c.cy = 119.5;
  c.width = 320;
  c.height = 240;
  c.baseline_m = 0.12;
  return c;
}

}  // namespace stereoplanes::testing
