#include "stereoplanes/io/range_io.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/json_io.h"

namespace stereoplanes::io {

using nlohmann::json;

namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool ParseNumber(const std::string& text, double& out) {
  const std::string t = Trim(text);
  if (t.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(t.c_str(), &end);
  return errno == 0 && end == t.c_str() + t.size() && std::isfinite(out);
}

json Vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }

json Opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json ObjectJson(const range::ImageObject& o) {
  return {{"area_px", o.area_px},
          {"box", {o.box.x, o.box.y, o.box.width, o.box.height}},
          {"centroid", Vec(o.centroid)},
          {"mean_bgr", {o.mean_bgr.x(), o.mean_bgr.y(), o.mean_bgr.z()}},
          {"border",
           {{"left", (o.border & range::kBorderLeft) != 0},
            {"top", (o.border & range::kBorderTop) != 0},
            {"right", (o.border & range::kBorderRight) != 0},
            {"bottom", (o.border & range::kBorderBottom) != 0}}}};
}

}  // namespace

std::vector<range::RangeSample> ParseRangeSamples(const std::string& text,
                                                  const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int number = 0;
  bool header = false;
  std::vector<range::RangeSample> out;
  while (std::getline(in, line)) {
    ++number;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = source + ":" + std::to_string(number);
    if (!header) {
      std::string h;
      for (char c : t) {
        if (c != ' ' && c != '\t') h += c;
      }
      if (h != "disparity_px,distance_m") {
        ThrowBadInput(where + ": the header must be 'disparity_px,distance_m'");
      }
      header = true;
      continue;
    }
    const auto comma = t.find(',');
    range::RangeSample s;
    if (comma == std::string::npos || t.find(',', comma + 1) != std::string::npos ||
        !ParseNumber(t.substr(0, comma), s.disparity_px) ||
        !ParseNumber(t.substr(comma + 1), s.distance_m)) {
      ThrowBadInput(where + ": expected two numbers 'disparity_px,distance_m', got '" + t + "'");
    }
    out.push_back(s);
  }
  if (!header) ThrowBadInput(source + ": empty (no 'disparity_px,distance_m' header)");
  return out;
}

std::vector<range::RangeSample> ReadRangeSamples(const std::string& path) {
  return ParseRangeSamples(ReadFile(path), path);
}

void WriteRangeSamples(const std::string& path, const std::vector<range::RangeSample>& samples) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(6);
  o << "disparity_px,distance_m\n";
  for (const auto& s : samples) o << s.disparity_px << "," << s.distance_m << "\n";
  WriteFileAtomically(path, o.str());
}

json RangeCurveToJson(const range::RangeCurve& c) {
  return {{"schema", kRangeCurveSchema},
          {"version", 1},
          {"model", range::ToString(c.model)},
          {"degree", c.degree},
          {"parameters", c.parameters},
          {"centre_px", c.centre_px},
          {"half_range_px", c.half_range_px},
          {"calibrated_disparity_px", {c.min_disparity_px, c.max_disparity_px}},
          {"samples", c.samples},
          {"rms_m", c.rms_m},
          {"max_error_percent", c.max_error_percent},
          {"loo_rms_m", c.loo_rms_m}};
}

range::RangeCurve RangeCurveFromJson(const json& j, const std::string& source) {
  CheckSchema(j, source, kRangeCurveSchema, 1);
  range::RangeCurve c;
  auto number = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_number() || !std::isfinite(j[key].get<double>())) {
      ThrowBadInput(source + ": field '" + key + "' must be a finite number");
    }
    return j[key].get<double>();
  };
  if (!j.contains("model") || !j["model"].is_string()) {
    ThrowBadInput(source + ": field 'model' must be a string");
  }
  try {
    c.model = range::CurveModelFromString(j["model"].get<std::string>());
  } catch (const Error& e) {
    ThrowBadInput(source + ": " + e.what());
  }
  c.degree = static_cast<int>(number("degree"));
  c.centre_px = number("centre_px");
  c.half_range_px = number("half_range_px");
  c.samples = static_cast<int>(number("samples"));
  c.rms_m = number("rms_m");
  c.max_error_percent = number("max_error_percent");
  c.loo_rms_m = j.value("loo_rms_m", 0.0);
  const json& p = j.contains("parameters") ? j["parameters"] : json();
  if (!p.is_array()) ThrowBadInput(source + ": field 'parameters' must be an array");
  for (const json& v : p) {
    if (!v.is_number() || !std::isfinite(v.get<double>())) {
      ThrowBadInput(source + ": field 'parameters' must hold finite numbers");
    }
    c.parameters.push_back(v.get<double>());
  }
  c.Check(source);
  const json& r = j.contains("calibrated_disparity_px") ? j["calibrated_disparity_px"] : json();
  if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number() ||
      !(r[0].get<double>() <= r[1].get<double>())) {
    ThrowBadInput(source + ": field 'calibrated_disparity_px' must be [min, max]");
  }
  c.min_disparity_px = r[0].get<double>();
  c.max_disparity_px = r[1].get<double>();
  return c;
}

json RangeResultToJson(const range::RangeResult& r,
                       const std::optional<StereoCalibration>& calibration) {
  json objects = json::array();
  for (const range::RangedObject& o : r.objects) {
    json pos = nullptr;
    if (o.position_in_cam) {
      pos = {o.position_in_cam->x(), o.position_in_cam->y(), o.position_in_cam->z()};
    }
    objects.push_back({{"id", o.id},
                       {"left", ObjectJson(r.left.objects[o.left_index])},
                       {"right", ObjectJson(r.right.objects[o.right_index])},
                       {"match_score", o.match_score},
                       {"disparity_px", o.disparity_px},
                       {"disparity_sigma_px", o.disparity_sigma_px},
                       {"disparity_centroid_px", o.disparity_centroid_px},
                       {"disparity_mask_px", o.disparity_mask_px},
                       {"edge_rows", o.edge_rows},
                       {"disparity_euclidean_px", o.disparity_euclidean_px},
                       {"row_offset_px", o.row_offset_px},
                       {"visible_centroid_left", Vec(o.visible_centroid_left)},
                       {"visible_fraction", {o.visible_fraction_left, o.visible_fraction_right}},
                       {"touches_border", o.touches_border},
                       {"occluded", o.occluded},
                       {"range_m", Opt(o.range_m)},
                       {"range_sigma_m", Opt(o.range_sigma_m)},
                       {"range_curve_m", Opt(o.range_curve_m)},
                       {"range_curve_sigma_m", Opt(o.range_curve_sigma_m)},
                       {"extrapolated", o.extrapolated},
                       {"range_geometry_m", Opt(o.range_geometry_m)},
                       {"range_geometry_sigma_m", Opt(o.range_geometry_sigma_m)},
                       {"position_in_cam_m", pos}});
  }
  json unmatched_left = json::array(), unmatched_right = json::array();
  for (int i : r.correspondence.unmatched_left) {
    unmatched_left.push_back(ObjectJson(r.left.objects[i]));
  }
  for (int i : r.correspondence.unmatched_right) {
    unmatched_right.push_back(ObjectJson(r.right.objects[i]));
  }
  return {{"schema", kObjectsSchema},
          {"version", 1},
          {"disparity", "sub-pixel silhouette sides, else mutually visible centroids"},
          {"calibration", calibration ? CalibrationToJson(*calibration) : json(nullptr)},
          {"objects", objects},
          {"unmatched_left", unmatched_left},
          {"unmatched_right", unmatched_right},
          {"warnings", r.warnings}};
}

}  // namespace stereoplanes::io
