// Planar patches from an image and sparse range (`stereoplanes patches`, issue 4 part 1).
//   build/bench/bench_patches [--runs N] [--data DIR] [--real-only 1]
// Synthetic frames of `stereoplanes synth` (640x480, fx 500): the exact depth, then the issue's
// sparse case — 90 % of the range pixels removed and 5 % of the rest replaced by outliers
// (uniform in 0.3-10 m), seeded — and the dense case. Per scene: ground-truth planes larger than
// 1 % of the image, how many were found (IoU >= 0.5), the worst normal and depth errors of the
// found ones, and the filled depth on the ground-truth planar pixels our planes cover: the share
// within 2 % of the true depth and the median relative error. The ground is given (camera height
// and pitch known, as on a robot) or estimated from the range. Then the median time a frame.
//
// Second table, plane extraction from dense range (the CAPE comparison): the exact
// rendered depth and a simulated structured-light sensor's (synth::SensorDepth: Kinect axial
// noise, mm steps, 4.5 m range), planes from the image's segmentation or from the range alone
// (PlaneSource::kRange). Per case: ground-truth planes found and their worst errors, planes
// reported, and - measured the same way for both sources - the share of the ranged pixels that
// lie on their plane (within 3 sigma of the sensor model, RangePlanesOptions' defaults) and the
// RMS distance of those inliers; then the median time of the extraction alone and of the whole
// `patches` call (scene description and hole filling included).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "bench_util.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/eval/plane_metric_eval.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using bench::FirstExisting;
using bench::Median;
using bench::Ms;

struct Row {
  int gt = 0, found = 0;
  double max_deg = 0, max_depth = 0, within2 = 0, median_rel = 0;
};

Row Score(const synth::RenderedFrame& f, const patches::PatchesResult& r) {
  Row row;
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, {});
  row.gt = e.summarised;
  row.found = e.found;
  row.max_deg = e.max_normal_error_deg;
  row.max_depth = 100 * e.max_depth_error_relative;
  std::vector<double> rel;
  long within = 0;
  for (int y = 0; y < f.depth_m.rows; ++y) {
    for (int x = 0; x < f.depth_m.cols; ++x) {
      const float z = f.depth_m(y, x), est = r.filled_depth_m(y, x);
      if (!std::isfinite(z) || f.scene.plane_labels(y, x) < 0 || r.scene.plane_labels(y, x) < 0) {
        continue;
      }
      const double e_rel =
          std::isfinite(est) && est > 0 ? static_cast<double>(std::abs(est - z) / z) : 1.0;
      rel.push_back(e_rel);
      within += e_rel <= 0.02;
    }
  }
  row.within2 = rel.empty() ? 0 : 100.0 * within / rel.size();
  row.median_rel = 100 * Median(rel);
  return row;
}

struct Tightness {
  int planes = 0;         // scene planes of >= 1 % of the image
  double inlier_pct = 0;  // of the ranged pixels
  double rms_mm = 0;
};

Tightness Tight(const cv::Mat1f& depth, const patches::PatchesResult& r) {
  const patches::RangePlanesOptions band;  // the sensor model's 3 sigma, for both sources
  const StereoCalibration& calib = r.scene.calibration;
  Tightness t;
  for (const ScenePlane& p : r.scene.planes) {
    t.planes += p.area_px * 100.0 >= static_cast<double>(depth.total());
  }
  long ranged = 0, inliers = 0;
  double sq = 0;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth(y, x);
      if (!(z > 0) || !std::isfinite(z)) continue;
      ++ranged;
      const int l = r.scene.plane_labels(y, x);
      if (l < 0) continue;
      const double d = r.scene.planes[l].plane_in_cam.SignedDistance(calib.BackProject(x, y, z));
      if (std::abs(d) > band.inlier_factor * band.Sigma(z)) continue;
      ++inliers;
      sq += d * d;
    }
  }
  t.inlier_pct = ranged ? 100.0 * inliers / ranged : 0;
  t.rms_mm = inliers ? 1000 * std::sqrt(sq / inliers) : 0;
  return t;
}

double StageMs(const std::vector<StageTime>& timings, const char* stage) {
  for (const StageTime& t : timings) {
    if (!std::strcmp(t.stage, stage)) return t.ms;
  }
  return 0;
}

// Real scenes: the Middlebury 2014 folders under `root` as image + range, the ground-truth
// disparity turned into depth (dense), then the sparse case of it (10 % kept, 5 % of
// those outliers), the ground estimated from the range. No ground-truth planes exist: each
// plane is judged by the metric protocol (eval::EvaluatePlanesMetric: the plane fitted to the
// true points of its own pixels), and the filled depth on the pixels of the planes that are
// planar in truth (the protocol's test) against the true depth.
void RealScenes(const std::string& root, int runs) {
  std::printf("\nReal scenes (%s), image + the ground truth as range, ground estimated\n",
              root.c_str());
  const std::vector<std::filesystem::path> dirs = bench::Middlebury2014Scenes(root);
  if (dirs.empty()) {
    std::printf("  (no Middlebury 2014 scenes: skipped; scripts/real-data.sh fetches one)\n");
    return;
  }
  std::printf("  %-24s %-20s %6s %9s %9s %9s %9s %9s\n", "scene", "range", "planes", "planar",
              "within2deg", "max_deg", "fill<=2%", "ms");
  for (const auto& dir : dirs) {
    const std::string name = dir.filename().string();
    try {
      const cv::Mat l = io::ReadImage((dir / "im0.png").string());
      const io::CalibrationFile cf = io::ReadCalibrationFile((dir / "calib.txt").string());
      if (!cf.rectified) throw std::runtime_error("calib.txt is not a rectified calibration");
      StereoCalibration calib = *cf.rectified;
      calib.width = l.cols;
      calib.height = l.rows;
      const cv::Mat1f gt = io::ReadDisparity(FirstExisting(dir, {"disp0.pfm", "disp0GT.pfm"}));
      cv::Mat1f depth(gt.size(), std::numeric_limits<float>::quiet_NaN());
      for (int y = 0; y < gt.rows; ++y) {
        for (int x = 0; x < gt.cols; ++x) {
          const double d = gt(y, x);
          if (std::isfinite(d) && d + calib.doffs_px > 0) {
            depth(y, x) = static_cast<float>(calib.DepthFromDisparity(d));
          }
        }
      }
      for (int sparse = 1; sparse >= 0; --sparse) {
        patches::PatchesInput in;
        in.image = l;
        in.depth_m = sparse ? synth::SparsifyDepth(depth, 0.1, 0.05, 7) : depth.clone();
        in.calibration = calib;
        patches::PatchesResult r;
        std::vector<double> ms;
        for (int k = 0; k < runs; ++k) {
          const auto t0 = std::chrono::steady_clock::now();
          r = patches::EstimatePatches(in, {});
          ms.push_back(Ms(t0));
        }
        const eval::PlaneMetricReport pm = eval::EvaluatePlanesMetric(r.scene, gt, calib, {}, {});
        int planar = 0, within2 = 0;
        double max_deg = 0;
        std::vector<bool> planar_id(r.scene.planes.size(), false);
        for (const eval::PlaneMetricMatch& m : pm.matches) {
          if (!m.summarised) continue;
          ++planar;
          within2 += m.normal_error_deg < 2.0;
          max_deg = std::max(max_deg, m.normal_error_deg);
          if (m.est_id >= 0 && m.est_id < static_cast<int>(planar_id.size())) {
            planar_id[m.est_id] = true;
          }
        }
        long pixels = 0, within = 0;
        for (int y = 0; y < gt.rows; ++y) {
          for (int x = 0; x < gt.cols; ++x) {
            const int id = r.scene.plane_labels(y, x);
            const float z = depth(y, x), est = r.filled_depth_m(y, x);
            if (id < 0 || !planar_id[id] || !std::isfinite(z)) continue;
            ++pixels;
            within += std::isfinite(est) && est > 0 && std::abs(est - z) <= 0.02f * z;
          }
        }
        std::printf("  %-24s %-20s %6zu %9d %9d %9.2f %9.1f %9.1f\n", name.c_str(),
                    sparse ? "10 %, 5 % outliers" : "dense", r.scene.planes.size(), planar, within2,
                    max_deg, pixels ? 100.0 * within / pixels : 0.0, Median(ms));
      }
    } catch (const std::exception& e) {
      std::printf("  %-24s failed: %s\n", name.c_str(), e.what());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  std::string data = "../shared/data";
  bool real_only = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    if (!std::strcmp(argv[i], "--data") && i + 1 < argc) data = argv[++i];
    if (!std::strcmp(argv[i], "--real-only") && i + 1 < argc) real_only = std::atoi(argv[++i]);
  }
  bench::SetUpProcess();
  if (real_only) {
    RealScenes(data + "/middlebury2014", runs);
    return 0;
  }
  struct Case {
    const char* name;
    synth::SceneFamily family;
    synth::TextureMode texture;
  };
  const Case cases[] = {{"room/mixed", synth::SceneFamily::kRoom, synth::TextureMode::kMixed},
                        {"room/none", synth::SceneFamily::kRoom, synth::TextureMode::kNone},
                        {"corridor/none", synth::SceneFamily::kCorridor, synth::TextureMode::kNone},
                        {"wall/mixed", synth::SceneFamily::kWall, synth::TextureMode::kMixed}};
  std::printf("%-14s %-22s %4s %5s %8s %10s %9s %9s\n", "scene", "range", "gt", "found", "max_deg",
              "max_depth%", "fill<=2%", "median%");
  std::vector<double> ms;
  std::map<std::string, std::vector<double>> stage;
  for (const Case& c : cases) {
    synth::SynthOptions so;
    so.family = c.family;
    so.texture = c.texture;
    const synth::SynthScene scene = synth::MakeScene(so);
    const synth::RenderedFrame f = synth::RenderFrame(scene, 0);
    // The ground in the camera frame from the ground truth (its "floor" plane, or the
    // climbing robot's wall).
    std::optional<Plane> ground;
    for (const ScenePlane& p : f.scene.planes) {
      if (p.name == (c.family == synth::SceneFamily::kWall ? "wall_west" : "floor")) {
        ground = p.plane_in_cam;
      }
    }
    for (int sparse = 1; sparse >= 0; --sparse) {
      for (int given = 1; given >= 0; --given) {
        patches::PatchesInput in;
        in.image = f.left;
        in.depth_m = sparse ? synth::SparsifyDepth(f.depth_m, 0.1, 0.05, 7) : f.depth_m.clone();
        in.calibration = f.scene.calibration;
        if (given) in.ground_in_cam = ground;
        const patches::PatchesResult r = patches::EstimatePatches(in, {});
        const Row row = Score(f, r);
        std::string what = sparse ? "10 %, 5 % outliers" : "dense";
        what += given ? ", ground" : ", est. ground";
        std::printf("%-14s %-22s %4d %5d %8.2f %10.2f %9.1f %9.3f\n", c.name, what.c_str(), row.gt,
                    row.found, row.max_deg, row.max_depth, row.within2, row.median_rel);
        if (sparse && given && c.family == synth::SceneFamily::kRoom &&
            c.texture == synth::TextureMode::kMixed) {
          for (int run = 0; run < runs; ++run) {
            const auto t0 = std::chrono::steady_clock::now();
            const patches::PatchesResult rr = patches::EstimatePatches(in, {});
            ms.push_back(
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count());
            for (const StageTime& t : rr.timings) stage[t.stage].push_back(t.ms);
          }
        }
      }
    }
  }
  std::printf(
      "\nTime a frame (room/mixed, sparse, ground given), 640x480, one thread, median of "
      "%d: %.1f ms (",
      runs, Median(ms));
  for (const char* s : {"segment", "ground", "fit", "merge", "scene"}) {
    std::printf("%s%s %.1f", std::strcmp(s, "segment") ? ", " : "", s, Median(stage[s]));
  }
  std::printf(")\n");

  std::printf(
      "\nPlane extraction from dense range, ground estimated; times: median of %d, one thread\n",
      runs);
  std::printf("%-14s %-7s %-6s %4s %5s %8s %10s %6s %8s %7s %9s %9s\n", "scene", "range", "source",
              "gt", "found", "max_deg", "max_depth%", "planes", "inlier%", "rms_mm", "extract",
              "patches");
  for (const Case& c : cases) {
    synth::SynthOptions so;
    so.family = c.family;
    so.texture = c.texture;
    const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(so), 0);
    for (int sensor = 0; sensor <= 1; ++sensor) {
      patches::PatchesInput in;
      in.image = f.left;
      in.depth_m = sensor ? synth::SensorDepth(f.depth_m, 11) : f.depth_m.clone();
      in.calibration = f.scene.calibration;
      // The ground truth the sensor sees: pixels without range are nobody's.
      synth::RenderedFrame seen = f;
      seen.scene.plane_labels = f.scene.plane_labels.clone();
      seen.scene.plane_labels.setTo(-1, in.depth_m <= 0);
      for (const auto source : {patches::PlaneSource::kImage, patches::PlaneSource::kRange}) {
        patches::PatchesOptions po;
        po.planes_from = source;
        const bool range = source == patches::PlaneSource::kRange;
        std::vector<double> whole, extract;
        patches::PatchesResult r;
        for (int run = 0; run < runs; ++run) {
          const auto t0 = std::chrono::steady_clock::now();
          r = patches::EstimatePatches(in, po);
          whole.push_back(Ms(t0));
          extract.push_back(range ? StageMs(r.timings, "range planes")
                                  : StageMs(r.timings, "segment") + StageMs(r.timings, "fit") +
                                        StageMs(r.timings, "merge"));
        }
        const Row row = Score(seen, r);
        if (std::getenv("BENCH_PATCHES_DETAIL")) {
          const eval::PlaneEvalReport e = eval::EvaluatePlanes(seen.scene, r.scene, {});
          for (const eval::PlaneMatch& m : e.matches) {
            if (!m.summarised) continue;
            std::printf("    %-12s %7d px  est %3d  iou %.2f  rec %.2f  %6.2f deg  %6.3f m\n",
                        m.gt_name.c_str(), m.gt_area_px, m.est_id, m.iou, m.recovered_fraction,
                        m.normal_error_deg, m.depth_error_m);
          }
        }
        if (std::getenv("BENCH_PATCHES_DETAIL")) {
          for (const StageTime& st : r.timings) std::printf("    %s %.2f ms\n", st.stage, st.ms);
        }
        const Tightness t = Tight(in.depth_m, r);
        std::printf("%-14s %-7s %-6s %4d %5d %8.2f %10.2f %6d %8.1f %7.2f %9.2f %9.2f\n", c.name,
                    sensor ? "sensor" : "exact", range ? "range" : "image", row.gt, row.found,
                    row.max_deg, row.max_depth, t.planes, t.inlier_pct, t.rms_mm, Median(extract),
                    Median(whole));
      }
    }
  }
  RealScenes(data + "/middlebury2014", runs);
  return 0;
}
