// stereoplanes range calibrate|measure|collect: object ranging for pick-and-place (seed 002).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <sstream>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/range_io.h"
#include "stereoplanes/range/range.h"
#include "stereoplanes/viz/viz.h"

namespace stereoplanes::cli {
namespace {

// Flags every command that segments and pairs objects shares.
struct MeasureFlags {
  CalibFlags calib;
  std::string curve;
  bool no_border_objects = false;
  range::RangeOptions options;

  void Add(CLI::App& c) {
    calib.Add(c);
    range::RangeOptions& o = options;
    c.add_option("--curve", curve, "range curve from 'range calibrate' (curve.json)");
    c.add_option("--canny-low", o.segment.canny_low, "Canny low threshold")->capture_default_str();
    c.add_option("--canny-high", o.segment.canny_high, "Canny high threshold")
        ->capture_default_str();
    c.add_option("--dilate", o.segment.dilate_px, "edge dilation, px")->capture_default_str();
    c.add_option("--smooth", o.segment.smooth_sigma_px, "mask smoothing sigma, px (0 = none)")
        ->capture_default_str();
    c.add_option("--min-area", o.segment.min_area_px, "smallest object, px")->capture_default_str();
    c.add_option("--downsample", o.segment.downsample,
                 "segment at 1/N resolution (1, 2 or 4; faster, loses thin objects)")
        ->capture_default_str();
    c.add_flag("!--grey-edges", o.segment.colour_edges,
               "edges of the grey image, as the paper (default: colour gradient)");
    c.add_option("--min-edge-contrast", o.min_edge_contrast,
                 "smallest colour step of a side used for the sub-pixel disparity")
        ->capture_default_str();
    c.add_option("--max-area", o.segment.max_area_fraction, "largest object, fraction of the image")
        ->capture_default_str();
    c.add_flag("--no-border-objects", no_border_objects, "drop objects cut by the image border");
    c.add_option("--min-disparity", o.correspond.min_disparity_px, "search range start, px")
        ->capture_default_str();
    c.add_option("--max-disparity", o.correspond.max_disparity_px,
                 "search range end, px (0 = the image width)")
        ->capture_default_str();
    c.add_option("--max-cost", o.correspond.max_cost, "largest pairing cost")
        ->capture_default_str();
    c.add_option("--visibility-iterations", o.visibility_iterations,
                 "mutual-visibility refinements (0 = the paper's plain centroid difference)")
        ->capture_default_str();
    c.add_option("--edge-sigma", o.edge_sigma_px, "boundary localisation error, px")
        ->capture_default_str();
  }

  // Loads the pair (and its calibration, rectifying a rig) and the curve; ranges the objects.
  range::RangeResult Measure(const std::string& left, const std::string& right, bool need_range,
                             range::RangeInput& in) {
    options.segment.keep_border_objects = !no_border_objects;
    options.Check();
    if (need_range && curve.empty() && !calib.Given()) {
      ThrowInvalidArgument("no way to range: give --curve curve.json or a calibration (--calib)");
    }
    StereoPair p = LoadPair(left, right, calib, false);
    in.left = p.left;
    in.right = p.right;
    in.calibration = p.calibration;
    if (!curve.empty()) in.curve = io::RangeCurveFromJson(io::ReadJson(curve), curve);
    return range::MeasureRanges(in, options);
  }
};

std::string Cm(std::optional<double> m) {
  if (!m) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", 100 * *m);
  return b;
}

void PrintObjects(const range::RangeResult& r) {
  std::printf("%zu object(s) left, %zu right, %zu paired\n", r.left.objects.size(),
              r.right.objects.size(), r.objects.size());
  std::printf("  %-3s %-15s %-15s %9s %8s %10s %10s %8s %s\n", "id", "left (x, y)", "right (x, y)",
              "disp_px", "+-px", "range_cm", "geom_cm", "+-cm", "notes");
  for (const range::RangedObject& o : r.objects) {
    char l[32], rr[32];
    std::snprintf(l, sizeof l, "(%.1f, %.1f)", o.centroid_left.x(), o.centroid_left.y());
    std::snprintf(rr, sizeof rr, "(%.1f, %.1f)", o.centroid_right.x(), o.centroid_right.y());
    std::string notes;
    if (o.touches_border) notes += " border";
    if (o.occluded) notes += " occluded";
    if (o.extrapolated) notes += " extrapolated";
    std::printf("  %-3d %-15s %-15s %9.3f %8.3f %10s %10s %8s%s\n", o.id, l, rr, o.disparity_px,
                o.disparity_sigma_px, Cm(o.range_m).c_str(), Cm(o.range_geometry_m).c_str(),
                Cm(o.range_sigma_m).c_str(), notes.c_str());
  }
  for (int i : r.correspondence.unmatched_left) {
    const auto& o = r.left.objects[i];
    std::printf("  unmatched left object at (%.1f, %.1f), %ld px\n", o.centroid.x(), o.centroid.y(),
                o.area_px);
  }
  for (int i : r.correspondence.unmatched_right) {
    const auto& o = r.right.objects[i];
    std::printf("  unmatched right object at (%.1f, %.1f), %ld px\n", o.centroid.x(),
                o.centroid.y(), o.area_px);
  }
  for (const std::string& w : r.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
}

// ---- measure ----
struct MeasureCommand {
  std::string left, right, out;
  MeasureFlags m;
};

int RunMeasure(MeasureCommand& f) {
  range::RangeInput in;
  const range::RangeResult r = f.m.Measure(f.left, f.right, true, in);
  EnsureDirectory(f.out);
  io::WriteJson(Join(f.out, "objects.json"), io::RangeResultToJson(r, in.calibration));
  io::WriteImage(Join(f.out, "overlay.png"), viz::DrawObjects(in.left, r));
  PrintObjects(r);
  double total = 0;
  std::ostringstream t;
  for (const auto& s : r.timings) {
    t << " " << s.stage << " " << std::lround(10 * s.ms) / 10.0 << "ms";
    total += s.ms;
  }
  std::printf("time %.1f ms:%s\nwrote %s/\n", total, t.str().c_str(), f.out.c_str());
  return kExitOk;
}

// ---- calibrate ----
struct CalibrateCommand {
  std::string samples, out, model = "inverse";
  int degree = 3;
};

int RunCalibrate(const CalibrateCommand& f) {
  const std::vector<range::RangeSample> samples = io::ReadRangeSamples(f.samples);
  range::RangeCurve curve;
  if (f.model == "auto") {
    const std::vector<range::RangeCurve> all = range::FitAllRangeCurves(samples);
    std::printf("%-14s %10s %10s %10s\n", "model", "rms_cm", "loo_cm", "max_%");
    for (const range::RangeCurve& c : all) {
      std::string name = range::ToString(c.model);
      if (c.model == range::CurveModel::kPolynomial) name += " " + std::to_string(c.degree);
      std::printf("%-14s %10.3f %10.3f %10.2f\n", name.c_str(), 100 * c.rms_m, 100 * c.loo_rms_m,
                  c.max_error_percent);
    }
    curve = all.front();
  } else {
    range::CurveFitOptions o;
    o.model = range::CurveModelFromString(f.model);
    o.degree = f.degree;
    curve = range::FitRangeCurve(samples, o);
  }
  std::string name = range::ToString(curve.model);
  if (curve.model == range::CurveModel::kPolynomial) {
    name += " of degree " + std::to_string(curve.degree);
  }
  std::printf("model: %s, parameters:", name.c_str());
  for (double p : curve.parameters) std::printf(" %.6g", p);
  std::printf("\ncalibrated disparity range [%.2f, %.2f] px, %d samples, rms %.3f cm",
              curve.min_disparity_px, curve.max_disparity_px, curve.samples, 100 * curve.rms_m);
  if (curve.loo_rms_m > 0) std::printf(", leave-one-out rms %.3f cm", 100 * curve.loo_rms_m);
  std::printf("\n\n%-6s %10s %10s %14s %10s %8s\n", "trial", "disp_px", "actual_cm", "computed_cm",
              "error_cm", "%error");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double z = curve.Evaluate(samples[i].disparity_px);
    const double e = std::abs(z - samples[i].distance_m);
    std::printf("%-6zu %10.3f %10.3f %14.4f %10.4f %8.2f\n", i + 1, samples[i].disparity_px,
                100 * samples[i].distance_m, 100 * z, 100 * e, 100 * e / samples[i].distance_m);
  }
  std::printf("maximum %% error: %.2f\n", curve.max_error_percent);
  io::WriteJson(f.out, io::RangeCurveToJson(curve));
  std::printf("wrote %s\n", f.out.c_str());
  return kExitOk;
}

// ---- collect ----
struct CollectCommand {
  std::string pairs, out, select = "central";
  MeasureFlags m;
};

struct ListedPair {
  std::string left, right;
  double distance_m = 0;
  int line = 0;
};

std::vector<ListedPair> ReadPairList(const std::string& path) {
  std::istringstream in(io::ReadFile(path));
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  std::vector<ListedPair> out;
  std::string line;
  int number = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++number;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(number);
    if (!header) {
      if (line != "left,right,distance_m") {
        ThrowBadInput(where + ": the header must be 'left,right,distance_m'");
      }
      header = true;
      continue;
    }
    const auto a = line.find(','), b = line.find(',', a == std::string::npos ? a : a + 1);
    if (a == std::string::npos || b == std::string::npos) {
      ThrowBadInput(where + ": expected 'left,right,distance_m'");
    }
    ListedPair p;
    p.line = number;
    auto resolve = [&](const std::string& s) {
      const std::filesystem::path q(s);
      return (q.is_absolute() ? q : base / q).string();
    };
    p.left = resolve(line.substr(0, a));
    p.right = resolve(line.substr(a + 1, b - a - 1));
    char* end = nullptr;
    const std::string z = line.substr(b + 1);
    p.distance_m = std::strtod(z.c_str(), &end);
    if (z.empty() || end != z.c_str() + z.size() || !std::isfinite(p.distance_m) ||
        !(p.distance_m > 0)) {
      ThrowBadInput(where + ": distance_m '" + z + "' must be a number > 0");
    }
    out.push_back(p);
  }
  if (out.empty()) ThrowBadInput(path + ": no pairs listed");
  return out;
}

int RunCollect(CollectCommand& f) {
  const std::vector<ListedPair> list = ReadPairList(f.pairs);
  std::vector<range::RangeSample> samples;
  std::printf("%-5s %-40s %10s %12s %8s\n", "line", "left", "actual_cm", "disparity_px", "objects");
  for (const ListedPair& p : list) {
    range::RangeInput in;
    const range::RangeResult r = f.m.Measure(p.left, p.right, false, in);
    // The calibration object: nearest the rig's centre line (mean of the two centroids nearest
    // the image centre), or the largest.
    const double cx = 0.5 * (in.left.cols - 1), cy = 0.5 * (in.left.rows - 1);
    int best = -1;
    double best_v = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < r.objects.size(); ++k) {
      const range::RangedObject& o = r.objects[k];
      if (o.touches_border || o.occluded) continue;
      const Eigen::Vector2d mid = 0.5 * (o.centroid_left + o.centroid_right);
      const double v = f.select == "largest"
                           ? -static_cast<double>(r.left.objects[o.left_index].area_px)
                           : (mid - Eigen::Vector2d(cx, cy)).norm();
      if (v < best_v) {
        best_v = v;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) {
      ThrowBadInput(f.pairs + ":" + std::to_string(p.line) + ": " + p.left +
                    ": no object seen whole in both images");
    }
    samples.push_back({r.objects[best].disparity_px, p.distance_m});
    std::printf("%-5d %-40s %10.2f %12.3f %8zu\n", p.line,
                std::filesystem::path(p.left).filename().string().c_str(), 100 * p.distance_m,
                r.objects[best].disparity_px, r.objects.size());
  }
  io::WriteRangeSamples(f.out, samples);
  std::printf("wrote %zu samples to %s\n", samples.size(), f.out.c_str());
  return kExitOk;
}

}  // namespace

void AddRangeCommand(CLI::App& app, std::function<int()>* run) {
  CLI::App* r = app.add_subcommand("range", "object ranging for pick-and-place (seed 002)");
  r->require_subcommand(1);

  auto cal = std::make_shared<CalibrateCommand>();
  CLI::App* c =
      r->add_subcommand("calibrate", "fit a range curve to (disparity, distance) samples");
  c->add_option("--samples", cal->samples, "CSV: header 'disparity_px,distance_m'")->required();
  c->add_option("--model", cal->model, "inverse, polynomial, power, or auto (best leave-one-out)")
      ->check(CLI::IsMember({"inverse", "polynomial", "power", "auto"}))
      ->capture_default_str();
  c->add_option("--degree", cal->degree, "polynomial degree")->capture_default_str();
  c->add_option("--out", cal->out, "curve.json to write")->required();
  c->callback([cal, run] {
    *run = [cal] { return RunGuarded("range calibrate", [&] { RunCalibrate(*cal); }); };
  });

  auto mea = std::make_shared<MeasureCommand>();
  CLI::App* m = r->add_subcommand("measure", "range the objects of a stereo pair");
  m->add_option("--left", mea->left, "left image")->required();
  m->add_option("--right", mea->right, "right image")->required();
  m->add_option("--out", mea->out, "output folder: objects.json, overlay.png")->required();
  mea->m.Add(*m);
  m->callback([mea, run] {
    *run = [mea] { return RunGuarded("range measure", [&] { RunMeasure(*mea); }); };
  });

  auto col = std::make_shared<CollectCommand>();
  CLI::App* k = r->add_subcommand("collect", "calibration samples from pairs at known distances");
  k->add_option("--pairs", col->pairs,
                "CSV: header 'left,right,distance_m', paths relative to the list")
      ->required();
  k->add_option("--out", col->out, "samples CSV to write")->required();
  k->add_option("--select", col->select,
                "calibration object: central (nearest the rig's centre line) or largest")
      ->check(CLI::IsMember({"central", "largest"}))
      ->capture_default_str();
  col->m.Add(*k);
  k->callback([col, run] {
    *run = [col] { return RunGuarded("range collect", [&] { RunCollect(*col); }); };
  });
}

}  // namespace stereoplanes::cli
