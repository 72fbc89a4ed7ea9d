// stereoplanes map: a planar map and a trajectory of a sequence (issue 4 part 3).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/ply_io.h"
#include "stereoplanes/io/trajectory_io.h"
#include "stereoplanes/mapping/map.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/planes/planes.h"

namespace stereoplanes::cli {
namespace {

namespace fs = std::filesystem;

struct MapFlags {
  std::string rgbd, stereo, out;
  int max_frames = 0;
  bool progress = true;
  CalibFlags calib;
  GroundFlags ground;
  mapping::MapOptions options;
};

// One frame of a sequence: the files it is made of.
struct FrameFiles {
  std::string image, depth, right;
};

// The sequence layouts `map` reads:
// - the layout `stereoplanes synth --frames N` writes: frame_NNNNNN/left.png, right.png,
//   depth.png (16-bit mm) and calib.txt in the folder;
// - 7-Scenes: frame-NNNNNN.color.png, frame-NNNNNN.depth.png (16-bit mm, 65535 = none) and
//   camera-intrinsics.txt (the 3x3 camera matrix) — RGB-D only.
std::vector<FrameFiles> ListFrames(const std::string& dir, bool rgbd, std::string* intrinsics) {
  if (!fs::is_directory(dir)) ThrowBadInput(dir + ": not a folder");
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  std::vector<FrameFiles> out;
  // "<prefix><digits><suffix>", without std::regex (whose GCC 12 headers warn under -O2).
  auto numbered = [](const std::string& n, const std::string& prefix, const std::string& suffix) {
    if (n.size() <= prefix.size() + suffix.size() || n.compare(0, prefix.size(), prefix) != 0 ||
        n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0) {
      return false;
    }
    for (std::size_t i = prefix.size(); i < n.size() - suffix.size(); ++i) {
      if (n[i] < '0' || n[i] > '9') return false;
    }
    return true;
  };
  for (const std::string& n : names) {
    const std::string p = (fs::path(dir) / n).string();
    if (numbered(n, "frame_", "") && fs::is_directory(p)) {
      out.push_back({p + "/left.png", p + "/depth.png", p + "/right.png"});
    } else if (rgbd && numbered(n, "frame-", ".color.png")) {
      const std::string stem = n.substr(0, n.size() - std::string(".color.png").size());
      out.push_back({p, (fs::path(dir) / (stem + ".depth.png")).string(), ""});
      *intrinsics = (fs::path(dir) / "camera-intrinsics.txt").string();
    }
  }
  if (out.empty()) {
    ThrowBadInput(dir +
                  ": no frames (frame_NNNNNN/ folders, or frame-NNNNNN.color.png with "
                  "--rgbd)");
  }
  return out;
}

StereoCalibration Intrinsics(const MapFlags& f, const std::string& dir,
                             const std::string& intrinsics, cv::Size size) {
  if (f.calib.Given()) {
    const io::CalibrationFile cf = f.calib.Load(size);
    if (!cf.rectified) ThrowBadInput(f.calib.file + ": a rectified calibration is needed");
    return *cf.rectified;
  }
  if (!intrinsics.empty()) {
    std::ifstream in(intrinsics);
    std::vector<double> k;
    for (double v; in >> v;) k.push_back(v);
    if (k.size() < 9) ThrowBadInput(intrinsics + ": expected the 3x3 camera matrix");
    StereoCalibration c;
    c.fx = k[0];
    c.fy = k[4];
    c.cx = k[2];
    c.cy = k[5];
    c.width = size.width;
    c.height = size.height;
    c.baseline_m = 0.1;  // nominal: RGB-D frames have no baseline; only disparity forms use it
    c.Check(intrinsics.c_str());
    return c;
  }
  const std::string calib = (fs::path(dir) / "calib.txt").string();
  if (!fs::exists(calib)) ThrowBadInput(dir + ": no calib.txt (or give --calib)");
  CalibFlags cf;
  cf.file = calib;
  const io::CalibrationFile file = cf.Load(size);
  if (!file.rectified) ThrowBadInput(calib + ": a rectified calibration is needed");
  return *file.rectified;
}

registration::View FrameView(const MapFlags& f, const FrameFiles& ff,
                             const StereoCalibration& calib) {
  registration::View v;
  const cv::Mat image = io::ReadImage(ff.image);
  if (image.cols != calib.width || image.rows != calib.height) {
    ThrowBadInput(ff.image + ": not the calibration's image size");
  }
  v.image = image;
  const std::optional<Plane> ground = f.ground.Get();
  if (!f.rgbd.empty()) {
    patches::PatchesInput in;
    in.image = image;
    in.depth_m = io::ReadDepthPngMm(ff.depth);
    if (in.depth_m.size() != image.size()) ThrowBadInput(ff.depth + ": not the image's size");
    in.calibration = calib;
    in.ground_in_cam = ground;
    const patches::PatchesResult r = patches::EstimatePatches(in, patches::PatchesOptions{});
    v.scene = r.scene;
    v.depth_m = in.depth_m;
    v.ground_in_cam = r.ground_in_cam;
  } else {
    planes::PlanesInput in;
    in.left = image;
    in.right = io::ReadImage(ff.right);
    if (in.right.size() != image.size()) ThrowBadInput(ff.right + ": not the left image's size");
    in.calibration = calib;
    in.ground_in_cam = ground;
    planes::PlanesOptions po;
    if (calib.ndisp > 0) po.match.max_disparity_px = calib.ndisp - 1;
    const planes::PlanesResult r = planes::EstimatePlanes(in, po);
    v.scene = r.scene;
    v.depth_m = r.depth_m;
    v.ground_in_cam = ground;
  }
  return v;
}

nlohmann::json MapToJson(const mapping::MapResult& m) {
  nlohmann::json planes = nlohmann::json::array();
  for (const mapping::MapPlane& p : m.planes) {
    nlohmann::json hull = nlohmann::json::array(), obs = nlohmann::json::array();
    for (const auto& x : p.hull_in_world) hull.push_back({x.x(), x.y(), x.z()});
    for (const auto& o : p.observations) obs.push_back({{"frame", o.frame}, {"plane", o.plane_id}});
    const Eigen::Vector3d& n = p.plane_in_world.normal;
    planes.push_back({{"id", p.id},
                      {"normal", {n.x(), n.y(), n.z()}},
                      {"offset_m", p.plane_in_world.offset_m},
                      {"class", ToString(p.plane_class)},
                      {"area_m2", p.area_m2},
                      {"hull_in_world", hull},
                      {"observations", obs}});
  }
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t k = 0; k < m.world_from_cam.size(); ++k) {
    frames.push_back({{"frame", k},
                      {"registered", static_cast<bool>(m.registered[k])},
                      {"failure", m.failures[k]}});
  }
  return {{"schema", "stereoplanes.map"},
          {"version", 1},
          {"world", "the first frame's camera frame"},
          {"planes", planes},
          {"frames", frames}};
}

io::PointCloud MapMesh(const mapping::MapResult& m) {
  io::PointCloud mesh;
  for (const mapping::MapPlane& p : m.planes) {
    if (p.hull_in_world.size() < 3) continue;
    std::vector<std::int32_t> face;
    const std::uint8_t r = static_cast<std::uint8_t>(60 + (p.id * 97) % 180),
                       g = static_cast<std::uint8_t>(60 + (p.id * 57) % 180),
                       b = static_cast<std::uint8_t>(60 + (p.id * 31) % 180);
    for (const auto& x : p.hull_in_world) {
      face.push_back(static_cast<std::int32_t>(mesh.points.size()));
      mesh.points.push_back(x.cast<float>());
      mesh.colors.push_back({r, g, b});
      mesh.plane_ids.push_back(p.id);
    }
    mesh.faces.push_back(face);
  }
  return mesh;
}

int Run(MapFlags& f) {
  f.options.Check();
  if (f.rgbd.empty() == f.stereo.empty()) {
    ThrowInvalidArgument("give one of --rgbd DIR (image + depth frames) or --stereo DIR (pairs)");
  }
  const std::string dir = f.rgbd.empty() ? f.stereo : f.rgbd;
  std::string intrinsics;
  std::vector<FrameFiles> frames = ListFrames(dir, !f.rgbd.empty(), &intrinsics);
  if (f.max_frames > 0 && static_cast<int>(frames.size()) > f.max_frames) {
    frames.resize(static_cast<std::size_t>(f.max_frames));
  }
  const cv::Size size = [&] {
    const auto s = io::ProbeImageSize(frames.front().image);
    if (!s) ThrowBadInput(frames.front().image + ": cannot read the image size");
    return *s;
  }();
  const StereoCalibration calib = Intrinsics(f, dir, intrinsics, size);
  const bool bar = f.progress && isatty(fileno(stderr));
  std::vector<registration::View> views;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (bar) std::fprintf(stderr, "\rmap: frame %zu of %zu", k + 1, frames.size());
    views.push_back(FrameView(f, frames[k], calib));
  }
  if (bar) std::fprintf(stderr, "\rmap: registering %zu frames      \n", frames.size());
  const mapping::MapResult m = mapping::BuildMap(views, f.options);

  EnsureDirectory(f.out);
  // Timestamps: those of the folder's poses.txt (what synth writes) when it lists every frame,
  // else the frame index.
  std::vector<double> stamps;
  if (const std::string poses = (fs::path(dir) / "poses.txt").string(); fs::exists(poses)) {
    stamps = io::ReadTumTrajectory(poses).timestamps_s;
  }
  io::Trajectory t;
  for (std::size_t k = 0; k < m.world_from_cam.size(); ++k) {
    t.timestamps_s.push_back(stamps.size() >= frames.size() ? stamps[k] : static_cast<double>(k));
    t.world_from_cam.push_back(m.world_from_cam[k]);
  }
  io::WriteJson(Join(f.out, "map.json"), MapToJson(m));
  io::WritePly(Join(f.out, "map.ply"), MapMesh(m));
  io::WriteTumTrajectory(Join(f.out, "trajectory.txt"), t);
  io::WriteKittiTrajectory(Join(f.out, "trajectory_kitti.txt"), t);
  int registered = 0;
  for (bool r : m.registered) registered += r;
  std::printf("%zu frames, %d registered; %zu map planes\n", frames.size(), registered,
              m.planes.size());
  for (std::size_t k = 0; k < m.failures.size(); ++k) {
    if (!m.failures[k].empty())
      std::printf("frame %zu not registered: %s\n", k, m.failures[k].c_str());
  }
  std::printf("wrote %s\n", f.out.c_str());
  return kExitOk;
}

}  // namespace

void AddMapCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<MapFlags>();
  CLI::App* c = app.add_subcommand(
      "map", "a planar map and the trajectory of a sequence (frames registered by their planes)");
  c->add_option("--rgbd", f->rgbd,
                "folder of image + depth frames (synth's frame_NNNNNN/ or 7-Scenes' "
                "frame-NNNNNN.color/.depth.png)");
  c->add_option("--stereo", f->stereo, "folder of stereo frames (synth's frame_NNNNNN/)");
  c->add_option("--out", f->out, "output folder")->required();
  c->add_option("--frames", f->max_frames, "use the first N frames (0 = all)")
      ->capture_default_str();
  c->add_flag("!--no-progress", f->progress, "no progress bar on the terminal");
  f->calib.Add(*c);
  f->ground.Add(*c);
  mapping::MapOptions& o = f->options;
  c->add_option("--merge-angle", o.merge_angle_deg, "map planes merge within this angle, deg")
      ->capture_default_str();
  c->add_option("--merge-offset", o.merge_offset_m, "map planes merge within this offset, m")
      ->capture_default_str();
  c->add_option("--merge-gap", o.merge_gap_m,
                "map planes merge when their extents come this near, m")
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("map", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
