// Accuracy and speed of `stereoplanes planes` (issue 3's "must reach" figures).
//   build/bench/bench_planes [--runs N] [--data ../shared/data] [--refine ITERATIONS] [--speed-only
//   1] [--per-plane 1|2] [--seeds N] [--line-prior 0|1] [--ground 0|1] [--estimate-ground 0|1]
//   [--segment-angle DEG] [--arm-table 0|1] [--merge-disparity PX] [--split 0|1]
//   [--split-min-points N] [--split-min-part PX] [--split-decided-share S] [--split-rest-to-second
//   0|1] [--hull-isolation PX] [--level-split 0|1] [--level-unreliable 0|1] [--mask-dilation PX]
//   [--contact-peak PX] [--contact-weight W]
//   [--contact-step PX] [--contacts 0|1] [--real-only 1] [--detail 0|1]
//   [--detail-min-texture T] [--plane-choice 0|1] [--fill-holes 0|1]
//   [--supersample N] [--ransac-seed N] [--ransac-confidence P] [--boundary-refine PASSES]
//   [--boundary-refine-difference GREY] [--gravity-snap DEG] [--snap-chi2-per-point C]
//   [--support-share S] [--ground-check-explained 0|1] [--ground-check-agreeing 0|1]
//   [--ground-check-texture T] [--ground-check-texture-off-colour T]
//   [--ground-check-colour CHROMA] [--ownership-margin PX]
//   [--ownership-leave-one-out 0|1] [--ownership-behind PX] [--silhouette 0|1]
//   [--ground-tilt DEG] [--ground-check 0|1] [--contact-front PX] [--only SCENE]
//   [--min-hole-perimeter PX] [--ownership-credit C] [--fragment-chroma C] [--region-cost C]
//   [--own-region-cost C] [--own-cost-rise R] [--own-shift PX] [--own-depth-ratio R]
//   [--max-strip PX]
//   (--per-plane 2: every layout too; --ground 0: no scene is given its ground plane;
//   --estimate-ground 0: nor is it estimated; --arm-table 1: the arm scene, which has no
//   ground, is given its table top as one; --only arm/mixed: the multi-layout summary of that
//   scene case alone, without the single-layout table and the speed runs; --real-only 1: the
//   Middlebury tables alone, e.g. with `--data build/realdata` after scripts/real-data.sh)
// 1. Synthetic scenes (640x480, fx 500, 12 cm baseline): per scene the ground-truth planes larger
//    than 1% of the image, how many were found (IoU >= 0.5), how many within 1 degree and 1% of
//    their depth, the worst errors, and bad-1px (nonocc) of the dense disparity.
//    Then the same over N scene layouts (seeds 1..N, default 4): the totals, less tuned to one
//    image than the table.
// 2. Speed: median over runs of the whole pipeline and of OpenCV StereoSGBM (peer_sgbm.py
//    settings) on the same pair, single thread, as a ratio; per-stage medians.
// 3. Middlebury scenes of ../shared/data with the mbeval.py protocol, when present; on the
//    Middlebury 2014 scenes (metric calibration) also the planes' metric accuracy against the
//    true 3D points of their pixels (eval::EvaluatePlanesMetric, `stereoplanes eval
//    planes-metric`). On the synthetic room the same metric protocol is printed beside the
//    ground-truth planes' figures, as a check of it.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "bench_util.h"
#include "stereoplanes/eval/disparity_eval.h"
#include "stereoplanes/eval/peer.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/eval/plane_metric_eval.h"
#include "stereoplanes/fit/fit.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/planes/planes.h"
#include "stereoplanes/segment/segment.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using bench::FirstExisting;
using bench::Median;
using bench::Ms;

struct SceneCase {
  const char* name;
  synth::SceneFamily family;
  synth::TextureMode texture;
  bool ground;  // give the ground plane (robot-height cameras on the floor; the arm: its table)
};

bool g_line_prior = true;       // --line-prior
bool g_ground = true;           // --ground: give the ground to the scenes that have one
bool g_estimate_ground = true;  // --estimate-ground
double g_segment_angle = -1;    // --segment-angle (< 0: the default)
double g_merge_disparity = -1;  // --merge-disparity: MergeOptions::max_disparity_difference_px
bool g_arm_table = false;       // --arm-table: give the arm scene its table top as the ground
int g_split = -1;               // --split: PlanesOptions::split.enabled (< 0: the default)
double g_split_share = -1;      // --split-decided-share: split.min_decided_share
int g_split_points = -1;        // --split-min-points: split.min_points
int g_split_part = -1;          // --split-min-part: split.min_part_px
int g_detail = -1;              // --detail: detail.enabled (0 = the planes' own disparity)
double g_detail_texture = -1;   // --detail-min-texture: detail.min_texture
int g_plane_choice = -1;        // --plane-choice: plane_choice.enabled
int g_fill_holes = -1;          // --fill-holes: fill_holes
int g_split_rest = -1;          // --split-rest-to-second: split.rest_to_second
double g_hull_isolation = -1;   // --hull-isolation: split.hull_isolation_px
int g_level_split = -1;         // --level-split: split.level_split
int g_level_unreliable = -1;    // --level-unreliable: split.level_from_unreliable
int g_silhouette = -1;          // --silhouette: silhouette.enabled
double g_contact_front_penalty = -1;  // --contact-front-penalty: fit.contact_front_penalty
int g_check_explained = -1;           // --ground-check-explained: ground_check.fit_with_explained
int g_check_agreeing = -1;            // --ground-check-agreeing: ground_check.fit_with_agreeing
double g_check_colour = -1;           // --ground-check-colour: ground_check.explainer_max_chroma
double g_check_texture_off = -1;  // --ground-check-texture-off-colour: ...max_texture_off_colour
double g_own_behind = -1;         // --ownership-behind: ownership.behind_margin_px
double g_check_texture = -1;      // --ground-check-texture: ground_check.max_texture
double g_contact_weight = -1;     // --contact-weight: PlanesOptions::ground_contact_weight
int g_contact_step = -1;          // --contact-step: PlanesOptions::ground_contact_step_px
double g_contact_peak = -1;       // --contact-peak: PlanesOptions::ground_contact_peak_agreement_px
int g_mask_dilation = -1;         // --mask-dilation: MatchOptions::mask_dilation_px
int g_supersample = -1;           // --supersample: SynthOptions::supersample
long g_ransac_seed = -1;          // --ransac-seed: FitOptions::seed
double g_ransac_confidence = -1;  // --ransac-confidence: FitOptions::adaptive_confidence
int g_refine_passes = -1;         // --boundary-refine: SegmentOptions::boundary_refine_passes
double g_gravity_snap = -1;       // --gravity-snap: LinePriorOptions::gravity_snap_deg
double g_snap_per_point = -1;     // --snap-chi2-per-point: ...gravity_snap_chi2_per_point
double g_support_share = -1;      // --support-share: LinePriorOptions::support_min_share
double g_refine_diff = -1;        // --boundary-refine-difference: ...boundary_refine_min_difference
double g_contact_front = -1;      // --contact-front: ground_contact_max_front_px (< 0: default)
int g_ground_check = -1;          // --ground-check: ground_check.enabled (< 0: the default)
double g_ground_tilt = -1;        // --ground-tilt: ground_estimate.max_tilt_deg (< 0: the default)
int g_min_hole = -1;              // --min-hole-perimeter: BoundaryOptions::min_hole_perimeter_px
double g_own_credit = -1;         // --ownership-credit: OwnershipOptions::occluded_credit
double g_own_margin = -1;         // --ownership-margin: OwnershipOptions::front_margin_px
int g_own_leave_one_out = -1;     // --ownership-leave-one-out: OwnershipOptions::leave_one_out
double g_fragment = -1;           // --fragment-chroma: MergeOptions::fragment_max_chroma
double g_region_cost = -1;        // --region-cost: MergeOptions::max_region_cost
double g_own_cost = -1;           // --own-region-cost: MergeOptions::max_own_region_cost
double g_own_rise = -1;           // --own-cost-rise: MergeOptions::own_plane_min_cost_rise
double g_own_shift = -1;          // --own-shift: MergeOptions::own_plane_shift_px
double g_own_ratio = -1;          // --own-depth-ratio: MergeOptions::own_plane_exempt_depth_ratio
double g_max_strip = -1;          // --max-strip: SegmentOptions::max_strip_thickness_px
std::string g_only;               // --only NAME: the multi-layout summary of that scene case only

// The options the flags change, on the synthetic scenes and the Middlebury pairs alike.
void ApplyFlags(planes::PlanesOptions& o) {
  o.line_prior.enabled = g_line_prior;
  o.ground_estimate.enabled = g_estimate_ground;
  if (g_segment_angle >= 0) o.boundary.min_segment_angle_deg = g_segment_angle;
  if (g_merge_disparity > 0) o.merge.max_disparity_difference_px = g_merge_disparity;
  if (g_split >= 0) o.split.enabled = g_split != 0;
  if (g_ransac_seed >= 0) o.fit.seed = static_cast<std::uint64_t>(g_ransac_seed);
  if (g_ransac_confidence >= 0) o.fit.adaptive_confidence = g_ransac_confidence;
  if (g_split_share >= 0) o.split.min_decided_share = g_split_share;
  if (g_split_points >= 0) o.split.min_points = g_split_points;
  if (g_split_part >= 0) o.split.min_part_px = g_split_part;
  if (g_detail >= 0) o.detail.enabled = g_detail != 0;
  if (g_detail_texture >= 0) o.detail.min_texture = g_detail_texture;
  if (g_plane_choice >= 0) o.plane_choice.enabled = g_plane_choice != 0;
  if (g_fill_holes >= 0) o.fill_holes = g_fill_holes != 0;
  if (g_split_rest >= 0) o.split.rest_to_second = g_split_rest != 0;
  if (g_hull_isolation >= 0) o.split.hull_isolation_px = g_hull_isolation;
  if (g_level_split >= 0) o.split.level_split = g_level_split != 0;
  if (g_level_unreliable >= 0) o.split.level_from_unreliable = g_level_unreliable != 0;
  if (g_silhouette >= 0) o.silhouette.enabled = g_silhouette != 0;
  if (g_contact_front_penalty >= 0) o.fit.contact_front_penalty = g_contact_front_penalty;
  if (g_check_explained >= 0) o.ground_check.fit_with_explained = g_check_explained != 0;
  if (g_check_agreeing >= 0) o.ground_check.fit_with_agreeing = g_check_agreeing != 0;
  if (g_check_texture >= 0) o.ground_check.max_texture = g_check_texture;
  if (g_own_behind >= 0) o.ownership.behind_margin_px = g_own_behind;
  if (g_check_texture_off >= 0) o.ground_check.max_texture_off_colour = g_check_texture_off;
  if (g_check_colour >= 0) o.ground_check.explainer_max_chroma = g_check_colour;
  if (g_mask_dilation >= 0) o.match.mask_dilation_px = g_mask_dilation;
  if (g_contact_peak >= 0) o.ground_contact_peak_agreement_px = g_contact_peak;
  if (g_contact_weight >= 0) o.ground_contact_weight = g_contact_weight;
  if (g_contact_step >= 1) o.ground_contact_step_px = g_contact_step;
  if (g_refine_passes >= 0) o.segment.boundary_refine_passes = g_refine_passes;
  if (g_gravity_snap >= 0) o.line_prior.gravity_snap_deg = g_gravity_snap;
  if (g_snap_per_point >= 0) o.line_prior.gravity_snap_chi2_per_point = g_snap_per_point;
  if (g_support_share >= 0) o.line_prior.support_min_share = g_support_share;
  if (g_min_hole >= 0) o.boundary.min_hole_perimeter_px = g_min_hole;
  if (g_own_credit >= 0) o.ownership.occluded_credit = g_own_credit;
  if (g_own_margin >= 0) o.ownership.front_margin_px = g_own_margin;
  if (g_own_leave_one_out >= 0) o.ownership.leave_one_out = g_own_leave_one_out != 0;
  if (g_fragment >= 0) o.merge.fragment_max_chroma = g_fragment;
  if (g_region_cost > 0) o.merge.max_region_cost = g_region_cost;
  if (g_own_cost > 0) o.merge.max_own_region_cost = g_own_cost;
  if (g_own_rise > 0) o.merge.own_plane_min_cost_rise = g_own_rise;
  if (g_own_shift > 0) o.merge.own_plane_shift_px = g_own_shift;
  if (g_own_ratio > 0) o.merge.own_plane_exempt_depth_ratio = g_own_ratio;
  if (g_max_strip >= 0) o.segment.max_strip_thickness_px = g_max_strip;
  if (g_refine_diff >= 0) o.segment.boundary_refine_min_difference = g_refine_diff;
  if (g_contact_front >= 0) o.ground_contact_max_front_px = g_contact_front;
  if (g_ground_check >= 0) o.ground_check.enabled = g_ground_check != 0;
  if (g_ground_tilt > 0) o.ground_estimate.max_tilt_deg = g_ground_tilt;
}

struct Setup {
  planes::PlanesInput input;
  planes::PlanesOptions options;
};

// The pipeline's options and input for a rendered scene: the search range from the ground
// truth's largest disparity (+10 %), the floor (the wall scene: its wall) as the ground.
Setup MakeSetup(const synth::RenderedFrame& f, const SceneCase& c, int refine) {
  Setup s{{f.left, f.right, f.scene.calibration, std::nullopt}, {}};
  s.options.refine.iterations = refine;
  ApplyFlags(s.options);
  double max_d = 0;
  for (float d : f.disparity_left) {
    if (IsValidDisparity(d)) max_d = std::max(max_d, static_cast<double>(d));
  }
  s.options.match.max_disparity_px = std::min(255, static_cast<int>(max_d * 1.1) + 2);
  if (c.family == synth::SceneFamily::kArm && (g_arm_table || (c.ground && g_ground))) {
    for (const auto& p : f.scene.planes) {
      if (p.name == "table.top") s.input.ground_in_cam = p.plane_in_cam;
    }
  }
  if (c.ground && g_ground) {
    for (const auto& p : f.scene.planes) {
      if (p.name == "floor" || (c.family == synth::SceneFamily::kWall && p.name == "wall_west")) {
        s.input.ground_in_cam = p.plane_in_cam;
      }
    }
  }
  return s;
}

struct SceneScore {
  bool failed = false;
  int gt = 0, found = 0, within = 0;  // GT planes > 1 % of the image within 4 m
  double worst_deg = 0, worst_depth = 0, bad1 = 0, coverage = 0;
};

SceneScore ScoreScene(const synth::RenderedFrame& f, const SceneCase& c, int refine,
                      bool per_plane) {
  SceneScore sc;
  const Setup su = MakeSetup(f, c, refine);
  planes::PlanesResult r;
  try {
    r = planes::EstimatePlanes(su.input, su.options);
  } catch (const std::exception& e) {
    std::printf("%-14s failed: %s\n", c.name, e.what());
    sc.failed = true;
    return sc;
  }
  const eval::PlaneEvalReport pe = eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
  for (const auto& m : pe.matches) {
    const ScenePlane* gp = f.scene.FindPlane(m.gt_id);
    if (!m.summarised || !gp || gp->centroid_in_cam.z() > 4.0) continue;
    ++sc.gt;
    if (per_plane) {
      // The estimate's stated normal uncertainty (fit::NormalSigmaDeg) beside its error.
      const ScenePlane* ep = r.scene.FindPlane(m.est_id);
      std::printf(
          "    %-20s %7d px  est %3d  iou %.2f  normal %6.2f deg  depth %6.2f %%  sigma %6.2f deg "
          "%s\n",
          m.gt_name.c_str(), m.gt_area_px, m.est_id, m.iou, m.normal_error_deg,
          100 * m.depth_error_relative, ep ? ep->fit_normal_sigma_deg : -1.0,
          ep ? ToString(ep->orientation) : "-");
    }
    if (!m.found) continue;
    ++sc.found;
    sc.worst_deg = std::max(sc.worst_deg, m.normal_error_deg);
    sc.worst_depth = std::max(sc.worst_depth, m.depth_error_relative);
    sc.within += m.normal_error_deg < 1.0 && m.depth_error_relative < 0.01;
  }
  const eval::DisparityEvalOptions eo;
  const auto masks = eval::DeriveDisparityMasks(f.disparity_left, f.disparity_right, eo);
  const auto de = eval::EvaluateDisparity(f.disparity_left, r.disparity_px, masks, eo);
  sc.bad1 = de.Find("nonocc")->bad_percent[1];
  sc.coverage = de.Find("nonocc")->coverage_percent;
  return sc;
}

// The pipeline's per-stage medians, one line.
void PrintStages(std::map<std::string, std::vector<double>>& stage_ms) {
  std::printf("  stages:");
  for (const char* s : {"segment", "boundary", "ground", "match", "ground check", "fit", "split",
                        "rematch", "estimate", "refit", "merge", "prior", "refine", "join", "scene",
                        "choice", "detail", "describe"}) {
    std::printf(" %s %.1f", s, Median(stage_ms[s]));
  }
  std::printf(" (ms)\n");
}

// Middlebury 2014 scenes (any folder under `root` holding im0.png, im1.png, calib.txt and
// disp0.pfm or disp0GT.pfm): bad1 nonocc as above (mask0nocc.png when present, else from the two
// ground truths), and the planes' metric accuracy against the true 3D points of their pixels.
void Middlebury2014(const std::string& root, int runs) {
  std::printf("\nMiddlebury 2014 (%s): bad1%% nonocc, and the planes' metric accuracy\n",
              root.c_str());
  const std::vector<std::filesystem::path> dirs = bench::Middlebury2014Scenes(root);
  if (dirs.empty()) {
    std::printf("  (no Middlebury 2014 scenes: skipped)\n");
    return;
  }
  std::printf("  %-24s %9s %9s  %s\n", "scene", "ours", "SGBM",
              "planes within 1 deg / 1 % of the truth's fit, median normal error, pixels within "
              "1 % depth, RMS to the truth; time ours / SGBM (medians, one thread)");
  for (const auto& dir : dirs) {
    const std::string name = dir.filename().string();
    try {
      const cv::Mat l = io::ReadImage((dir / "im0.png").string());
      const cv::Mat r = io::ReadImage((dir / "im1.png").string());
      const io::CalibrationFile cf = io::ReadCalibrationFile((dir / "calib.txt").string());
      if (!cf.rectified) throw std::runtime_error("calib.txt is not a rectified calibration");
      StereoCalibration calib = *cf.rectified;
      calib.width = l.cols;
      calib.height = l.rows;
      const cv::Mat1f gl = io::ReadDisparity(FirstExisting(dir, {"disp0.pfm", "disp0GT.pfm"}));
      const std::string gr_path = FirstExisting(dir, {"disp1.pfm", "disp1GT.pfm"});
      const cv::Mat1f gr = gr_path.empty() ? cv::Mat1f() : io::ReadDisparity(gr_path);
      const eval::DisparityEvalOptions eo;
      eval::DisparityMasks masks = eval::DeriveDisparityMasks(gl, gr, eo);
      cv::Mat1b nonocc_img;
      const std::string mask_path = FirstExisting(dir, {"mask0nocc.png"});
      if (!mask_path.empty()) {
        io::ImageReadOptions grey;
        grey.mode = io::ImageMode::kGrey;
        nonocc_img = io::ReadImage(mask_path, grey);
        nonocc_img = nonocc_img == 255;
        masks.nonocc = eval::MaskFromImage(nonocc_img, gl, eo.border_px);
      }
      const int ndisp = calib.ndisp > 0 ? calib.ndisp : 256;
      planes::PlanesOptions po;
      ApplyFlags(po);
      po.match.max_disparity_px = ndisp - 1;
      planes::PlanesResult pr;
      cv::Mat1f sgbm;
      std::vector<double> ours_ms, sgbm_ms;
      std::map<std::string, std::vector<double>> stage_ms;
      for (int k = 0; k < runs; ++k) {
        auto t = std::chrono::steady_clock::now();
        pr = planes::EstimatePlanes({l, r, calib, std::nullopt}, po);
        ours_ms.push_back(Ms(t));
        for (const auto& st : pr.timings) stage_ms[st.stage].push_back(st.ms);
        t = std::chrono::steady_clock::now();
        sgbm = eval::PeerSgbmDisparity(l, r, ndisp);  // (rounded up to 16 there)
        sgbm_ms.push_back(Ms(t));
      }
      // Named reports: Find points into them.
      const eval::DisparityReport ours_r = eval::EvaluateDisparity(gl, pr.disparity_px, masks, eo);
      const eval::DisparityReport peer_r = eval::EvaluateDisparity(gl, sgbm, masks, eo);
      // Without a right ground truth or mask0nocc.png there is no occlusion mask: every pixel
      // with ground truth counts, as mbeval.py does without --gt-right (marked "all").
      const char* mask_name = masks.nonocc.empty() ? "all" : "nonocc";
      const eval::MaskScore* ours = ours_r.Find(mask_name);
      const eval::MaskScore* peer = peer_r.Find(mask_name);
      const eval::PlaneMetricReport pm =
          eval::EvaluatePlanesMetric(pr.scene, gl, calib, nonocc_img, {});
      std::printf("  %-24s %9.2f %9.2f  %d of %d, %.2f deg, %.1f %%, %.1f mm; %.2f\n",
                  (name + (masks.nonocc.empty() ? " (all)" : "")).c_str(),
                  ours ? ours->bad_percent[1] : -1.0, peer ? peer->bad_percent[1] : -1.0, pm.within,
                  pm.summarised, pm.median_normal_error_deg, pm.within_depth_percent,
                  pm.mean_rms_to_estimate_mm, Median(ours_ms) / Median(sgbm_ms));
      std::printf("  %-24s planes %.1f ms, StereoSGBM %.1f ms;", "", Median(ours_ms),
                  Median(sgbm_ms));
      PrintStages(stage_ms);
    } catch (const std::exception& e) {
      std::printf("  %-24s failed: %s\n", name.c_str(), e.what());
    }
  }
}

// The layouts seeds 1..`seeds` of a scene case: ground-truth planes, those within, mean bad1.
struct Summary {
  int gt = 0, within = 0;
  double mean_bad1 = 0;
};
Summary Summarise(const SceneCase& c, int seeds, int refine, int per_plane) {
  Summary m;
  for (int seed = 1; seed <= seeds; ++seed) {
    synth::SynthOptions so;
    so.family = c.family;
    so.texture = c.texture;
    so.seed = static_cast<std::uint64_t>(seed);
    if (g_supersample > 0) so.supersample = g_supersample;
    const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(so), 0);
    if (per_plane >= 2) std::printf("  %s seed %d\n", c.name, seed);
    const SceneScore sc = ScoreScene(f, c, refine, per_plane >= 2);
    if (per_plane >= 2) std::printf("    bad1 %.2f %%\n", sc.bad1);
    m.gt += sc.gt;
    m.within += sc.within;
    m.mean_bad1 += sc.bad1;
  }
  m.mean_bad1 /= seeds;
  return m;
}

// How far the ground contacts of the rooms' box, cabinet and table faces sit from the true
// bottom edge (the row where the face's plane meets the floor's, both in disparity space), with
// the colour edge alone and with the colour steps' peak (PlanesOptions::
// ground_contact_peak_agreement_px): the image's segmentation, the true floor as the ground
// regions (the label most of a region's pixels have).
void ContactRows(int seeds) {
  std::printf("Ground contacts of the rooms' faces (seeds 1..%d): row off the true edge, px\n",
              seeds);
  std::printf("%-12s %-12s %6s %8s %8s %8s\n", "scene", "edge", "n", "mean", "median", "p90");
  const planes::PlanesOptions po;
  for (const synth::TextureMode t :
       {synth::TextureMode::kMixed, synth::TextureMode::kNone, synth::TextureMode::kStrong}) {
    std::vector<double> err[2];
    for (int seed = 1; seed <= seeds; ++seed) {
      synth::SynthOptions so;
      so.texture = t;
      so.seed = static_cast<std::uint64_t>(seed);
      const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(so), 0);
      const Segmentation seg = segment::SegmentImage(f.left, po.segment);
      const int n = static_cast<int>(seg.regions.size());
      const ScenePlane* floor = nullptr;
      std::map<int, const ScenePlane*> by_id;
      for (const ScenePlane& p : f.scene.planes) {
        by_id[p.id] = &p;
        if (p.name == "floor") floor = &p;
      }
      if (!floor) continue;
      std::vector<std::map<int, int>> votes(n);
      for (int y = 0; y < f.left.rows; ++y) {
        for (int x = 0; x < f.left.cols; ++x) ++votes[seg.labels(y, x)][f.scene.plane_labels(y, x)];
      }
      std::vector<int> major(n, -1);
      std::vector<bool> ground(n);
      std::vector<cv::Rect> boxes(n);
      for (int r = 0; r < n; ++r) {
        int most = 0;
        for (const auto& [id, count] : votes[r]) {
          if (count > most) most = count, major[r] = id;
        }
        ground[r] = major[r] == floor->id;
        boxes[r] = seg.regions[r].bbox;
      }
      for (int k = 0; k < 2; ++k) {
        const auto contacts = fit::GroundContactPoints(
            seg.labels, boxes, ground, floor->disparity, po.ground_contact_weight,
            po.ground_contact_step_px, f.left, po.ground_contact_edge_contrast,
            po.ground_contact_max_edge_shift_px, nullptr,
            k == 0 ? 0.0 : po.ground_contact_peak_agreement_px);
        for (int r = 0; r < n; ++r) {
          const auto it = by_id.find(major[r]);
          if (it == by_id.end()) continue;
          const std::string& name = it->second->name;
          if (name.find(".front") == std::string::npos && name.find(".left") == std::string::npos &&
              name.find(".right") == std::string::npos) {
            continue;
          }
          const DisparityPlane &a = it->second->disparity, &g = floor->disparity;
          for (const fit::DisparityPoint& c : contacts[r]) {
            const double truth = ((g.a - a.a) * c.x_px + (g.c - a.c)) / (a.b - g.b);
            // Contacts more than 3 px off are not on this face's edge (a sliver of another).
            if (std::abs(c.y_px - truth) <= 3) err[k].push_back(c.y_px - truth);
          }
        }
      }
    }
    for (int k = 0; k < 2; ++k) {
      std::vector<double> a;
      double mean = 0;
      for (const double e : err[k]) {
        a.push_back(std::abs(e));
        mean += e;
      }
      if (a.empty()) continue;
      std::sort(a.begin(), a.end());
      std::printf("room/%-7s %-12s %6zu %+8.3f %8.3f %8.3f\n", synth::ToString(t),
                  k == 0 ? "colour edge" : "+ peak", a.size(), mean / a.size(), a[a.size() / 2],
                  a[a.size() * 9 / 10]);
    }
  }
}

// The speed section: the pipeline and StereoSGBM on the same pair, medians, per-stage medians.
void PrintSpeed(int runs, const std::vector<double>& ours_ms, const std::vector<double>& sgbm_ms,
                std::map<std::string, std::vector<double>>& stage_ms) {
  std::printf("\nSpeed on room/mixed 640x480, single thread, median of %d runs:\n", runs);
  std::printf("  planes %.1f ms, StereoSGBM %.1f ms, ratio planes/SGBM = %.2f\n", Median(ours_ms),
              Median(sgbm_ms), Median(ours_ms) / Median(sgbm_ms));
  PrintStages(stage_ms);
}

// The real scenes under `data`: Middlebury 2001-2006, then 2014.
void RealScenes(const std::string& data, int runs) {
  // Middlebury, mbeval.py protocol (bad > 1 px, nonocc, invalid = bad, 10 px border).
  struct Mb {
    const char *name, *l, *r, *gl, *gr;
    double scale;
    int ndisp;
  };
  const Mb mb[] = {
      {"Venus", "middlebury2001/venus/im2.ppm", "middlebury2001/venus/im6.ppm",
       "middlebury2001/venus/disp2.pgm", "middlebury2001/venus/disp6.pgm", 8, 32},
      {"Sawtooth", "middlebury2001/sawtooth/im2.ppm", "middlebury2001/sawtooth/im6.ppm",
       "middlebury2001/sawtooth/disp2.pgm", "middlebury2001/sawtooth/disp6.pgm", 8, 32},
      // No right ground truth: every pixel with ground truth counts, as in peer_sgbm.py.
      {"Tsukuba", "middlebury2001/tsukuba/scene1.row3.col3.ppm",
       "middlebury2001/tsukuba/scene1.row3.col4.ppm",
       "middlebury2001/tsukuba/truedisp.row3.col3.pgm", nullptr, 16, 16},
      {"Teddy", "middlebury2003/teddy/im2.png", "middlebury2003/teddy/im6.png",
       "middlebury2003/teddy/disp2.png", "middlebury2003/teddy/disp6.png", 4, 64},
      {"Lampshade1", "middlebury2006/Lampshade1/view1.png", "middlebury2006/Lampshade1/view5.png",
       "middlebury2006/Lampshade1/disp1.png", "middlebury2006/Lampshade1/disp5.png", 3, 80},
      {"Plastic", "middlebury2006/Plastic/view1.png", "middlebury2006/Plastic/view5.png",
       "middlebury2006/Plastic/disp1.png", "middlebury2006/Plastic/disp5.png", 3, 80},
      {"Midd1", "middlebury2006/Midd1/view1.png", "middlebury2006/Midd1/view5.png",
       "middlebury2006/Midd1/disp1.png", "middlebury2006/Midd1/disp5.png", 3, 80},
  };
  std::printf("\nMiddlebury (%s), bad1%% nonocc, invalid = bad:\n", data.c_str());
  // One pair: ours and StereoSGBM's bad1 over the nonocc mask (every pixel with ground truth
  // without a right one, marked "(all)").
  auto score = [runs](const char* name, const cv::Mat& l, const cv::Mat& r, const cv::Mat1f& gl,
                      const cv::Mat1f& gr, int ndisp) {
    // Middlebury 2001-2006 give no metric calibration here: a nominal one, and no ground
    // estimated. The planes' disparity form does not depend on the calibration, but the ground
    // estimate and everything that reads gravity do: with a nominal one (no disparity offset)
    // a scene's geometry is distorted (Aloe's backdrop, 23 degrees from facing the camera,
    // looks 28 degrees from level and was taken for the ground: bad1 25.7 against 20.2 %).
    StereoCalibration calib;
    calib.fx = calib.fy = 1000;
    calib.cx = 0.5 * (l.cols - 1);
    calib.cy = 0.5 * (l.rows - 1);
    calib.baseline_m = 0.1;
    planes::PlanesOptions po;
    ApplyFlags(po);
    po.match.max_disparity_px = ndisp;
    po.ground_estimate.enabled = false;
    const eval::DisparityEvalOptions eo;
    const auto masks = eval::DeriveDisparityMasks(gl, gr, eo);
    const char* mask = masks.nonocc.empty() ? "all" : "nonocc";
    double ours = -1, ours_cov = -1;
    std::vector<double> ours_ms, peer_ms;
    cv::Mat1f peer_d;
    try {
      planes::PlanesResult pr;
      for (int k = 0; k < runs; ++k) {
        auto t = std::chrono::steady_clock::now();
        pr = planes::EstimatePlanes({l, r, calib, std::nullopt}, po);
        ours_ms.push_back(Ms(t));
        t = std::chrono::steady_clock::now();
        peer_d = eval::PeerSgbmDisparity(l, r, ndisp);
        peer_ms.push_back(Ms(t));
      }
      const eval::DisparityReport rep = eval::EvaluateDisparity(gl, pr.disparity_px, masks, eo);
      ours = rep.Find(mask)->bad_percent[1];
      ours_cov = rep.Find(mask)->coverage_percent;
    } catch (const std::exception& e) {
      std::printf("  %s failed: %s\n", name, e.what());
    }
    if (peer_d.empty()) peer_d = eval::PeerSgbmDisparity(l, r, ndisp);
    const eval::MaskScore peer = *eval::EvaluateDisparity(gl, peer_d, masks, eo).Find(mask);
    std::printf(
        "  %-17s stereoplanes %6.2f (%5.1f %% covered)   StereoSGBM %6.2f (%5.1f %%)   time "
        "ours / SGBM %.2f (medians of %d, one thread)\n",
        (std::string(name) + (masks.nonocc.empty() ? " (all)" : "")).c_str(), ours, ours_cov,
        peer.bad_percent[1], peer.coverage_percent,
        peer_ms.empty() ? 0.0 : Median(ours_ms) / Median(peer_ms), runs);
  };
  bool any = false;
  for (const Mb& m : mb) {
    const std::string base = data + "/";
    if (!std::filesystem::exists(base + m.l)) continue;
    any = true;
    score(m.name, io::ReadImage(base + m.l), io::ReadImage(base + m.r),
          io::ReadScaledDisparity(base + m.gl, m.scale),
          m.gr ? io::ReadScaledDisparity(base + m.gr, m.scale) : cv::Mat1f(), m.ndisp);
  }
  // Middlebury 2006's Aloe as OpenCV's samples ship it (scripts/real-data.sh): full size, JPEG,
  // the left ground truth only; brought to the third size of the scenes above, its occlusions
  // from the left ground truth (eval::DownsamplePair).
  const std::string aloe = data + "/opencv-samples/";
  if (std::filesystem::exists(aloe + "aloeGT.png")) {
    any = true;
    const eval::DownsampledPair p =
        eval::DownsamplePair(io::ReadImage(aloe + "aloeL.jpg"), io::ReadImage(aloe + "aloeR.jpg"),
                             io::ReadScaledDisparity(aloe + "aloeGT.png", 1), cv::Mat1f(), 3);
    score("Aloe*", p.left, p.right, p.gt_left, p.gt_right, 80);
    std::printf(
        "  (* opencv-doc's JPEG pair at a third of its size, occlusions from the left "
        "ground truth)\n");
  }
  if (!any) std::printf("  (no Middlebury scenes under %s: skipped)\n", data.c_str());
  Middlebury2014(data + "/middlebury2014", runs);
}
}  // namespace

int main(int argc, char** argv) {
  int runs = 5, refine = 0;
  bool speed_only = false;  // only the speed section (for profiling)
  bool contacts = false;    // only the ground contacts' rows (ContactRows)
  bool real_only = false;   // only the Middlebury sections
  int per_plane = 0;  // one line per ground-truth plane within 4 m: 1 the table's, 2 every layout
  int seeds = 4;      // layouts of the multi-seed summary
  bool line_prior = true;  // merge::LinePriorOptions::enabled
  std::string data = "../shared/data";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--runs")) runs = std::max(1, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--data")) data = argv[i + 1];
    if (!std::strcmp(argv[i], "--refine")) refine = std::max(0, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--speed-only")) speed_only = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--real-only")) real_only = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--per-plane")) per_plane = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--seeds")) seeds = std::max(0, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--line-prior")) line_prior = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--ground")) g_ground = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--estimate-ground")) g_estimate_ground = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--segment-angle")) g_segment_angle = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--merge-disparity")) g_merge_disparity = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--split")) g_split = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--supersample")) g_supersample = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ransac-seed")) g_ransac_seed = std::atol(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ransac-confidence")) {
      g_ransac_confidence = std::atof(argv[i + 1]);
    }
    if (!std::strcmp(argv[i], "--boundary-refine")) g_refine_passes = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--gravity-snap")) g_gravity_snap = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--snap-chi2-per-point")) g_snap_per_point = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--support-share")) g_support_share = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--min-hole-perimeter")) g_min_hole = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ownership-credit")) g_own_credit = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ownership-margin")) g_own_margin = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ownership-leave-one-out")) {
      g_own_leave_one_out = std::atoi(argv[i + 1]);
    }
    if (!std::strcmp(argv[i], "--fragment-chroma")) g_fragment = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--region-cost")) g_region_cost = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--own-region-cost")) g_own_cost = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--own-cost-rise")) g_own_rise = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--own-shift")) g_own_shift = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--own-depth-ratio")) g_own_ratio = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--max-strip")) g_max_strip = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--boundary-refine-difference"))
      g_refine_diff = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--split-decided-share")) g_split_share = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--split-min-points")) g_split_points = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--split-min-part")) g_split_part = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--detail")) g_detail = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--detail-min-texture")) g_detail_texture = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--plane-choice")) g_plane_choice = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--fill-holes")) g_fill_holes = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--split-rest-to-second")) g_split_rest = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--hull-isolation")) g_hull_isolation = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--level-split")) g_level_split = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--level-unreliable")) g_level_unreliable = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--silhouette")) g_silhouette = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--contact-front-penalty")) {
      g_contact_front_penalty = std::atof(argv[i + 1]);
    }
    if (!std::strcmp(argv[i], "--ground-check-explained")) {
      g_check_explained = std::atoi(argv[i + 1]);
    }
    if (!std::strcmp(argv[i], "--ground-check-agreeing")) g_check_agreeing = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ground-check-texture")) g_check_texture = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ground-check-colour")) g_check_colour = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ownership-behind")) g_own_behind = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ground-check-texture-off-colour")) {
      g_check_texture_off = std::atof(argv[i + 1]);
    }
    if (!std::strcmp(argv[i], "--mask-dilation")) g_mask_dilation = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--contact-peak")) g_contact_peak = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--contact-weight")) g_contact_weight = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--contact-step")) g_contact_step = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--arm-table")) g_arm_table = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--ground-tilt")) g_ground_tilt = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--contact-front")) g_contact_front = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ground-check")) g_ground_check = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--only")) g_only = argv[i + 1];
    if (!std::strcmp(argv[i], "--contacts")) contacts = std::atoi(argv[i + 1]) != 0;
  }
  bench::SetUpProcess();  // one thread, large buffers kept in the heap (as the CLI does)
  g_line_prior = line_prior;
  if (contacts) {
    ContactRows(std::max(seeds, 1));
    return 0;
  }
  const SceneCase cases[] = {
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, true},
      {"room/none", synth::SceneFamily::kRoom, synth::TextureMode::kNone, true},
      {"room/strong", synth::SceneFamily::kRoom, synth::TextureMode::kStrong, true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, true},
      {"wall/mixed", synth::SceneFamily::kWall, synth::TextureMode::kMixed, true},
      {"arm/mixed", synth::SceneFamily::kArm, synth::TextureMode::kMixed, false},
  };
  if (!real_only) {
    std::printf("Synthetic scenes, 640x480, planes > 1%% of the image within 4 m\n");
    std::printf("%-14s %5s %5s %6s %9s %10s %8s %8s\n", "scene", "gt", "found", "within", "max_deg",
                "max_depth%", "bad1%", "cov%");
  }
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> ours_ms, sgbm_ms;
  for (const SceneCase& c : cases) {
    if (!g_only.empty() || real_only) break;  // the summary of one scene case, or real data only
    if (speed_only &&
        (c.family != synth::SceneFamily::kRoom || c.texture != synth::TextureMode::kMixed)) {
      continue;
    }
    synth::SynthOptions so;
    so.family = c.family;
    if (g_supersample > 0) so.supersample = g_supersample;
    so.texture = c.texture;
    const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(so), 0);
    const Setup su = MakeSetup(f, c, refine);
    const planes::PlanesOptions& po = su.options;
    const planes::PlanesInput& in = su.input;
    const SceneScore sc = ScoreScene(f, c, refine, per_plane >= 1);
    if (sc.failed) continue;
    std::printf("%-14s %5d %5d %6d %9.2f %10.2f %8.2f %8.1f\n", c.name, sc.gt, sc.found, sc.within,
                sc.worst_deg, 100 * sc.worst_depth, sc.bad1, sc.coverage);
    const eval::DisparityEvalOptions eo;
    const auto masks = eval::DeriveDisparityMasks(f.disparity_left, f.disparity_right, eo);
    if (c.family == synth::SceneFamily::kRoom && c.texture == synth::TextureMode::kMixed) {
      const int ndisp = ((po.match.max_disparity_px + 16) / 16) * 16;
      const cv::Mat1f sg = eval::PeerSgbmDisparity(f.left, f.right, ndisp);
      const auto se = eval::EvaluateDisparity(f.disparity_left, sg, masks, eo);
      std::printf("%-14s %5s %5s %6s %9s %10s %8.2f %8.1f  (StereoSGBM, same pair)\n", "", "", "",
                  "", "", "", se.Find("nonocc")->bad_percent[1],
                  se.Find("nonocc")->coverage_percent);
      const planes::PlanesResult pr = planes::EstimatePlanes(in, po);
      const eval::PlaneMetricReport pm = eval::EvaluatePlanesMetric(
          pr.scene, f.disparity_left, f.scene.calibration, cv::Mat1b(), {});
      std::printf(
          "%-14s metric protocol (truth: disparity + calibration): %d of %d estimated planes "
          "within, median normal error %.2f deg, %.1f %% of plane pixels within 1 %% depth\n",
          "", pm.within, pm.summarised, pm.median_normal_error_deg, pm.within_depth_percent);
      for (int k = 0; k < runs; ++k) {
        auto t = std::chrono::steady_clock::now();
        const planes::PlanesResult rr = planes::EstimatePlanes(in, po);
        ours_ms.push_back(Ms(t));
        for (const auto& s : rr.timings) stage_ms[s.stage].push_back(s.ms);
        t = std::chrono::steady_clock::now();
        eval::PeerSgbmDisparity(f.left, f.right, ndisp);
        sgbm_ms.push_back(Ms(t));
      }
    }
  }
  if (!speed_only && !real_only && seeds > 0) {
    std::printf(
        "\nThe same over %d layouts per scene (seeds 1..%d): GT planes, within 1 deg / 1 %%, "
        "mean bad1 %%\n",
        seeds, seeds);
    int all_gt = 0, all_within = 0;
    for (const SceneCase& c : cases) {
      if (!g_only.empty() && g_only != c.name) continue;
      const Summary m = Summarise(c, seeds, refine, per_plane);
      all_gt += m.gt;
      all_within += m.within;
      std::printf("%-14s %5d %6d %8.2f\n", c.name, m.gt, m.within, m.mean_bad1);
    }
    std::printf("%-14s %5d %6d\n", "all", all_gt, all_within);
    // An arm camera on a calibrated mount knows its table: the arm scene given its table top as
    // the ground (not in the totals above, which give the arm no ground).
    const SceneCase arm_table{"arm/table", synth::SceneFamily::kArm, synth::TextureMode::kMixed,
                              true};
    if (g_ground && (g_only.empty() || g_only == arm_table.name)) {
      const Summary m = Summarise(arm_table, seeds, refine, per_plane);
      std::printf("%-14s %5d %6d %8.2f  (its table given as the ground; not in \"all\")\n",
                  arm_table.name, m.gt, m.within, m.mean_bad1);
    }
  }
  if (!g_only.empty()) return 0;
  if (!real_only) PrintSpeed(runs, ours_ms, sgbm_ms, stage_ms);
  RealScenes(data, runs);
  return 0;
}
