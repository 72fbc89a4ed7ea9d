// Trajectories: TUM ("timestamp tx ty tz qx qy qz qw" per line, '#' comments) and KITTI odometry
// (12 numbers per line, the row-major 3x4 [R | t]). Both store world_from_cam per frame.
#pragma once

#include <string>
#include <vector>

#include "stereoplanes/core/pose.h"

namespace stereoplanes::io {

struct Trajectory {
  std::vector<double> timestamps_s;  ///< one per pose; KITTI files get 0, 1, 2, ...
  std::vector<Pose> world_from_cam;
};

Trajectory ReadTumTrajectory(const std::string& path);
void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory);
Trajectory ReadKittiTrajectory(const std::string& path);
void WriteKittiTrajectory(const std::string& path, const Trajectory& trajectory);
/// By content: 8 numbers a line = TUM, 12 = KITTI.
Trajectory ReadTrajectory(const std::string& path);

}  // namespace stereoplanes::io
