// stereoplanes patches: planar patches from an image and a sparse range map (seed 001).
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/patches/patches.h"

namespace stereoplanes::cli {
namespace {

struct PatchesFlags {
  std::string image, range, out, kind = "depth";
  double scale = 1;
  CalibFlags calib;
  GroundFlags ground;
  patches::PatchesOptions options;
};

// The range map as depth in metres: a 16-bit PNG in millimetres or a PFM in metres (depth); a
// KITTI 16-bit PNG or a PFM (disparity, converted with the calibration).
cv::Mat1f ReadRange(const PatchesFlags& f, const StereoCalibration& calib) {
  const std::string ext = io::LowerExtension(f.range);
  cv::Mat1f map;
  if (f.kind == "depth") {
    map = ext == "pfm" ? io::ReadPfm(f.range) : io::ReadDepthPngMm(f.range);
    if (f.scale != 1) map *= f.scale;
    return map;
  }
  map = ext == "pfm" ? io::ReadPfm(f.range) : io::ReadKittiDisparity(f.range);
  cv::Mat1f depth(map.size(), 0.0f);
  for (int i = 0; i < static_cast<int>(map.total()); ++i) {
    if (IsValidDisparity(map(i))) {
      const double z = calib.DepthFromDisparity(f.scale * static_cast<double>(map(i)));
      if (std::isfinite(z)) depth(i) = static_cast<float>(z);
    }
  }
  return depth;
}

int Run(PatchesFlags& f) {
  patches::PatchesInput in;
  in.image = io::ReadImage(f.image);
  const io::CalibrationFile cf = f.calib.Load(in.image.size());
  if (!cf.rectified) {
    ThrowBadInput(f.calib.file + ": a rectified calibration (or plain values) is needed");
  }
  in.calibration = *cf.rectified;
  in.depth_m = ReadRange(f, in.calibration);
  if (in.depth_m.size() != in.image.size()) {
    ThrowBadInput(f.range + ": " + std::to_string(in.depth_m.cols) + "x" +
                  std::to_string(in.depth_m.rows) + " differs from the image " + f.image + " (" +
                  std::to_string(in.image.cols) + "x" + std::to_string(in.image.rows) + ")");
  }
  in.ground_in_cam = f.ground.Get();
  f.options.Check();
  const patches::PatchesResult r = patches::EstimatePatches(in, f.options);

  EnsureDirectory(f.out);
  io::WriteDepthPngMm(Join(f.out, "depth_filled.png"), r.filled_depth_m);
  io::WriteImage(Join(f.out, "filled_mask.png"), r.filled_mask);
  WritePlanarOutputs(f.out, in.image, r.segmentation, r.scene, r.filled_depth_m, in.calibration);

  int planar = 0, vertical = 0, filled = 0, replaced = 0;
  for (const auto& reg : r.regions) {
    planar += reg.planar;
    vertical += reg.planar && reg.vertical_model;
  }
  for (unsigned char m : r.filled_mask) {
    filled += m == 1;
    replaced += m == 2;
  }
  std::printf("%zu regions: %d planar (%d by the ground-projection model); %zu planes; ground %s\n",
              r.segmentation.regions.size(), planar, vertical, r.scene.planes.size(),
              r.ground_in_cam ? (r.ground_estimated ? "estimated" : "given") : "unknown");
  std::printf("filled %d holes and replaced %d outliers\n", filled, replaced);
  PrintPlaneTable(r.scene, static_cast<long>(in.image.total()));
  PrintTimings(r.timings, f.out);
  return kExitOk;
}

}  // namespace

void AddPatchesCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<PatchesFlags>();
  CLI::App* c = app.add_subcommand(
      "patches", "planar patches from an image and a sparse range map, holes filled (seed 001)");
  patches::PatchesOptions& o = f->options;
  c->add_option("--image", f->image, "reference image")->required();
  c->add_option("--range", f->range,
                "range map: depth (16-bit PNG in mm, PFM in m) or disparity (KITTI PNG, PFM)")
      ->required();
  c->add_option("--range-kind", f->kind, "depth or disparity")
      ->check(CLI::IsMember({"depth", "disparity"}))
      ->capture_default_str();
  c->add_option("--range-scale", f->scale, "multiplies the range values")->capture_default_str();
  c->add_option("--out", f->out, "output folder")->required();
  f->calib.Add(*c);
  f->ground.Add(*c);
  c->add_option("--min-points", o.min_points, "range points a region needs for a plane")
      ->capture_default_str();
  c->add_option("--inlier-abs", o.inlier_abs_m, "inlier distance, m")->capture_default_str();
  c->add_option("--inlier-rel", o.inlier_rel, "inlier distance per metre of depth")
      ->capture_default_str();
  c->add_option("--min-inliers", o.min_inlier_fraction, "inlier share of a planar region")
      ->capture_default_str();
  c->add_option("--ransac-iterations", o.ransac_iterations, "RANSAC samples per region")
      ->capture_default_str();
  c->add_option("--seed", o.seed, "RANSAC seed")->capture_default_str();
  c->add_option("--vertical-tolerance", o.vertical_tolerance_deg,
                "planes this near vertical try the Hough ground-projection model, degrees")
      ->capture_default_str();
  c->add_option("--merge-angle", o.merge_angle_deg, "largest normal angle of merged planes")
      ->capture_default_str();
  c->add_option("--min-plane", o.min_plane_px, "smallest plane kept, px")->capture_default_str();
  c->add_option("--ground-search", o.ground_search_deg,
                "estimate the ground among planes this near the camera's up, degrees (0 = no)")
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("patches", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
