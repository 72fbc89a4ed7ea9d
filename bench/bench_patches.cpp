// Planar patches from an image and sparse range (`stereoplanes patches`, issue 4 part 1).
//   build/bench/bench_patches [--runs N]
// Synthetic frames of `stereoplanes synth` (640x480, fx 500): the exact depth, then the issue's
// sparse case — 90 % of the range pixels removed and 5 % of the rest replaced by outliers
// (uniform in 0.3-10 m), seeded — and the dense case. Per scene: ground-truth planes larger than
// 1 % of the image, how many were found (IoU >= 0.5), the worst normal and depth errors of the
// found ones, and the filled depth on the ground-truth planar pixels our planes cover: the share
// within 2 % of the true depth and the median relative error. The ground is given (camera height
// and pitch known, as on a robot) or estimated from the range. Then the median time a frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "bench_util.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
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

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
  }
  bench::SetUpProcess();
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
  return 0;
}
