// Files of object ranging (docs/FORMATS.md, docs/SCHEMA.md): calibration samples as CSV, range
// curves and measured objects as versioned JSON.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/range/range.h"

namespace stereoplanes::io {

inline constexpr const char* kRangeCurveSchema = "stereoplanes.range_curve";
inline constexpr const char* kObjectsSchema = "stereoplanes.objects";

/// Samples from CSV text: the header line `disparity_px,distance_m`, then one sample a line;
/// blank lines and lines starting with '#' are skipped. Error(kBadInput) naming
/// `source`:line for anything else.
std::vector<range::RangeSample> ParseRangeSamples(const std::string& text,
                                                  const std::string& source);
std::vector<range::RangeSample> ReadRangeSamples(const std::string& path);
/// Writes the CSV atomically, with 6 decimals.
void WriteRangeSamples(const std::string& path, const std::vector<range::RangeSample>& samples);

nlohmann::json RangeCurveToJson(const range::RangeCurve& curve);
/// Error(kBadInput) naming `source` and the field for a wrong schema or a bad field.
range::RangeCurve RangeCurveFromJson(const nlohmann::json& j, const std::string& source);

/// The measured objects (stereoplanes.objects), with the unmatched objects of both views and the
/// warnings.
nlohmann::json RangeResultToJson(const range::RangeResult& result,
                                 const std::optional<StereoCalibration>& calibration);

}  // namespace stereoplanes::io
