// Accuracy and speed of `stereoplanes range` (issue 5's "must reach" figures).
//   build/bench/bench_range [--runs N]
// Synthetic ranging scenes of `stereoplanes synth --scene arm --object-distance Z` (640x480, fx
// 500, 65 mm baseline, the paper's set-up): object1, a flat target between the cameras, at the
// distance; object2 behind it and partly hidden in the left view; object3 cut by the left image
// border; object4 to the right. Ground truth: each object's front-face depth.
// 1. Curve calibration: object1 at 13 distances (15 to 105 cm every 7.5 cm, layout seed 101)
//    gives the (disparity, distance) samples; the inverse model is fitted (and all models are
//    compared by leave-one-out error).
// 2. The paper's Table 1: object1 at its 24 distances (other seeds, so other jitter and noise),
//    ranged with the curve and with the geometry; the maximum % errors.
// 3. The other objects of the same 24 views, by kind: paired / present, max and median % error.
// 4. Speed: median time per pair (both segmentations, pairing, ranging), single thread, at 15 cm
//    (the largest objects) and 60 cm, full-resolution and half-resolution segmentation, and
//    OpenCV StereoSGBM on the same pair in the same run, as a ratio. (Table 1 also gives SGBM's
//    own ranging of object1 — the median SGBM disparity inside its mask — for accuracy.)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include "bench_util.h"
#include "stereoplanes/range/range.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using bench::Median;
using bench::Ms;

struct View {
  synth::RenderedFrame frame;
  std::map<int, std::string> object_of_plane;  // plane id -> "objectK"
  std::map<std::string, double> range_m;       // "objectK" -> front-face depth
};

View Render(double distance_m, std::uint64_t seed) {
  synth::SynthOptions o;
  o.family = synth::SceneFamily::kArm;
  o.object_distance_m = distance_m;
  o.seed = seed;
  View v;
  v.frame = synth::RenderFrame(synth::MakeScene(o), 0);
  for (const ScenePlane& p : v.frame.scene.planes) {
    const auto dot = p.name.find('.');
    if (p.name.rfind("object", 0) != 0 || dot == std::string::npos) continue;
    const std::string obj = p.name.substr(0, dot);
    v.object_of_plane[p.id] = obj;
    if (p.name.substr(dot + 1) == "front") v.range_m[obj] = p.centroid_in_cam.z();
  }
  return v;
}

// The ground-truth object most of a left mask shows ("" for none).
std::string WhichObject(const View& v, const range::RangeResult& r, const range::RangedObject& o) {
  const range::ImageObject& l = r.left.objects[o.left_index];
  std::map<std::string, long> votes;
  for (int y = l.box.y; y < l.box.y + l.box.height; ++y) {
    for (int x = l.box.x; x < l.box.x + l.box.width; ++x) {
      if (r.left.labels(y, x) != l.label) continue;
      const auto it = v.object_of_plane.find(v.frame.scene.plane_labels(y, x));
      if (it != v.object_of_plane.end()) ++votes[it->second];
    }
  }
  std::string best;
  long n = 0;
  for (const auto& [name, c] : votes) {
    if (c > n) {
      best = name;
      n = c;
    }
  }
  return n * 2 > l.area_px ? best : "";
}

const range::RangedObject* Find(const View& v, const range::RangeResult& r, const char* name) {
  for (const auto& o : r.objects) {
    if (WhichObject(v, r, o) == name) return &o;
  }
  return nullptr;
}

double SgbmDisparityIn(const cv::Mat1f& d, const range::RangeResult& r, int left_index) {
  const range::ImageObject& l = r.left.objects[left_index];
  std::vector<double> v;
  for (int y = l.box.y; y < l.box.y + l.box.height; ++y) {
    for (int x = l.box.x; x < l.box.x + l.box.width; ++x) {
      if (r.left.labels(y, x) == l.label && d(y, x) > 0) v.push_back(d(y, x));
    }
  }
  return Median(v);
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 9;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
  }
  bench::SetUpProcess();
  const range::RangeOptions options;

  // 1. Calibration samples.
  std::vector<range::RangeSample> samples;
  for (int k = 0; k <= 12; ++k) {
    const double z = 0.15 + 0.075 * k;
    const View v = Render(z, 101);
    range::RangeInput in{v.frame.left, v.frame.right, v.frame.scene.calibration, std::nullopt};
    const range::RangeResult r = range::MeasureRanges(in, options);
    const range::RangedObject* o = Find(v, r, "object1");
    if (!o) {
      std::printf("calibration view at %.3f m: object1 not ranged\n", z);
      continue;
    }
    samples.push_back({o->disparity_px, v.range_m.at("object1")});
  }
  range::CurveFitOptions fo;
  const range::RangeCurve curve = range::FitRangeCurve(samples, fo);
  std::printf("1. Curve calibration: %zu samples 15-105 cm, inverse model Z = a/(d - d0) + b:\n",
              samples.size());
  std::printf("   a = %.5g m px, d0 = %.4g px, b = %.4g m (ideal: a = f B = %.5g, d0 = 0, b = 0)\n",
              curve.parameters[0], curve.parameters[1], curve.parameters[2], 500 * 0.065);
  std::printf("   fit rms %.3f mm, max %.3f %%; leave-one-out rms by model:", 1000 * curve.rms_m,
              curve.max_error_percent);
  for (const range::RangeCurve& c : range::FitAllRangeCurves(samples)) {
    std::printf(" %s%s %.3f mm", range::ToString(c.model),
                c.model == range::CurveModel::kPolynomial ? std::to_string(c.degree).c_str() : "",
                1000 * c.loo_rms_m);
  }
  std::printf("\n\n");

  // 2 and 3. Table 1 distances.
  const double table1_cm[] = {15, 18, 21, 24, 27, 30, 33, 39, 48, 51, 54,  60,
                              66, 72, 75, 78, 81, 84, 87, 90, 93, 96, 102, 105};
  std::printf(
      "2. The paper's Table 1 (object1; curve = inverse curve of 1., geometry = f B / d):\n");
  std::printf("%-5s %9s %12s %8s %12s %8s %10s %8s\n", "trial", "actual_cm", "curve_cm", "%err",
              "geometry_cm", "%err", "sgbm_cm", "%err");
  double max_curve = 0, max_geom = 0, max_sgbm = 0;
  int missing = 0;
  struct Kind {
    int present = 0, paired = 0, flagged = 0;
    std::vector<double> err, err_unflagged, sigmas;  // sigmas: |error| / stated uncertainty
  };
  std::map<std::string, Kind> kinds;
  int trial = 0;
  for (double cm : table1_cm) {
    ++trial;
    const View v = Render(cm / 100, 1000 + trial);
    range::RangeInput in{v.frame.left, v.frame.right, v.frame.scene.calibration, curve};
    const range::RangeResult r = range::MeasureRanges(in, options);
    cv::Mat1f sgbm;
    {
      // StereoSGBM as peer_sgbm.py runs it, over the disparity range this view needs.
      const int ndisp = 16 * static_cast<int>(std::ceil((32.5 / (cm / 100) + 24) / 16));
      auto sg = cv::StereoSGBM::create(0, ndisp, 5, 8 * 3 * 25, 32 * 3 * 25, 1, 0, 10, 100, 2,
                                       cv::StereoSGBM::MODE_SGBM);
      cv::Mat d16;
      sg->compute(v.frame.left, v.frame.right, d16);
      d16.convertTo(sgbm, CV_32F, 1.0 / 16);
    }
    const double actual = v.range_m.at("object1");
    const range::RangedObject* o = Find(v, r, "object1");
    if (!o || !o->range_curve_m || !o->range_geometry_m) {
      std::printf("%-5d %9.2f   object1 not ranged\n", trial, 100 * actual);
      ++missing;
      continue;
    }
    const double ec = 100 * std::abs(*o->range_curve_m - actual) / actual;
    const double eg = 100 * std::abs(*o->range_geometry_m - actual) / actual;
    const double ds = SgbmDisparityIn(sgbm, r, o->left_index);
    const double zs = ds > 0 ? 500 * 0.065 / ds : 0;
    const double es = ds > 0 ? 100 * std::abs(zs - actual) / actual : 100;
    max_curve = std::max(max_curve, ec);
    max_geom = std::max(max_geom, eg);
    max_sgbm = std::max(max_sgbm, es);
    std::printf("%-5d %9.2f %12.3f %8.3f %12.3f %8.3f %10.3f %8.3f\n", trial, 100 * actual,
                100 * *o->range_curve_m, ec, 100 * *o->range_geometry_m, eg, 100 * zs, es);
    for (const char* name : {"object2", "object3", "object4"}) {
      Kind& k = kinds[name];
      if (!v.range_m.count(name)) continue;
      ++k.present;
      const range::RangedObject* p = Find(v, r, name);
      if (!p || !p->range_geometry_m) continue;
      ++k.paired;
      const double truth = v.range_m.at(name), e = std::abs(*p->range_geometry_m - truth);
      k.err.push_back(100 * e / truth);
      const bool flagged = p->disparity_sigma_px >= 1.0;
      k.flagged += flagged;
      if (!flagged) k.err_unflagged.push_back(100 * e / truth);
      k.sigmas.push_back(e / std::max(*p->range_geometry_sigma_m, 1e-9));
    }
  }
  std::printf(
      "maximum %% error: curve %.3f, geometry %.3f, SGBM %.3f; object1 not ranged in %d "
      "of 24 views (paper: 3.42 %% with its curve)\n\n",
      max_curve, max_geom, max_sgbm, missing);
  std::printf("3. The other objects of the 24 views (geometric range):\n");
  const char* what[] = {"object2 (behind object1, partly hidden in the left view)",
                        "object3 (cut by the left image border)", "object4 (whole, to the right)"};
  int i = 0;
  for (const char* name : {"object2", "object3", "object4"}) {
    const Kind& k = kinds[name];
    std::vector<double> e = k.err;
    const std::vector<double>& u = k.err_unflagged;
    std::printf(
        "   %-58s paired %2d of %2d views, %% error max %.3f median %.3f; %d flagged "
        "(no clean side, +-1 px), max %% error of the others %.3f; median error / stated "
        "sigma %.2f\n",
        what[i++], k.paired, k.present, e.empty() ? 0.0 : *std::max_element(e.begin(), e.end()),
        Median(e), k.flagged, u.empty() ? 0.0 : *std::max_element(u.begin(), u.end()),
        Median(k.sigmas));
  }
  std::printf(
      "\n4. Speed at 640x480, one thread, median of %d runs; StereoSGBM (peer_sgbm.py "
      "settings, 0-%s px) on the same pair:\n",
      runs, "ndisp");
  for (double cm : {15.0, 60.0}) {
    const View v = Render(cm / 100, 7);
    const int ndisp = 16 * static_cast<int>(std::ceil((32.5 / (cm / 100) + 24) / 16));
    auto sg = cv::StereoSGBM::create(0, ndisp, 5, 8 * 3 * 25, 32 * 3 * 25, 1, 0, 10, 100, 2,
                                     cv::StereoSGBM::MODE_SGBM);
    std::vector<double> sgbm_ms;
    cv::Mat d16;
    for (int run = 0; run < runs; ++run) {
      const auto t0 = std::chrono::steady_clock::now();
      sg->compute(v.frame.left, v.frame.right, d16);
      sgbm_ms.push_back(Ms(t0));
    }
    for (int downsample : {1, 2}) {
      range::RangeOptions o = options;
      o.segment.downsample = downsample;
      range::RangeInput in{v.frame.left, v.frame.right, v.frame.scene.calibration, curve};
      std::vector<double> ours_ms;
      std::map<std::string, std::vector<double>> stage;
      std::size_t objects = 0;
      for (int run = 0; run < runs; ++run) {
        const auto t0 = std::chrono::steady_clock::now();
        const range::RangeResult rr = range::MeasureRanges(in, o);
        ours_ms.push_back(Ms(t0));
        for (const StageTime& t : rr.timings) stage[t.stage].push_back(t.ms);
        objects = rr.objects.size();
      }
      std::printf("   objects at %3.0f cm, downsample %d: %zu objects, range %.2f ms (", cm,
                  downsample, objects, Median(ours_ms));
      for (const char* st : {"segment_left", "segment_right", "correspond", "range"}) {
        std::printf("%s%s %.2f", st == std::string("segment_left") ? "" : ", ", st,
                    Median(stage[st]));
      }
      std::printf("), StereoSGBM (%d px) %.2f ms, ratio range/SGBM = %.3f\n", ndisp,
                  Median(sgbm_ms), Median(ours_ms) / Median(sgbm_ms));
    }
  }
  return 0;
}
