// stereoplanes map: a planar map and a trajectory of a sequence (issue 4 part 3).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/core/timing.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/ply_io.h"
#include "stereoplanes/io/sequence_io.h"
#include "stereoplanes/io/trajectory_io.h"
#include "stereoplanes/mapping/map.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/planes/planes.h"

namespace stereoplanes::cli {
namespace {

struct MapFlags {
  std::string rgbd, stereo, out;
  int max_frames = 0;
  int max_disparity = -1;  // stereo: search range end; -1 = the calibration's ndisp - 1
  bool progress = true;
  CalibFlags calib;
  GroundFlags ground;
  mapping::MapOptions options;
  std::string planes_from = "image";  // rgbd: the frames' planes from the image or the range
  patches::PatchesOptions patches;
};

// A calibration file without an image size (KITTI's) is for the sequence's images.
StereoCalibration Sized(StereoCalibration c, cv::Size size) {
  if (c.width <= 0 || c.height <= 0) {
    c.width = size.width;
    c.height = size.height;
  }
  return c;
}

StereoCalibration Intrinsics(const MapFlags& f, const io::Sequence& seq, cv::Size size) {
  if (f.calib.Given()) {
    const io::CalibrationFile cf = f.calib.Load(size);
    if (!cf.rectified) ThrowBadInput(f.calib.file + ": a rectified calibration is needed");
    return Sized(*cf.rectified, size);
  }
  if (!f.rgbd.empty() && !seq.intrinsics_file.empty()) {
    const io::CameraMatrix k = io::ReadCameraMatrix(seq.intrinsics_file);
    StereoCalibration c;
    c.fx = k.fx;
    c.fy = k.fy;
    c.cx = k.cx;
    c.cy = k.cy;
    c.width = size.width;
    c.height = size.height;
    c.baseline_m = 0.1;  // nominal: RGB-D frames have no baseline; only disparity forms use it
    c.Check(seq.intrinsics_file.c_str());
    return c;
  }
  if (seq.calibration_file.empty()) {
    ThrowBadInput((f.rgbd.empty() ? f.stereo : f.rgbd) +
                  ": the sequence has no calibration (calib.txt or camera-intrinsics.txt): give "
                  "--calib or --fx/--baseline");
  }
  CalibFlags cf;
  cf.file = seq.calibration_file;
  cf.kitti_left_camera =
      f.calib.kitti_left_camera >= 0 ? f.calib.kitti_left_camera : seq.kitti_left_camera;
  const io::CalibrationFile file = cf.Load(size);
  if (!file.rectified) ThrowBadInput(seq.calibration_file + ": a rectified calibration is needed");
  return Sized(*file.rectified, size);
}

// One frame's planes; `times` gets "read" and the pipeline's stages.
registration::View FrameView(const MapFlags& f, const io::Sequence& seq,
                             const io::SequenceFrame& ff, const StereoCalibration& calib,
                             std::vector<StageTime>& times) {
  registration::View v;
  Stopwatch clock(times);
  const cv::Mat image = io::ReadImage(ff.image);
  if (image.cols != calib.width || image.rows != calib.height) {
    ThrowBadInput(ff.image + ": image is " + std::to_string(image.cols) + "x" +
                  std::to_string(image.rows) + " but the calibration is for " +
                  std::to_string(calib.width) + "x" + std::to_string(calib.height));
  }
  v.image = image;
  const std::optional<Plane> ground = f.ground.Get();
  if (!f.rgbd.empty()) {
    patches::PatchesInput in;
    in.image = image;
    in.depth_m = io::ReadDepthPng(ff.depth, seq.depth_units_per_m);
    if (in.depth_m.size() != image.size()) ThrowBadInput(ff.depth + ": not the image's size");
    in.calibration = calib;
    in.ground_in_cam = ground;
    clock.Lap("read");
    const patches::PatchesResult r = patches::EstimatePatches(in, f.patches);
    times.insert(times.end(), r.timings.begin(), r.timings.end());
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
    po.match.max_disparity_px = f.max_disparity >= 0 ? f.max_disparity : calib.ndisp - 1;
    clock.Lap("read");
    const planes::PlanesResult r = planes::EstimatePlanes(in, po);
    times.insert(times.end(), r.timings.begin(), r.timings.end());
    v.scene = r.scene;
    // No range data: the planes' depth is not a measurement (registration would judge the
    // planes against themselves); the photometric alignment takes the depth from the planes.
    // The ground as given, or as the pipeline estimated it (3 DOF when both views have one).
    v.ground_in_cam = r.ground_in_cam;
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
                      {"ground", p.ground},
                      {"centroid_in_world",
                       {p.centroid_in_world.x(), p.centroid_in_world.y(), p.centroid_in_world.z()}},
                      {"area_m2", p.area_m2},
                      {"hull_in_world", hull},
                      {"seen_nearest_m", p.nearest_m},
                      {"frames_seen", mapping::FramesSeen(p)},
                      {"frames_in_view", p.frames_in_view},
                      {"observations", obs}});
  }
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t k = 0; k < m.world_from_cam.size(); ++k) {
    // Frame k > 0 was registered (or tried) as registrations[k - 1]: 3 DOF when both views had
    // a ground plane (given or estimated), else 6.
    const registration::RegisterResult* r = k > 0 ? &m.registrations[k - 1] : nullptr;
    frames.push_back({{"frame", k},
                      {"registered", static_cast<bool>(m.registered[k])},
                      {"dof", r ? r->dof : 0},
                      {"photometric", r && r->photometric},
                      {"motion_from_velocity", static_cast<bool>(m.from_velocity[k])},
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
  f.patches.planes_from =
      f.planes_from == "range" ? patches::PlaneSource::kRange : patches::PlaneSource::kImage;
  f.patches.Check();
  if (f.rgbd.empty() == f.stereo.empty()) {
    ThrowInvalidArgument("give one of --rgbd DIR (image + depth frames) or --stereo DIR (pairs)");
  }
  const std::string dir = f.rgbd.empty() ? f.stereo : f.rgbd;
  io::Sequence seq = f.rgbd.empty() ? io::ListStereoSequence(dir) : io::ListRgbdSequence(dir);
  std::vector<io::SequenceFrame>& frames = seq.frames;
  if (f.max_frames > 0 && static_cast<int>(frames.size()) > f.max_frames) {
    frames.resize(static_cast<std::size_t>(f.max_frames));
  }
  const cv::Size size = [&] {
    const auto s = io::ProbeImageSize(frames.front().image);
    if (!s) ThrowBadInput(frames.front().image + ": cannot read the image size");
    return *s;
  }();
  const StereoCalibration calib = Intrinsics(f, seq, size);
  if (f.rgbd.empty() && f.max_disparity < 0 && calib.ndisp <= 0) {
    ThrowInvalidArgument("no disparity range: give --max-disparity (the calibration has no ndisp)");
  }
  const bool bar = f.progress && isatty(fileno(stderr));
  std::vector<registration::View> views;
  std::vector<std::vector<StageTime>> times(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (bar) std::fprintf(stderr, "\rmap: frame %zu of %zu", k + 1, frames.size());
    views.push_back(FrameView(f, seq, frames[k], calib, times[k]));
  }
  if (bar) std::fprintf(stderr, "\rmap: registering %zu frames      \n", frames.size());
  const mapping::MapResult m = mapping::BuildMap(views, f.options);

  EnsureDirectory(f.out);
  // Timestamps: the sequence's (synth's poses.txt, KITTI's times.txt, TUM's rgb.txt, a list
  // file's) when every frame has one, else the frame index.
  const bool stamped = std::all_of(frames.begin(), frames.end(),
                                   [](const io::SequenceFrame& fr) { return fr.timestamp_s; });
  io::Trajectory t;
  for (std::size_t k = 0; k < m.world_from_cam.size(); ++k) {
    t.timestamps_s.push_back(stamped ? *frames[k].timestamp_s : static_cast<double>(k));
    t.world_from_cam.push_back(m.world_from_cam[k]);
  }
  io::WriteJson(Join(f.out, "map.json"), MapToJson(m));
  io::WritePly(Join(f.out, "map.ply"), MapMesh(m));
  io::WriteTumTrajectory(Join(f.out, "trajectory.txt"), t);
  io::WriteKittiTrajectory(Join(f.out, "trajectory_kitti.txt"), t);
  int registered = 0, by_velocity = 0;
  for (bool r : m.registered) registered += r;
  for (bool v : m.from_velocity) by_velocity += v;
  std::printf(
      "%zu frames (%s layout), %d registered (%d of them along a free direction by the "
      "velocity); %zu map planes\n",
      frames.size(), io::ToString(seq.layout), registered, by_velocity, m.planes.size());
  for (std::size_t k = 0; k < m.failures.size(); ++k) {
    if (!m.failures[k].empty())
      std::printf("frame %zu not registered: %s\n", k, m.failures[k].c_str());
  }
  // Median time a frame per stage (in the order of a frame that ran them all) and in total.
  std::vector<std::vector<StageTime>> all(frames.size());
  std::size_t longest = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    all[k] = times[k];
    if (k < m.timings.size()) all[k].insert(all[k].end(), m.timings[k].begin(), m.timings[k].end());
    if (all[k].size() > all[longest].size()) longest = k;
  }
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> per_stage;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const std::size_t k = (longest + i) % all.size();
    std::map<std::string, double> frame_ms;
    double total = 0;
    for (const StageTime& st : all[k]) {
      if (!frame_ms.count(st.stage) && !per_stage.count(st.stage)) order.push_back(st.stage);
      frame_ms[st.stage] += st.ms;
      total += st.ms;
    }
    for (const auto& [stage, ms] : frame_ms) per_stage[stage].push_back(ms);
    per_stage["total"].push_back(total);
  }
  order.push_back("total");
  std::printf("time a frame, median ms:");
  for (const std::string& stage : order) {
    std::vector<double>& v = per_stage[stage];
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    std::printf(" %s %.1f", stage.c_str(), v[v.size() / 2]);
  }
  std::printf("\n");
  std::printf("wrote %s\n", f.out.c_str());
  return kExitOk;
}

}  // namespace

void AddMapCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<MapFlags>();
  CLI::App* c = app.add_subcommand(
      "map", "a planar map and the trajectory of a sequence (frames registered by their planes)");
  c->add_option("--rgbd", f->rgbd,
                "folder of image + depth frames: synth's frame_NNNNNN/, 7-Scenes' "
                "frame-NNNNNN.color/.depth.png, or TUM RGB-D's rgb.txt + depth.txt");
  c->add_option("--stereo", f->stereo,
                "stereo frames: synth's frame_NNNNNN/, a KITTI odometry sequence (image_0/ + "
                "image_1/ or image_2/ + image_3/, calib.txt, times.txt), left/ + right/ folders, "
                "or a list file of \"[timestamp] left right\" lines");
  c->add_option("--max-disparity", f->max_disparity,
                "stereo: search range end, px (default: the calibration's ndisp - 1)");
  c->add_option("--out", f->out, "output folder")->required();
  c->add_option("--frames", f->max_frames, "use the first N frames (0 = all)")
      ->capture_default_str();
  c->add_flag("!--no-progress", f->progress, "no progress bar on the terminal");
  f->calib.Add(*c);
  f->ground.Add(*c);
  mapping::MapOptions& o = f->options;
  c->add_option("--planes-from", f->planes_from,
                "rgbd: each frame's planes from the image's segmentation, or from the depth alone "
                "(dense depth; several times faster)")
      ->check(CLI::IsMember({"image", "range"}))
      ->capture_default_str();
  c->add_option("--noise-abs", f->patches.range.noise_abs_m,
                "planes from the depth: its noise sigma(z) = noise-abs + noise-quad z^2, m")
      ->capture_default_str();
  c->add_option("--noise-quad", f->patches.range.noise_quad_per_m,
                "planes from the depth: see --noise-abs, 1/m")
      ->capture_default_str();
  c->add_option("--point-refine", o.registration.point_refine_iterations,
                "point-to-plane refinement steps of each registration with the frames' depth "
                "(0 = off)")
      ->capture_default_str();
  AddPhotometricFlags(*c, o.registration);
  c->add_option("--merge-angle", o.merge_angle_deg, "map planes merge within this angle, deg")
      ->capture_default_str();
  c->add_option("--merge-offset", o.merge_offset_m, "map planes merge within this offset, m")
      ->capture_default_str();
  c->add_option("--merge-offset-share", o.merge_offset_share,
                "... or within this share of the distance they were seen from, when more")
      ->capture_default_str();
  c->add_option("--merge-angle-max", o.merge_angle_max_deg,
                "map planes up to this angle apart merge when they stay within the offset "
                "tolerance of each other across their extents, deg")
      ->capture_default_str();
  c->add_option("--distinct-offset", o.distinct_offset_m,
                "two planes one frame sees this far apart, m (and --distinct-sigmas deviations "
                "of their fits), never become one map plane: a door proud of its wall (< 0 = off)")
      ->capture_default_str();
  c->add_option("--distinct-sigmas", o.distinct_sigmas,
                "... and this many standard deviations of that distance")
      ->capture_default_str();
  c->add_flag("!--no-velocity-prior", o.free_motion_from_velocity,
              "a frame whose planes leave one direction free (a corridor) does not register, "
              "instead of taking the motion along it from the last step's velocity");
  c->add_option("--min-frames", o.min_frames,
                "map planes seen in fewer frames are left out of the map (1 = no count)")
      ->capture_default_str();
  c->add_option("--min-seen-share", o.min_seen_share,
                "map planes seen in a smaller share of the frames that had them in view are left "
                "out of the map (0 = keep all)")
      ->capture_default_str();
  c->add_option("--merge-gap", o.merge_gap_m,
                "map planes merge when their extents come this near, m")
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("map", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
