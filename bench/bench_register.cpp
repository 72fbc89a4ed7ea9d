// Plane-based registration of consecutive views (issue 4 part 2; seed 001, section V).
//   build/bench/bench_register [--frames N] [--runs N] [--point-refine ITERATIONS]
//   [--stereo-only 1] [--velocity-prior 0] [--photometric ITERATIONS] [--per-pair 1]
//   [--only "corridor/none sensor"] [--predict 0] [--photometric-affine 1] [--segment-angle DEG]
// Synthetic sequences of `stereoplanes synth` (640x480, fx 500, robot-height camera, 5 cm
// forward and 0.5 deg of yaw a frame): a textured room and a textureless corridor. Each frame's
// planar patches come from `patches` on the frame's image and range — the exact rendered depth,
// a structured-light sensor's (SensorDepth) and the sparse case (10 % of the pixels
// kept, 5 % of those outliers) — or from `planes` on the frame's stereo pair (the paper's own
// set-up: no range data, so no point refinement and no registration error). --point-refine sets
// RegisterOptions::point_refine_iterations (default 10; 0 = the plane-based motion alone);
// --stereo-only 1 runs the stereo sequences alone; --velocity-prior 0 turns
// MapOptions::free_motion_from_velocity off for the maps; --photometric sets
// RegisterOptions::photometric.iterations (0 = no photometric alignment); --per-pair 1 prints
// every frame pair's errors; --only runs the sequences whose "name range" (e.g. "room/mixed
// exact", "... , range planes", " 6" for 6 DOF) contains the text; --predict 0 registers each
// pair without the last pair's motion as the predicted one (the map always has it);
// --map-detail 1 prints, per plane seen in every frame, the map planes it ended in and their
// observations; --photometric-affine 1 sets PhotometricOptions::affine_brightness; --segment-angle
// sets the stereo frames' BoundaryOptions::min_segment_angle_deg (`planes --segment-angle`);
// --seen-share sets MapOptions::min_seen_share (0 keeps every map plane); --distinct-offset
// MapOptions::distinct_offset_m (< 0: off); --min-hole-perimeter
// sets the stereo frames' BoundaryOptions::min_hole_perimeter_px; --max-free-sigma sets
// RegisterOptions::max_free_sigma_m (1e9 turns the far-planes test off). With
// --per-pair 1 the map's steps are printed too: each frame's motion from the last in the map's
// trajectory against the true one.
// Per sequence: frame-to-frame registration (3 DOF with the ground the robot knows; 6 DOF
// without), the paper's registration error, the rotation and translation error against the
// true motion, the chained trajectory's final drift as a share of the path length, and the
// median time a registration takes (patches not included); then the map of the sequence
// (mapping::BuildMap): how many of the ground-truth planes seen in every frame end as one map
// plane, and the map's own trajectory (frames that do not register are registered to the last
// that did; a motion free along one direction takes that component from the velocity).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bench_util.h"
#include "stereoplanes/eval/trajectory_eval.h"
#include "stereoplanes/mapping/map.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/planes/planes.h"
#include "stereoplanes/registration/registration.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using bench::Median;
using bench::Ms;

enum class Range { kExact, kSensor, kSparse, kStereo };

struct Case {
  const char* name;
  synth::SceneFamily family;
  synth::TextureMode texture;
  Range range;
  bool ground;
  bool range_planes = false;  // the frames' planes from the range alone (PlaneSource::kRange)
};

const char* ToString(Range r) {
  return r == Range::kExact    ? "exact"
         : r == Range::kSensor ? "sensor, <= 4.5 m"
         : r == Range::kSparse ? "10 %, 5 % outliers"
                               : "none: planes from stereo";
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 30, runs = 3;
  bool stereo_only = false;
  bool velocity_prior = true;
  bool per_pair = false;      // one line per frame pair
  bool map_detail = false;    // the map planes of each plane seen in every frame
  bool predict = true;        // the last motion as the photometric alignment's extra start
  std::string only;           // run the sequences whose "name range" label contains this
  double segment_angle = -1;  // the stereo frames' steep-segment limit; < 0: the default
  int min_hole = -1;          // the stereo frames' min_hole_perimeter_px; < 0: the default
  double seen_share = -1;     // MapOptions::min_seen_share; < 0: the default
  std::optional<double> distinct_offset;  // MapOptions::distinct_offset_m; < 0: off
  registration::RegisterOptions ro;       // the library's defaults unless --point-refine
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--frames")) frames = std::max(2, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--runs")) runs = std::max(1, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--stereo-only")) stereo_only = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--velocity-prior")) velocity_prior = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--per-pair")) per_pair = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--map-detail")) map_detail = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--predict")) predict = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--photometric-affine")) {
      ro.photometric.affine_brightness = std::atoi(argv[i + 1]) != 0;
    }
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
    if (!std::strcmp(argv[i], "--seen-share")) seen_share = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--distinct-offset")) distinct_offset = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--segment-angle")) segment_angle = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--min-hole-perimeter")) min_hole = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--photometric")) {
      ro.photometric.iterations = std::max(0, std::atoi(argv[i + 1]));
    }
    if (!std::strcmp(argv[i], "--max-free-sigma")) ro.max_free_sigma_m = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--point-refine")) {
      ro.point_refine_iterations = std::max(0, std::atoi(argv[i + 1]));
    }
  }
  bench::SetUpProcess();
  const Case cases[] = {
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kExact, true},
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kSensor, true},
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kSparse, true},
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kExact, false},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kExact,
       true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kSensor,
       true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kSparse,
       true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kExact,
       false},
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kExact, true,
       true},
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kSensor, true,
       true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kExact,
       true, true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kSensor,
       true, true},
      {"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed, Range::kStereo, true},
      {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone, Range::kStereo,
       true},
  };
  std::printf("%d frames a sequence, 640x480; errors per registered frame pair\n", frames);
  std::printf("%-14s %-32s %3s %6s %9s %9s %9s %9s %9s %8s %7s\n", "sequence", "range", "dof",
              "reg'd", "regerr_mm", "max_mm", "rot_deg", "max_deg", "trans_mm", "drift%", "ms");
  for (const Case& c : cases) {
    if (stereo_only && c.range != Range::kStereo) continue;
    const std::string label = std::string(c.name) + " " + ToString(c.range) +
                              (c.range_planes ? ", range planes" : "") + (c.ground ? "" : " 6");
    if (!only.empty() && label.find(only) == std::string::npos) continue;
    synth::SynthOptions so;
    so.family = c.family;
    so.texture = c.texture;
    so.frames = frames;
    const synth::SynthScene scene = synth::MakeScene(so);
    std::vector<registration::View> views;
    std::vector<Pose> gt;
    std::vector<cv::Mat1i> gt_labels;
    std::vector<std::map<int, std::string>> gt_names;
    std::map<std::string, Plane> gt_world;
    // GT planes > 1 % of the image (of the pixels in a sensor's reach): in how many frames.
    std::map<std::string, int> frames_seen;
    std::map<std::string, int> frames_in_view;  // the same by the image alone
    for (int k = 0; k < frames; ++k) {
      const synth::RenderedFrame f = synth::RenderFrame(scene, k);
      std::optional<Plane> ground;
      for (const auto& p : f.scene.planes) {
        if (p.name == "floor") ground = p.plane_in_cam;
      }
      registration::View v;
      v.image = f.left;
      // Per true plane, its pixels the frame's data sees: all of them, but for a sensor only
      // those within its reach (a corridor's ceiling is beyond it from a robot's height).
      int max_id = -1;
      for (const auto& p : f.scene.planes) max_id = std::max(max_id, p.id);
      std::vector<long> seen_px(static_cast<std::size_t>(max_id + 1), 0);
      for (const auto& p : f.scene.planes) seen_px[p.id] = p.area_px;
      if (c.range == Range::kStereo) {
        planes::PlanesInput in{f.left, f.right, f.scene.calibration, ground};
        planes::PlanesOptions po;
        if (segment_angle >= 0) po.boundary.min_segment_angle_deg = segment_angle;
        if (min_hole >= 0) po.boundary.min_hole_perimeter_px = min_hole;
        double max_d = 0;
        for (const float d : f.disparity_left) {
          if (std::isfinite(d)) max_d = std::max(max_d, static_cast<double>(d));
        }
        po.match.max_disparity_px = std::min(255, static_cast<int>(1.1 * max_d) + 2);
        v.scene = planes::EstimatePlanes(in, po).scene;  // no range data: v.depth_m stays empty
      } else {
        patches::PatchesInput in;
        in.image = f.left;
        in.depth_m = c.range == Range::kSparse ? synth::SparsifyDepth(f.depth_m, 0.1, 0.05, 100 + k)
                     : c.range == Range::kSensor ? synth::SensorDepth(f.depth_m, 200 + k)
                                                 : f.depth_m;
        in.calibration = f.scene.calibration;
        in.ground_in_cam = ground;
        patches::PatchesOptions po;
        if (c.range_planes) po.planes_from = patches::PlaneSource::kRange;
        v.scene = patches::EstimatePatches(in, po).scene;
        v.depth_m = in.depth_m;  // the measured range, as a user has it
        if (c.range == Range::kSensor) {
          std::fill(seen_px.begin(), seen_px.end(), 0);
          for (int i = 0; i < static_cast<int>(f.scene.plane_labels.total()); ++i) {
            const float z = in.depth_m(i);
            const int id = f.scene.plane_labels(i);
            if (id >= 0 && id <= max_id && std::isfinite(z) && z > 0) ++seen_px[id];
          }
        }
      }
      if (c.ground) v.ground_in_cam = ground;
      views.push_back(std::move(v));
      gt.push_back(f.world_from_cam);
      gt_labels.push_back(f.scene.plane_labels);
      // The true planes in the world (the first camera), each as the first frame that sees it
      // has it.
      for (const auto& p : f.scene.planes) {
        gt_world.emplace(p.name, p.plane_in_cam.Transformed(gt.front().Inverse() * gt.back()));
      }
      gt_names.emplace_back();
      for (const auto& p : f.scene.planes) {
        gt_names.back()[p.id] = p.name;
        if (seen_px[p.id] > 0.01 * static_cast<double>(f.left.total())) ++frames_seen[p.name];
        if (p.area_px > 0.01 * static_cast<double>(f.left.total())) ++frames_in_view[p.name];
      }
    }
    std::vector<double> reg_err, rot_err, trans_err, ms;
    std::vector<Pose> est{gt.front()};  // chained, started at the true first pose
    std::vector<double> times;
    int ok = 0;
    std::string first_failure;
    std::optional<Pose> last_motion;  // the last registered pair's: constant velocity
    for (int k = 0; k + 1 < frames; ++k) {
      registration::RegisterResult r;
      std::vector<double> t;
      for (int run = 0; run < runs; ++run) {
        const auto start = std::chrono::steady_clock::now();
        r = registration::RegisterViews(views[k], views[k + 1], ro,
                                        predict ? last_motion : std::nullopt);
        t.push_back(Ms(start));
      }
      ms.push_back(Median(t));
      if (!r.success) {
        if (per_pair) {
          std::printf("    pair %2d-%-2d failed: %s (photometric sigma %.2f mm)\n", k, k + 1,
                      r.failure.c_str(), 1000 * r.photometric_sigma_m);
        }
        if (first_failure.empty()) first_failure = r.failure;
        est.push_back(est.back());  // a failed registration keeps the last pose
        continue;
      }
      ++ok;
      const Pose truth = gt[k + 1].Inverse() * gt[k];
      const Pose delta = truth.Inverse() * r.b_from_a;
      rot_err.push_back(delta.RotationAngleDeg());
      trans_err.push_back(1000 * delta.translation.norm());
      if (per_pair) {
        // The paper's error of the true motion over the same pairs: what the range's noise and
        // the patches leave when the motion is exact.
        const double true_err = registration::RegistrationError(views[k], views[k + 1], truth,
                                                                r.pairs, ro.error_step_px);
        std::printf(
            "    pair %2d-%-2d rot %.3f deg  trans %.2f mm  votes %d  photometric %d (%ld px, "
            "sigma %.2f mm, moved %.2f deg %.1f mm)  regerr %.2f mm (true motion %.2f mm)\n",
            k, k + 1, rot_err.back(), trans_err.back(), r.votes, r.photometric ? 1 : 0,
            r.photometric_points, 1000 * r.photometric_sigma_m, r.photometric_change_deg,
            1000 * r.photometric_change_m, 1000 * r.registration_error_m, 1000 * true_err);
      }
      if (std::isfinite(r.registration_error_m)) reg_err.push_back(1000 * r.registration_error_m);
      last_motion = r.b_from_a;
      est.push_back(est.back() * r.b_from_a.Inverse());
    }
    for (int k = 0; k < frames; ++k) times.push_back(k);
    const eval::TrajectoryReport tr =
        eval::EvaluateTrajectory(times, gt, times, est, eval::TrajectoryEvalOptions{});
    auto mean = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return v.empty() ? 0.0 : s / static_cast<double>(v.size());
    };
    auto max = [](const std::vector<double>& v) {
      return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
    };
    std::printf("%-14s %-32s %3d %3d/%-2d %9.2f %9.2f %9.3f %9.3f %9.2f %8.3f %7.2f\n", c.name,
                (std::string(ToString(c.range)) + (c.range_planes ? ", range planes" : "")).c_str(),
                c.ground ? 3 : 6, ok, frames - 1, mean(reg_err), max(reg_err), mean(rot_err),
                max(rot_err), mean(trans_err), tr.final_drift_percent, Median(ms));
    if (!first_failure.empty()) std::printf("    first failure: %s\n", first_failure.c_str());
    // The map: planes seen (above 1 % of the image) in every frame should end as one plane each.
    mapping::MapOptions map_options;
    map_options.registration = ro;
    map_options.free_motion_from_velocity = velocity_prior;
    if (seen_share >= 0) map_options.min_seen_share = seen_share;
    if (distinct_offset) map_options.distinct_offset_m = *distinct_offset;
    const mapping::MapResult m = mapping::BuildMap(views, map_options);
    std::map<std::string, int> map_planes_of, fragments_of, origin_copies_of;
    std::map<std::string, std::string> detail_of;  // --map-detail: per GT plane, its map planes
    // Map planes by the frames they were seen in (1, 2, 3-4, 5 or more), and how many of those
    // are no copy of a true plane (MapOptions::min_frames' case).
    int by_frames[4] = {0, 0, 0, 0}, misfit_by_frames[4] = {0, 0, 0, 0};
    int by_share[4] = {0, 0, 0, 0}, misfit_by_share[4] = {0, 0, 0, 0};

    for (const mapping::MapPlane& p : m.planes) {
      std::map<std::string, long> votes;
      for (const mapping::Observation& ob : p.observations) {
        const cv::Mat1i& labels = views[ob.frame].scene.plane_labels;
        for (int i = 0; i < static_cast<int>(labels.total()); ++i) {
          if (labels(i) == ob.plane_id) ++votes[gt_names[ob.frame][gt_labels[ob.frame](i)]];
        }
      }
      std::string best;
      long n = 0;
      for (const auto& [name, cnt] : votes) {
        if (cnt > n) n = cnt, best = name;
      }
      // Same orientation and offset as the ground-truth plane: a copy of it; else a fragment
      // (a small region whose plane `patches` got wrong).
      const auto g = gt_world.find(best);
      const mapping::MapOptions mo;
      // Where it was seen: the true plane's distance from the map plane's centroid, within the
      // map's merge tolerance there (MapOptions::merge_offset_m, or merge_offset_share of the
      // nearest view's distance). The offsets (at the first camera) differ by more for a small
      // tilt of a far wall: that criterion is counted too (before session 23 the only one).
      const bool aligned =
          g != gt_world.end() && p.plane_in_world.AngleToDeg(g->second) < mo.merge_angle_deg;
      const bool copy = aligned && std::abs(g->second.SignedDistance(p.centroid_in_world)) <
                                       mapping::MergeOffsetToleranceM(mo, p.nearest_m);
      const bool copy_at_origin =
          aligned && std::abs(p.plane_in_world.offset_m - g->second.offset_m) < mo.merge_offset_m;
      if (copy) {
        ++map_planes_of[best];
      } else {
        ++fragments_of[best];
      }
      if (copy_at_origin) ++origin_copies_of[best];
      const int seen = mapping::FramesSeen(p);
      const int bin = seen >= 5 ? 3 : seen >= 3 ? 2 : seen - 1;
      ++by_frames[bin];
      misfit_by_frames[bin] += !copy;
      // The share of the frames that had it in view that saw it (MapPlane::frames_in_view).
      const double share = p.frames_in_view > 0 ? static_cast<double>(seen) / p.frames_in_view : 1;
      const int sbin = share < 0.25 ? 0 : share < 0.5 ? 1 : share < 0.75 ? 2 : 3;
      ++by_share[sbin];
      misfit_by_share[sbin] += !copy;
      if (map_detail && g != gt_world.end()) {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "\n      map plane %d: %zu observations, %.0f px, %.2f deg, %.1f mm at its "
                      "centroid (offsets %.1f mm apart)%s",
                      p.id, p.observations.size(), p.weight, p.plane_in_world.AngleToDeg(g->second),
                      1000 * g->second.SignedDistance(p.centroid_in_world),
                      1000 * (p.plane_in_world.offset_m - g->second.offset_m),
                      copy ? "" : " (fragment)");
        detail_of[best] += buf;
        // Each observation: frame, pixels, its angle to the true plane and the true plane's
        // distance from its centroid (world frame at the true first pose), distance seen from.
        for (const mapping::Observation& ob : p.observations) {
          for (const ScenePlane& sp : views[ob.frame].scene.planes) {
            if (sp.id != ob.plane_id) continue;
            const Pose first_from_cam = gt[0].Inverse() * gt[ob.frame];
            std::snprintf(buf, sizeof buf,
                          "\n        frame %d: %d px, %.2f deg, %.0f mm, seen from %.2f m",
                          ob.frame, sp.area_px,
                          sp.plane_in_cam.Transformed(first_from_cam).AngleToDeg(g->second),
                          1000 * g->second.SignedDistance(first_from_cam * CentroidOnPlane(sp)),
                          sp.distance_m);
            detail_of[best] += buf;
          }
        }
      }
    }
    int always = 0, single = 0, fragments = 0, single_at_origin = 0;
    int always_in_view = 0, single_in_view = 0;  // (differ from always, single for a sensor)
    for (const auto& [name, seen] : frames_in_view) {
      if (seen < frames) continue;
      ++always_in_view;
      single_in_view += map_planes_of[name] == 1;
    }
    std::string other;
    for (const auto& [name, seen] : frames_seen) {
      if (seen < frames) continue;
      ++always;
      fragments += fragments_of[name];
      single_at_origin += origin_copies_of[name] == 1;
      if (map_planes_of[name] == 1) {
        ++single;
      } else {
        other += " " + name + "(" + std::to_string(map_planes_of[name]) + ")";
      }
    }
    std::printf(
        "    map planes seen in 1 / 2 / 3-4 / 5+ frames: %d / %d / %d / %d, of them no copy of a "
        "true plane: %d / %d / %d / %d\n",
        by_frames[0], by_frames[1], by_frames[2], by_frames[3], misfit_by_frames[0],
        misfit_by_frames[1], misfit_by_frames[2], misfit_by_frames[3]);
    std::printf(
        "    map planes seen in < 25 %% / 25-50 %% / 50-75 %% / >= 75 %% of the frames that had "
        "them in view: %d / %d / %d / %d, of them no copy of a true plane: %d / %d / %d / %d\n",
        by_share[0], by_share[1], by_share[2], by_share[3], misfit_by_share[0], misfit_by_share[1],
        misfit_by_share[2], misfit_by_share[3]);
    if (map_detail) {
      for (const auto& [name, seen] : frames_seen) {
        if (seen == frames) std::printf("    %s:%s\n", name.c_str(), detail_of[name].c_str());
      }
    }
    std::printf(
        "    map: %zu planes from %d frames; of the %d planes seen in every frame %d are "
        "one map plane%s%s; %d misfit fragments (other orientation or offset) on them; %d one "
        "map plane by the offsets at the first camera%s\n",
        m.planes.size(), frames, always, single, other.empty() ? "" : ", not:", other.c_str(),
        fragments, single_at_origin,
        c.range == Range::kSensor
            ? (" (in view of the image in every frame: " + std::to_string(always_in_view) +
               ", of them one map plane " + std::to_string(single_in_view) + ")")
                  .c_str()
            : "");
    // The map's own trajectory: frames that do not register are registered to the last that
    // did, and a motion free along one direction takes it from the velocity.
    std::vector<Pose> map_est;
    int unregistered = 0, by_velocity = 0;
    for (int k = 0; k < frames; ++k) {
      map_est.push_back(gt.front() * m.world_from_cam[k]);
      unregistered += !m.registered[k];
      by_velocity += m.from_velocity[k];
    }
    if (per_pair) {
      for (int k = 0; k + 1 < frames; ++k) {
        const Pose truth = gt[k + 1].Inverse() * gt[k];
        const Pose step = map_est[k + 1].Inverse() * map_est[k];
        const Pose delta = truth.Inverse() * step;
        std::printf("    map step %2d-%-2d rot %.3f deg  trans %.2f mm%s%s\n", k, k + 1,
                    delta.RotationAngleDeg(), 1000 * delta.translation.norm(),
                    m.registered[k + 1] ? "" : "  (not registered)",
                    m.from_velocity[k + 1] ? "  (free direction from the velocity)" : "");
      }
    }
    const eval::TrajectoryReport mtr =
        eval::EvaluateTrajectory(times, gt, times, map_est, eval::TrajectoryEvalOptions{});
    std::printf(
        "    map trajectory: drift %.3f %%, %d frames not registered, %d with the motion "
        "along a free direction from the velocity\n",
        mtr.final_drift_percent, unregistered, by_velocity);
  }
  return 0;
}
