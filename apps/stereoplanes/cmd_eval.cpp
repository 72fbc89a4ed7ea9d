// stereoplanes eval disparity|planes|planes-metric|trajectory: scores against ground truth, prints
// a table and optionally writes a JSON report (docs/SCHEMA.md).
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/eval/disparity_eval.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/eval/plane_metric_eval.h"
#include "stereoplanes/eval/trajectory_eval.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/trajectory_io.h"

namespace stereoplanes::cli {
namespace {

using nlohmann::json;

// JSON cannot hold NaN or inf: such values become null.
json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

struct DisparityFlags {
  std::string gt, gt_right, est, mask_nonocc, mask_disc, json_out;
  double gt_scale = 1.0, est_scale = 1.0;
  eval::DisparityEvalOptions options;
};

int RunDisparity(const DisparityFlags& f) {
  f.options.Check();
  const cv::Mat1f gt = io::ReadDisparity(f.gt, f.gt_scale);
  const cv::Mat1f est = io::ReadDisparity(f.est, f.est_scale);
  if (est.size() != gt.size()) {
    ThrowBadInput(f.est + ": estimate is " + std::to_string(est.cols) + "x" +
                  std::to_string(est.rows) + ", ground truth " + f.gt + " is " +
                  std::to_string(gt.cols) + "x" + std::to_string(gt.rows));
  }
  cv::Mat1f gt_right;
  if (!f.gt_right.empty()) {
    gt_right = io::ReadDisparity(f.gt_right, f.gt_scale);
    if (gt_right.size() != gt.size()) ThrowBadInput(f.gt_right + ": size differs from " + f.gt);
  }
  eval::DisparityMasks masks = eval::DeriveDisparityMasks(gt, gt_right, f.options);
  io::ImageReadOptions grey;
  grey.mode = io::ImageMode::kGrey;
  if (!f.mask_nonocc.empty()) {
    masks.nonocc = eval::MaskFromImage(io::ReadImage(f.mask_nonocc, grey), gt, f.options.border_px);
  }
  if (!f.mask_disc.empty()) {
    masks.disc = eval::MaskFromImage(io::ReadImage(f.mask_disc, grey), gt, f.options.border_px);
  }
  const eval::DisparityReport r = eval::EvaluateDisparity(gt, est, masks, f.options);
  std::printf("%-7s %9s", "mask", "pixels");
  for (double t : r.thresholds_px) {
    std::ostringstream s;
    s << "bad" << t << "%";
    std::printf(" %8s", s.str().c_str());
  }
  std::printf(" %7s %8s %8s\n", "cov%", "mean_px", "rms_px");
  json scores = json::array();
  for (const eval::MaskScore& s : r.scores) {
    std::printf("%-7s %9ld", s.mask.c_str(), s.pixels);
    for (double b : s.bad_percent) std::printf(" %8.2f", b);
    std::printf(" %7.2f %8.3f %8.3f\n", s.coverage_percent, s.mean_abs_error_px, s.rms_error_px);
    scores.push_back({{"mask", s.mask},
                      {"pixels", s.pixels},
                      {"bad_percent", s.bad_percent},
                      {"coverage_percent", s.coverage_percent},
                      {"mean_abs_error_px", Finite(s.mean_abs_error_px)},
                      {"rms_error_px", Finite(s.rms_error_px)}});
  }
  if (!f.json_out.empty()) {
    io::WriteJson(f.json_out, {{"schema", "stereoplanes.eval.disparity"},
                               {"version", 1},
                               {"gt", f.gt},
                               {"estimate", f.est},
                               {"border_px", f.options.border_px},
                               {"thresholds_px", r.thresholds_px},
                               {"scores", scores}});
  }
  return kExitOk;
}

struct PlaneFlags {
  std::string gt_planes, gt_labels, est_planes, est_labels, json_out;
  eval::PlaneEvalOptions options;
};

PlanarScene LoadScene(const std::string& planes, const std::string& labels) {
  PlanarScene s = io::SceneFromJson(io::ReadJson(planes), planes);
  s.plane_labels = io::ReadLabelImage(labels);
  return s;
}

int RunPlanes(const PlaneFlags& f) {
  f.options.Check();
  const PlanarScene gt = LoadScene(f.gt_planes, f.gt_labels);
  const PlanarScene est = LoadScene(f.est_planes, f.est_labels);
  const eval::PlaneEvalReport r = eval::EvaluatePlanes(gt, est, f.options);
  std::printf("%-5s %-18s %-8s %8s %5s %6s %9s %9s %9s %6s\n", "gt", "name", "class", "area_px",
              "est", "iou", "normal_deg", "depth_err%", "offset_mm", "found");
  json matches = json::array();
  for (const eval::PlaneMatch& m : r.matches) {
    std::printf("%-5d %-18s %-8s %8d %5d %6.3f %9.3f %9.3f %9.2f %6s%s\n", m.gt_id,
                m.gt_name.c_str(), ToString(m.gt_class), m.gt_area_px, m.est_id, m.iou,
                m.normal_error_deg, 100.0 * m.depth_error_relative, 1000.0 * m.offset_error_m,
                m.found ? "yes" : "no", m.summarised ? "" : "  (small)");
    matches.push_back({{"gt_id", m.gt_id},
                       {"gt_name", m.gt_name},
                       {"gt_class", ToString(m.gt_class)},
                       {"gt_area_px", m.gt_area_px},
                       {"summarised", m.summarised},
                       {"est_id", m.est_id},
                       {"iou", m.iou},
                       {"recovered_fraction", m.recovered_fraction},
                       {"normal_error_deg", Finite(m.normal_error_deg)},
                       {"offset_error_m", Finite(m.offset_error_m)},
                       {"depth_error_m", Finite(m.depth_error_m)},
                       {"depth_error_relative", Finite(m.depth_error_relative)},
                       {"found", m.found}});
  }
  std::printf(
      "found %d of %d planes above %.1f%% of the image; normal error mean %.3f max %.3f "
      "deg; depth error mean %.3f%% max %.3f%%; mean IoU %.3f\n",
      r.found, r.summarised, 100.0 * f.options.min_area_fraction, r.mean_normal_error_deg,
      r.max_normal_error_deg, 100.0 * r.mean_depth_error_relative,
      100.0 * r.max_depth_error_relative, r.mean_iou);
  if (!f.json_out.empty()) {
    io::WriteJson(f.json_out, {{"schema", "stereoplanes.eval.planes"},
                               {"version", 1},
                               {"min_area_fraction", f.options.min_area_fraction},
                               {"found_iou", f.options.found_iou},
                               {"summary",
                                {{"summarised", r.summarised},
                                 {"found", r.found},
                                 {"mean_normal_error_deg", r.mean_normal_error_deg},
                                 {"max_normal_error_deg", r.max_normal_error_deg},
                                 {"mean_depth_error_relative", r.mean_depth_error_relative},
                                 {"max_depth_error_relative", Finite(r.max_depth_error_relative)},
                                 {"mean_iou", r.mean_iou}}},
                               {"planes", matches}});
  }
  return kExitOk;
}

struct PlaneMetricFlags {
  std::string est_planes, est_labels, gt, mask_nonocc, json_out;
  double gt_scale = 1.0;
  CalibFlags calib;
  eval::PlaneMetricEvalOptions options;
};

int RunPlaneMetric(const PlaneMetricFlags& f) {
  f.options.Check();
  const PlanarScene est = LoadScene(f.est_planes, f.est_labels);
  const cv::Mat1f gt = io::ReadDisparity(f.gt, f.gt_scale);
  const io::CalibrationFile cf = f.calib.Load(gt.size());
  if (!cf.rectified) {
    ThrowBadInput(f.calib.file + ": the metric evaluation needs a rectified calibration");
  }
  cv::Mat1b mask;
  if (!f.mask_nonocc.empty()) {
    io::ImageReadOptions grey;
    grey.mode = io::ImageMode::kGrey;
    mask = io::ReadImage(f.mask_nonocc, grey);
    // Middlebury 2014's mask0nocc.png: 255 non-occluded, 128 occluded, 0 unknown.
    mask = mask == 255;
  }
  const eval::PlaneMetricReport r =
      eval::EvaluatePlanesMetric(est, gt, *cf.rectified, mask, f.options);
  std::printf("%-5s %8s %8s %7s %7s %10s %10s %9s %9s %8s\n", "est", "area_px", "gt_px", "planar",
              "inlier%", "normal_deg", "depth_err%", "rms_mm", "flat_mm", "in_1%");
  json planes = json::array();
  for (const eval::PlaneMetricMatch& m : r.matches) {
    std::printf("%-5d %8d %8d %7s %7.1f %10.3f %10.3f %9.2f %9.2f %8.1f%s\n", m.est_id, m.area_px,
                m.gt_pixels, m.planar ? "yes" : "no", 100.0 * m.inlier_fraction, m.normal_error_deg,
                100.0 * m.depth_error_relative, m.rms_to_estimate_mm, m.gt_rms_mm,
                100.0 * m.within_depth_fraction,
                m.summarised ? (m.within ? "  within" : "") : "  (not summarised)");
    planes.push_back(
        {{"est_id", m.est_id},
         {"area_px", m.area_px},
         {"gt_pixels", m.gt_pixels},
         {"planar", m.planar},
         {"summarised", m.summarised},
         {"inlier_fraction", m.inlier_fraction},
         {"gt_normal", {m.gt_plane.normal.x(), m.gt_plane.normal.y(), m.gt_plane.normal.z()}},
         {"gt_offset_m", m.gt_plane.offset_m},
         {"gt_rms_mm", m.gt_rms_mm},
         {"normal_error_deg", Finite(m.normal_error_deg)},
         {"depth_error_relative", Finite(m.depth_error_relative)},
         {"rms_to_estimate_mm", Finite(m.rms_to_estimate_mm)},
         {"within_depth_fraction", m.within_depth_fraction},
         {"within", m.within}});
  }
  std::printf(
      "%d of %d planes (planar in truth, above %.1f%% of the image) within %.2f deg / %.2f%%; "
      "normal error median %.3f mean %.3f max %.3f deg; depth error mean %.3f%% max %.3f%%; "
      "RMS to the truth %.2f mm; %.2f%% of the labelled pixels within %.2f%% in depth; "
      "%.2f%% of the valid pixels labelled\n",
      r.within, r.summarised, 100.0 * f.options.min_area_fraction, f.options.max_normal_error_deg,
      100.0 * f.options.depth_tolerance_relative, r.median_normal_error_deg,
      r.mean_normal_error_deg, r.max_normal_error_deg, 100.0 * r.mean_depth_error_relative,
      100.0 * r.max_depth_error_relative, r.mean_rms_to_estimate_mm, r.within_depth_percent,
      100.0 * f.options.depth_tolerance_relative, r.labelled_percent);
  if (!f.json_out.empty()) {
    io::WriteJson(f.json_out, {{"schema", "stereoplanes.eval.planes_metric"},
                               {"version", 1},
                               {"gt", f.gt},
                               {"border_px", f.options.border_px},
                               {"min_area_fraction", f.options.min_area_fraction},
                               {"inlier_tolerance_px", f.options.inlier_tolerance_px},
                               {"min_planar_fraction", f.options.min_planar_fraction},
                               {"depth_tolerance_relative", f.options.depth_tolerance_relative},
                               {"max_normal_error_deg", f.options.max_normal_error_deg},
                               {"summary",
                                {{"summarised", r.summarised},
                                 {"within", r.within},
                                 {"median_normal_error_deg", r.median_normal_error_deg},
                                 {"mean_normal_error_deg", r.mean_normal_error_deg},
                                 {"max_normal_error_deg", r.max_normal_error_deg},
                                 {"mean_depth_error_relative", Finite(r.mean_depth_error_relative)},
                                 {"max_depth_error_relative", Finite(r.max_depth_error_relative)},
                                 {"mean_rms_to_estimate_mm", Finite(r.mean_rms_to_estimate_mm)},
                                 {"within_depth_percent", r.within_depth_percent},
                                 {"labelled_percent", r.labelled_percent}}},
                               {"planes", planes}});
  }
  return kExitOk;
}

struct TrajectoryFlags {
  std::string gt, est, json_out;
  eval::TrajectoryEvalOptions options;
};

int RunTrajectory(const TrajectoryFlags& f) {
  f.options.Check();
  const io::Trajectory gt = io::ReadTrajectory(f.gt);
  const io::Trajectory est = io::ReadTrajectory(f.est);
  const eval::TrajectoryReport r = eval::EvaluateTrajectory(
      gt.timestamps_s, gt.world_from_cam, est.timestamps_s, est.world_from_cam, f.options);
  std::printf("poses %d  path %.3f m\n", r.matched, r.path_length_m);
  std::printf("ATE   rmse %.4f m  mean %.4f m  max %.4f m%s\n", r.ate_rmse_m, r.ate_mean_m,
              r.ate_max_m, f.options.align ? " (aligned)" : "");
  std::printf(
      "RPE   translation rmse %.4f m  mean %.4f m  rotation rmse %.4f deg  mean %.4f deg "
      "(delta %d)\n",
      r.rpe_translation_rmse_m, r.rpe_translation_mean_m, r.rpe_rotation_rmse_deg,
      r.rpe_rotation_mean_deg, f.options.rpe_delta);
  std::printf("drift %.3f%% of the path\n", r.final_drift_percent);
  if (!f.json_out.empty()) {
    io::WriteJson(f.json_out, {{"schema", "stereoplanes.eval.trajectory"},
                               {"version", 1},
                               {"matched", r.matched},
                               {"aligned", f.options.align},
                               {"rpe_delta", f.options.rpe_delta},
                               {"path_length_m", r.path_length_m},
                               {"ate_rmse_m", r.ate_rmse_m},
                               {"ate_mean_m", r.ate_mean_m},
                               {"ate_max_m", r.ate_max_m},
                               {"rpe_translation_rmse_m", r.rpe_translation_rmse_m},
                               {"rpe_translation_mean_m", r.rpe_translation_mean_m},
                               {"rpe_rotation_rmse_deg", r.rpe_rotation_rmse_deg},
                               {"rpe_rotation_mean_deg", r.rpe_rotation_mean_deg},
                               {"final_drift_percent", r.final_drift_percent}});
  }
  return kExitOk;
}

}  // namespace

void AddEvalCommand(CLI::App& app, std::function<int()>* run) {
  CLI::App* e = app.add_subcommand("eval", "score results against ground truth");
  e->require_subcommand(1);

  auto d = std::make_shared<DisparityFlags>();
  CLI::App* dc = e->add_subcommand("disparity", "Middlebury bad-pixel rates (mbeval.py protocol)");
  dc->add_option("--gt", d->gt, "ground-truth disparity (.pfm, or PGM/PNG with --gt-scale)")
      ->required();
  dc->add_option("--gt-scale", d->gt_scale,
                 "ground-truth integer scale (Middlebury 2001: 8, "
                 "2003: 4, 2006: 3, KITTI: 256)")
      ->capture_default_str();
  dc->add_option("--gt-right", d->gt_right, "right ground truth, for the nonocc/disc masks");
  dc->add_option("--est", d->est, "estimated disparity (.pfm, or integer with --est-scale)")
      ->required();
  dc->add_option("--est-scale", d->est_scale, "estimate integer scale")->capture_default_str();
  dc->add_option("--mask-nonocc", d->mask_nonocc, "nonocc mask image (255 = evaluated)");
  dc->add_option("--mask-disc", d->mask_disc, "disc mask image (255 = evaluated)");
  dc->add_option("--border", d->options.border_px, "border left out, pixels")
      ->capture_default_str();
  dc->add_option("--thresholds", d->options.thresholds_px, "bad-pixel thresholds, pixels")
      ->delimiter(',');
  dc->add_option("--json", d->json_out, "write the report as JSON");
  dc->callback(
      [d, run] { *run = [d] { return RunGuarded("eval disparity", [&] { RunDisparity(*d); }); }; });

  auto p = std::make_shared<PlaneFlags>();
  CLI::App* pc = e->add_subcommand("planes", "planes against ground-truth planes");
  pc->add_option("--gt-planes", p->gt_planes, "ground-truth planes.json")->required();
  pc->add_option("--gt-labels", p->gt_labels, "ground-truth plane label PNG")->required();
  pc->add_option("--est-planes", p->est_planes, "estimated planes.json")->required();
  pc->add_option("--est-labels", p->est_labels, "estimated plane label PNG")->required();
  pc->add_option("--min-area", p->options.min_area_fraction,
                 "smallest GT plane in the summary, fraction of the image")
      ->capture_default_str();
  pc->add_option("--found-iou", p->options.found_iou, "IoU for a plane to count as found")
      ->capture_default_str();
  pc->add_option("--json", p->json_out, "write the report as JSON");
  pc->callback(
      [p, run] { *run = [p] { return RunGuarded("eval planes", [&] { RunPlanes(*p); }); }; });

  auto pm = std::make_shared<PlaneMetricFlags>();
  CLI::App* pmc = e->add_subcommand(
      "planes-metric",
      "planes against a ground-truth disparity map and its metric calibration (Middlebury 2014)");
  pmc->add_option("--est-planes", pm->est_planes, "estimated planes.json")->required();
  pmc->add_option("--est-labels", pm->est_labels, "estimated plane label PNG (plane_id.png)")
      ->required();
  pmc->add_option("--gt", pm->gt, "ground-truth disparity (.pfm, or PGM/PNG with --gt-scale)")
      ->required();
  pmc->add_option("--gt-scale", pm->gt_scale, "ground-truth integer scale")->capture_default_str();
  pm->calib.Add(*pmc);
  pmc->add_option("--mask-nonocc", pm->mask_nonocc,
                  "mask image, 255 = evaluated (Middlebury 2014 mask0nocc.png)");
  pmc->add_option("--border", pm->options.border_px, "border left out, pixels")
      ->capture_default_str();
  pmc->add_option("--min-area", pm->options.min_area_fraction,
                  "smallest plane in the summary, fraction of the image")
      ->capture_default_str();
  pmc->add_option("--inlier-tolerance", pm->options.inlier_tolerance_px,
                  "true disparity within this of the truth's plane fit, pixels")
      ->capture_default_str();
  pmc->add_option("--min-planar", pm->options.min_planar_fraction,
                  "share of inliers for a plane's pixels to be planar in truth")
      ->capture_default_str();
  pmc->add_option("--depth-tolerance", pm->options.depth_tolerance_relative,
                  "relative depth error for a pixel or plane to count as right")
      ->capture_default_str();
  pmc->add_option("--max-normal-error", pm->options.max_normal_error_deg,
                  "normal error for a plane to count as within, degrees")
      ->capture_default_str();
  pmc->add_option("--json", pm->json_out, "write the report as JSON");
  pmc->callback([pm, run] {
    *run = [pm] { return RunGuarded("eval planes-metric", [&] { RunPlaneMetric(*pm); }); };
  });

  auto t = std::make_shared<TrajectoryFlags>();
  CLI::App* tc = e->add_subcommand("trajectory", "absolute and relative pose errors");
  tc->add_option("--gt", t->gt, "ground-truth trajectory (TUM or KITTI)")->required();
  tc->add_option("--est", t->est, "estimated trajectory (TUM or KITTI)")->required();
  tc->add_flag("--align", t->options.align, "rigidly align the estimate first");
  tc->add_option("--delta", t->options.rpe_delta, "RPE frame step")->capture_default_str();
  tc->add_option("--max-dt", t->options.max_time_diff_s, "timestamp association tolerance, s")
      ->capture_default_str();
  tc->add_option("--json", t->json_out, "write the report as JSON");
  tc->callback([t, run] {
    *run = [t] { return RunGuarded("eval trajectory", [&] { RunTrajectory(*t); }); };
  });
}

}  // namespace stereoplanes::cli
