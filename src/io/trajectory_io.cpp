#include "stereoplanes/io/trajectory_io.h"

#include <cmath>
#include <sstream>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"

namespace stereoplanes::io {
namespace {

// Numeric rows of a text file, skipping blank and '#' lines. Every row must have `count` numbers
// (or any count when count == 0).
std::vector<std::vector<double>> ReadRows(const std::string& path, std::size_t count) {
  std::istringstream s(ReadFile(path));
  std::vector<std::vector<double>> rows;
  std::string line;
  int line_no = 0;
  while (std::getline(s, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    std::vector<double> row;
    std::string tok;
    while (ls >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (*end != '\0' || !std::isfinite(v)) {
        ThrowBadInput(path + ":" + std::to_string(line_no) + ": '" + tok +
                      "' is not a finite number");
      }
      row.push_back(v);
    }
    if (count != 0 && row.size() != count) {
      ThrowBadInput(path + ":" + std::to_string(line_no) + ": " + std::to_string(row.size()) +
                    " numbers, " + std::to_string(count) + " expected");
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

}  // namespace

Trajectory ReadTumTrajectory(const std::string& path) {
  Trajectory t;
  for (const auto& r : ReadRows(path, 8)) {
    const Eigen::Quaterniond q(r[7], r[4], r[5], r[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      ThrowBadInput(path + ": quaternion at t=" + Num(r[0]) +
                    " is not unit (|q| = " + Num(q.norm()) + ")");
    }
    Pose p;
    p.rotation = q.normalized();
    p.translation = Eigen::Vector3d(r[1], r[2], r[3]);
    t.timestamps_s.push_back(r[0]);
    t.world_from_cam.push_back(p);
  }
  return t;
}

void WriteTumTrajectory(const std::string& path, const Trajectory& t) {
  std::ostringstream s;
  s << "# timestamp tx ty tz qx qy qz qw (world_from_cam)\n";
  for (std::size_t i = 0; i < t.world_from_cam.size(); ++i) {
    const Pose& p = t.world_from_cam[i];
    const double ts = i < t.timestamps_s.size() ? t.timestamps_s[i] : static_cast<double>(i);
    s << Num(ts) << ' ' << Num(p.translation.x()) << ' ' << Num(p.translation.y()) << ' '
      << Num(p.translation.z()) << ' ' << Num(p.rotation.x()) << ' ' << Num(p.rotation.y()) << ' '
      << Num(p.rotation.z()) << ' ' << Num(p.rotation.w()) << '\n';
  }
  WriteFileAtomically(path, s.str());
}

Trajectory ReadKittiTrajectory(const std::string& path) {
  Trajectory t;
  int i = 0;
  for (const auto& r : ReadRows(path, 12)) {
    Eigen::Matrix<double, 3, 4> m;
    for (int k = 0; k < 12; ++k) m(k / 4, k % 4) = r[k];
    const Eigen::Matrix3d rot = m.leftCols<3>();
    if ((rot * rot.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3) {
      ThrowBadInput(path + ": pose " + std::to_string(i) + " has a non-orthonormal rotation");
    }
    t.timestamps_s.push_back(i++);
    t.world_from_cam.push_back(Pose::FromMatrix3x4(m));
  }
  return t;
}

void WriteKittiTrajectory(const std::string& path, const Trajectory& t) {
  std::ostringstream s;
  for (const Pose& p : t.world_from_cam) {
    const Eigen::Matrix<double, 3, 4> m = p.Matrix3x4();
    for (int k = 0; k < 12; ++k) s << (k ? " " : "") << Num(m(k / 4, k % 4));
    s << '\n';
  }
  WriteFileAtomically(path, s.str());
}

Trajectory ReadTrajectory(const std::string& path) {
  const auto rows = ReadRows(path, 0);
  if (rows.empty()) ThrowBadInput(path + ": no poses");
  if (rows[0].size() == 8) return ReadTumTrajectory(path);
  if (rows[0].size() == 12) return ReadKittiTrajectory(path);
  ThrowBadInput(path + ": " + std::to_string(rows[0].size()) +
                " numbers a line: neither TUM (8) nor KITTI (12)");
}

}  // namespace stereoplanes::io
