#include "stereoplanes/io/trajectory_io.h"

#include <fstream>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;

Trajectory Example() {
  Trajectory t;
  for (int i = 0; i < 5; ++i) {
    Pose p;
    p.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0, 1, 0.2).normalized()));
    p.translation = Eigen::Vector3d(0.1 * i, 0.02 * i * i, -0.3 * i);
    t.timestamps_s.push_back(1305031102.175304 + 0.033 * i);
    t.world_from_cam.push_back(p);
  }
  return t;
}

TEST(TrajectoryIo, TumAndKittiRoundTrip) {
  TempDir dir;
  const Trajectory t = Example();
  WriteTumTrajectory(dir / "t.txt", t);
  WriteKittiTrajectory(dir / "k.txt", t);
  const Trajectory tum = ReadTrajectory(dir / "t.txt");
  const Trajectory kitti = ReadTrajectory(dir / "k.txt");
  ASSERT_EQ(tum.world_from_cam.size(), 5u);
  ASSERT_EQ(kitti.world_from_cam.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(tum.timestamps_s[i], t.timestamps_s[i]);
    EXPECT_TRUE(tum.world_from_cam[i].IsApprox(t.world_from_cam[i], 1e-12, 1e-6));
    EXPECT_TRUE(kitti.world_from_cam[i].IsApprox(t.world_from_cam[i], 1e-12, 1e-6));
    EXPECT_EQ(kitti.timestamps_s[i], i);
  }
}

TEST(TrajectoryIo, BadLinesAreReportedWithTheirNumber) {
  TempDir dir;
  {
    std::ofstream f(dir / "bad.txt");
    f << "# comment\n0 1 2 3 0 0 0 1\n1 1 2 3 0 0 0\n";
  }
  try {
    ReadTumTrajectory(dir / "bad.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
  {
    std::ofstream f(dir / "q.txt");
    f << "0 1 2 3 0 0 0 2\n";
  }
  EXPECT_THROW(ReadTumTrajectory(dir / "q.txt"), Error);
  {
    std::ofstream f(dir / "n.txt");
    f << "0 1 2 nan 0 0 0 1\n";
  }
  EXPECT_THROW(ReadTumTrajectory(dir / "n.txt"), Error);
}

}  // namespace
}  // namespace stereoplanes::io
