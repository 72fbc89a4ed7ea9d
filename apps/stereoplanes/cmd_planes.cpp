// stereoplanes planes: the planar stereo pipeline on a rectified (or rectifiable) pair.
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/ply_io.h"
#include "stereoplanes/planes/planes.h"
#include "stereoplanes/viz/viz.h"

namespace stereoplanes::cli {
namespace {

struct PlanesFlags {
  std::string left, right, out, segment = "graph";
  std::vector<double> ground_plane;  // nx ny nz d
  double ground_height_m = 0, ground_pitch_deg = 0, ground_roll_deg = 0;
  int min_disparity = 0, max_disparity = -1;
  CalibFlags calib;
  planes::PlanesOptions options;
};

int Run(PlanesFlags& f) {
  StereoPair pair = LoadPair(f.left, f.right, f.calib, true);
  planes::PlanesInput in;
  in.left = pair.left;
  in.right = pair.right;
  in.calibration = *pair.calibration;
  if (!f.ground_plane.empty()) {
    if (f.ground_plane.size() != 4) ThrowInvalidArgument("--ground-plane needs nx,ny,nz,d");
    const auto g = Plane::FromNormalOffset(
        {f.ground_plane[0], f.ground_plane[1], f.ground_plane[2]}, f.ground_plane[3]);
    if (!g || !(g->offset_m > 0)) {
      ThrowInvalidArgument("--ground-plane: the normal must be non-zero and d non-zero");
    }
    in.ground_in_cam = *g;
  } else if (f.ground_height_m > 0) {
    in.ground_in_cam =
        planes::GroundPlaneFromAttitude(f.ground_height_m, f.ground_pitch_deg, f.ground_roll_deg);
  }
  match::MatchOptions& mo = f.options.match;
  mo.min_disparity_px = f.min_disparity;
  if (f.max_disparity >= 0) {
    mo.max_disparity_px = f.max_disparity;
  } else if (in.calibration.ndisp > 0) {
    mo.max_disparity_px = f.min_disparity + in.calibration.ndisp - 1;
  } else {
    ThrowInvalidArgument("no disparity range: give --max-disparity (the calibration has no ndisp)");
  }
  f.options.segment.method = f.segment == "meanshift" ? segment::SegmentMethod::kMeanShift
                                                      : segment::SegmentMethod::kGraph;
  f.options.Check();

  planes::PlanesResult r;
  try {
    r = planes::EstimatePlanes(in, f.options);
  } catch (const Error& e) {
    // Name the file behind a problem with the left image.
    if (e.kind() == ErrorKind::kBadInput &&
        std::string(e.what()).find("left image") != std::string::npos) {
      ThrowBadInput(f.left + ": " + e.what());
    }
    throw;
  }

  EnsureDirectory(f.out);
  io::WriteJson(Join(f.out, "planes.json"), io::SceneToJson(r.scene));
  io::WriteLabelImage(Join(f.out, "plane_id.png"), r.scene.plane_labels);
  io::WritePfm(Join(f.out, "disparity.pfm"), r.disparity_px);
  io::WriteDepthPngMm(Join(f.out, "depth.png"), r.depth_m);
  double zmin = 1e9, zmax = 0;
  for (float z : r.depth_m) {
    if (!IsValidDepth(z)) continue;
    zmin = std::min(zmin, static_cast<double>(z));
    zmax = std::max(zmax, static_cast<double>(z));
  }
  io::WriteImage(Join(f.out, "depth_color.png"), viz::ColorizeDepth(r.depth_m, zmin, zmax));
  io::WritePly(Join(f.out, "cloud.ply"),
               viz::MakePointCloud(r.depth_m, in.left, r.scene.plane_labels, in.calibration));
  io::WriteImage(
      Join(f.out, "overlay.png"),
      viz::DrawOverlay(in.left, r.segmentation, r.scene, static_cast<int>(in.left.total() / 100)));

  std::printf("%zu regions, %zu interest points (%d reliable matches), %zu planes, %zu relations\n",
              r.segmentation.regions.size(), r.boundaries.points.size(), r.reliable_matches,
              r.scene.planes.size(), r.scene.relations.size());
  std::printf("  %-4s %-8s %-24s %8s %8s %8s %5s\n", "id", "class", "normal (a, b, c)", "dist_m",
              "area_m2", "area_px", "conf");
  for (const ScenePlane& p : r.scene.planes) {
    if (p.area_px * 200 < static_cast<long>(in.left.total())) continue;  // table: >= 0.5 %
    std::printf("  %-4d %-8s (%6.3f, %6.3f, %6.3f) %8.3f %8.3f %8d %5.2f\n", p.id,
                ToString(p.plane_class), p.plane_in_cam.normal.x(), p.plane_in_cam.normal.y(),
                p.plane_in_cam.normal.z(), p.distance_m, p.area_m2, p.area_px, p.confidence);
  }
  std::ostringstream t;
  double total = 0;
  for (const auto& s : r.timings) {
    t << " " << s.stage << " " << static_cast<int>(std::lround(s.ms)) << "ms";
    total += s.ms;
  }
  std::printf("time %.0f ms:%s\nwrote %s/\n", total, t.str().c_str(), f.out.c_str());
  return kExitOk;
}

}  // namespace

void AddPlanesCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<PlanesFlags>();
  CLI::App* c = app.add_subcommand("planes",
                                   "planar surfaces, their relations and dense depth "
                                   "from a stereo pair (seed 000)");
  planes::PlanesOptions& o = f->options;
  c->add_option("--left", f->left, "left (reference) image")->required();
  c->add_option("--right", f->right, "right image")->required();
  c->add_option("--out", f->out, "output folder")->required();
  f->calib.Add(*c);
  c->add_option("--ground-plane", f->ground_plane, "ground plane in the camera frame: nx,ny,nz,d")
      ->delimiter(',')
      ->expected(4);
  c->add_option("--ground-height", f->ground_height_m, "camera height above the ground, m")
      ->check(CLI::PositiveNumber);
  c->add_option("--ground-pitch", f->ground_pitch_deg, "camera pitch, degrees, + looks down");
  c->add_option("--ground-roll", f->ground_roll_deg, "camera roll, degrees");
  c->add_option("--min-disparity", f->min_disparity, "search range start, px")
      ->capture_default_str();
  c->add_option("--max-disparity", f->max_disparity,
                "search range end, px (default: min + the calibration's ndisp - 1)");
  c->add_option("--segment", f->segment, "graph (fast default) or meanshift (the paper's)")
      ->check(CLI::IsMember({"graph", "meanshift"}))
      ->capture_default_str();
  c->add_option("--graph-k", o.segment.graph_k, "graph segmentation scale")->capture_default_str();
  c->add_option("--min-region", o.segment.min_region_px, "smallest region, px")
      ->capture_default_str();
  c->add_option("--max-confidence", o.match.max_confidence_ratio,
                "largest SAD1/SAD2 of a reliable match")
      ->capture_default_str();
  c->add_option("--ground-sad", o.match.ground_max_mean_sad,
                "largest mean SAD of a ground region, grey levels")
      ->capture_default_str();
  c->add_option("--inlier-px", o.fit.inlier_threshold_px, "RANSAC inlier threshold, px")
      ->capture_default_str();
  c->add_option("--ransac-iterations", o.fit.iterations, "RANSAC samples per region")
      ->capture_default_str();
  c->add_option("--seed", o.fit.seed, "RANSAC seed")->capture_default_str();
  c->add_option("--region-cost", o.merge.max_region_cost,
                "largest mean SAD of a region under its plane, grey levels")
      ->capture_default_str();
  c->add_option("--merge-disparity", o.merge.max_disparity_difference_px,
                "largest disparity difference of merged planes, px")
      ->capture_default_str();
  c->add_option("--merge-angle", o.merge.max_angle_deg, "largest normal angle of merged planes")
      ->capture_default_str();
  c->add_option("--refine-iterations", o.refine.iterations,
                "photometric plane refinement steps (0 = off)")
      ->capture_default_str();
  c->add_option("--min-plane", o.min_plane_px, "smallest plane kept, px")->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("planes", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
