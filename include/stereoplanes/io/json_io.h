// JSON documents with a versioned schema (docs/SCHEMA.md). Every document carries
// "schema": "<name>" and "version": <int>; readers refuse other names and newer versions.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "stereoplanes/core/calibration.h"
#include "stereoplanes/core/scene.h"

namespace stereoplanes::io {

inline constexpr const char* kSceneSchema = "stereoplanes.scene";
inline constexpr int kSceneSchemaVersion = 1;

nlohmann::json CalibrationToJson(const StereoCalibration& calib);
StereoCalibration CalibrationFromJson(const nlohmann::json& j, const std::string& source);

/// The scene without its label image (that goes to a PNG beside it).
nlohmann::json SceneToJson(const PlanarScene& scene);
/// Throws Error(kBadInput) naming `source` and the field for a wrong schema or a missing field.
PlanarScene SceneFromJson(const nlohmann::json& j, const std::string& source);

/// Parses a JSON file; Error(kBadInput) with the parser's position on a syntax error.
nlohmann::json ReadJson(const std::string& path);
/// Writes `j` indented by 2 atomically.
void WriteJson(const std::string& path, const nlohmann::json& j);

/// Checks "schema" and "version" of a document.
void CheckSchema(const nlohmann::json& j, const std::string& source, const char* schema,
                 int max_version);

}  // namespace stereoplanes::io
