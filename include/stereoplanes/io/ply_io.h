// Binary little-endian PLY point clouds and meshes, as Open3D, MeshLab and CloudCompare read them:
// vertex x y z (float), red green blue (uchar), plane_id (int, -1 = none); face vertex_indices
// (uchar count, int indices).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace stereoplanes::io {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;              ///< metres
  std::vector<std::array<std::uint8_t, 3>> colors;  ///< RGB; empty or one per point
  std::vector<std::int32_t> plane_ids;              ///< empty or one per point
  std::vector<std::vector<std::int32_t>> faces;     ///< polygons as vertex indices (may be empty)
};

/// Writes atomically. Throws Error(kRuntime) when colours or ids do not match the point count or a
/// face index is out of range.
void WritePly(const std::string& path, const PointCloud& cloud);
/// Reads binary little-endian or ASCII PLY with float/double x y z, optional uchar
/// red green blue, optional int plane_id and optional faces; other vertex properties are skipped.
PointCloud ReadPly(const std::string& path);

}  // namespace stereoplanes::io
