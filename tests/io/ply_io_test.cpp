#include "stereoplanes/io/ply_io.h"

#include <fstream>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;

TEST(PlyIo, BinaryCloudWithColoursIdsAndFacesRoundTrips) {
  TempDir dir;
  PointCloud c;
  for (int i = 0; i < 50; ++i) {
    c.points.emplace_back(0.1f * i, -0.5f * i, 2.0f + 0.01f * i);
    c.colors.push_back({static_cast<std::uint8_t>(i), 7, static_cast<std::uint8_t>(255 - i)});
    c.plane_ids.push_back(i % 3 - 1);
  }
  c.faces = {{0, 1, 2}, {3, 4, 5, 6}};
  WritePly(dir / "c.ply", c);
  const PointCloud back = ReadPly(dir / "c.ply");
  ASSERT_EQ(back.points.size(), c.points.size());
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    EXPECT_EQ(back.points[i], c.points[i]);
    EXPECT_EQ(back.colors[i], c.colors[i]);
    EXPECT_EQ(back.plane_ids[i], c.plane_ids[i]);
  }
  EXPECT_EQ(back.faces, c.faces);
  // The header is the one Open3D / MeshLab / CloudCompare expect.
  std::ifstream f(dir / "c.ply");
  std::string l1, l2;
  std::getline(f, l1);
  std::getline(f, l2);
  EXPECT_EQ(l1, "ply");
  EXPECT_EQ(l2, "format binary_little_endian 1.0");
}

TEST(PlyIo, ReadsAsciiWithExtraPropertiesAndRefusesBadFiles) {
  TempDir dir;
  {
    std::ofstream f(dir / "a.ply");
    f << "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
         "property double z\nproperty float intensity\nend_header\n1 2 3 0.5\n4 5 6 0.7\n";
  }
  const PointCloud a = ReadPly(dir / "a.ply");
  ASSERT_EQ(a.points.size(), 2u);
  EXPECT_EQ(a.points[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_TRUE(a.colors.empty());
  {
    std::ofstream f(dir / "t.ply", std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n"
      << std::string(12, '\0');
  }
  EXPECT_THROW(ReadPly(dir / "t.ply"), Error);
  PointCloud bad;
  bad.points.resize(2);
  bad.faces = {{0, 1, 5}};
  EXPECT_THROW(WritePly(dir / "bad.ply", bad), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.ply"));
}

}  // namespace
}  // namespace stereoplanes::io
