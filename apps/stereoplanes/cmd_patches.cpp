// stereoplanes patches: planar patches from an image and a sparse range map (seed 001).
#include <algorithm>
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
  std::string image, range, out, kind = "depth", planes_from = "image";
  double scale = 1;
  CalibFlags calib;
  GroundFlags ground;
  patches::PatchesOptions options;
};

// The range map as read: depth in metres (a 16-bit PNG in millimetres or a PFM in metres), or a
// disparity map (a KITTI 16-bit PNG or a PFM), scaled by --range-scale.
cv::Mat1f ReadRange(const PatchesFlags& f) {
  const bool pfm = io::LowerExtension(f.range) == "pfm";
  cv::Mat1f map = pfm                 ? io::ReadPfm(f.range)
                  : f.kind == "depth" ? io::ReadDepthPngMm(f.range)
                                      : io::ReadKittiDisparity(f.range);
  if (f.scale != 1) map *= f.scale;
  return map;
}

// The range map as depth in metres: a disparity map converted with the calibration.
cv::Mat1f ToDepth(const PatchesFlags& f, const cv::Mat1f& map, const StereoCalibration& calib) {
  if (f.kind == "depth") return map;
  cv::Mat1f depth(map.size(), 0.0f);
  for (int i = 0; i < static_cast<int>(map.total()); ++i) {
    if (IsValidDisparity(map(i))) {
      const double z = calib.DepthFromDisparity(static_cast<double>(map(i)));
      if (std::isfinite(z)) depth(i) = static_cast<float>(z);
    }
  }
  return depth;
}

int Run(PatchesFlags& f) {
  patches::PatchesInput in;
  f.options.planes_from =
      f.planes_from == "range" ? patches::PlaneSource::kRange : patches::PlaneSource::kImage;
  if (f.image.empty() && f.options.planes_from == patches::PlaneSource::kImage) {
    ThrowBadInput("--image is needed to take planes from the image (or --planes-from range)");
  }
  if (!f.image.empty()) in.image = io::ReadImage(f.image);
  const cv::Mat1f range = ReadRange(f);
  // The calibration's size check needs the frame size: the image's, else the range map's.
  const io::CalibrationFile cf = f.calib.Load(in.image.empty() ? range.size() : in.image.size());
  if (!cf.rectified) {
    ThrowBadInput(f.calib.file + ": a rectified calibration (or plain values) is needed");
  }
  in.calibration = *cf.rectified;
  in.depth_m = ToDepth(f, range, in.calibration);
  if (!in.image.empty() && in.depth_m.size() != in.image.size()) {
    ThrowBadInput(f.range + ": " + std::to_string(in.depth_m.cols) + "x" +
                  std::to_string(in.depth_m.rows) + " differs from the image " + f.image + " (" +
                  std::to_string(in.image.cols) + "x" + std::to_string(in.image.rows) + ")");
  }
  // A range map without one valid pixel is bad input here (the library gives no planes for
  // it, which `map` needs for a blank frame of a sequence).
  if (std::none_of(in.depth_m.begin(), in.depth_m.end(), IsValidDepth)) {
    ThrowBadInput(f.range + ": no valid range pixel (every value is zero, negative or not finite" +
                  std::string(f.scale != 1 ? " after --range-scale)" : ")"));
  }
  in.ground_in_cam = f.ground.Get();
  f.options.Check();
  const patches::PatchesResult r = patches::EstimatePatches(in, f.options);
  // Without an image the outputs are drawn on the colourised range.
  const cv::Mat shown = in.image.empty() ? DepthPreview(in.depth_m) : in.image;

  EnsureDirectory(f.out);
  io::WriteDepthPngMm(Join(f.out, "depth_filled.png"), r.filled_depth_m);
  io::WriteImage(Join(f.out, "filled_mask.png"), r.filled_mask);
  WritePlanarOutputs(f.out, shown, r.segmentation, r.scene, r.filled_depth_m, in.calibration);

  int planar = 0, vertical = 0, filled = 0, replaced = 0;
  for (const auto& reg : r.regions) {
    planar += reg.planar;
    vertical += reg.planar && reg.vertical_model;
  }
  for (unsigned char m : r.filled_mask) {
    filled += m == 1;
    replaced += m == 2;
  }
  const char* ground = r.ground_in_cam ? (r.ground_estimated ? "estimated" : "given") : "unknown";
  if (f.options.planes_from == patches::PlaneSource::kRange) {
    std::printf("%zu planes from the range alone; ground %s\n", r.scene.planes.size(), ground);
  } else {
    std::printf(
        "%zu regions: %d planar (%d by the ground-projection model); %zu planes; ground %s\n",
        r.segmentation.regions.size(), planar, vertical, r.scene.planes.size(), ground);
  }
  std::printf("filled %d holes and replaced %d outliers\n", filled, replaced);
  PrintPlaneTable(r.scene, static_cast<long>(in.depth_m.total()));
  PrintTimings(r.timings, f.out);
  return kExitOk;
}

}  // namespace

void AddPatchesCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<PatchesFlags>();
  CLI::App* c = app.add_subcommand(
      "patches", "planar patches from an image and a sparse range map, holes filled (seed 001)");
  patches::PatchesOptions& o = f->options;
  c->add_option("--image", f->image, "reference image (optional with --planes-from range)");
  c->add_option("--planes-from", f->planes_from,
                "regions from the image's segmentation, or from the range alone (dense range)")
      ->check(CLI::IsMember({"image", "range"}))
      ->capture_default_str();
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
  c->add_option("--cell", o.range.cell_px, "range planes: cell side, px")->capture_default_str();
  c->add_option("--noise-abs", o.range.noise_abs_m,
                "range planes: depth noise sigma(z) = noise-abs + noise-quad z^2, m")
      ->capture_default_str();
  c->add_option("--noise-quad", o.range.noise_quad_per_m, "range planes: see --noise-abs, 1/m")
      ->capture_default_str();
  c->add_option("--inlier-sigma", o.range.inlier_factor,
                "range planes: a pixel is on a plane within this many sigma")
      ->capture_default_str();
  c->add_option("--ground-search", o.ground_search_deg,
                "estimate the ground among planes this near the camera's up, degrees (0 = no)")
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("patches", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
