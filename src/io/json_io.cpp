#include "stereoplanes/io/json_io.h"

#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"

namespace stereoplanes::io {
namespace {

using nlohmann::json;

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json Vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }

// Field access with errors that name the source and the path of the field.
const json& Field(const json& j, const std::string& source, const std::string& where,
                  const char* key) {
  if (!j.is_object() || !j.contains(key)) {
    ThrowBadInput(source + ": missing field '" + where + key + "'");
  }
  return j.at(key);
}

double Number(const json& j, const std::string& source, const std::string& where, const char* key) {
  const json& v = Field(j, source, where, key);
  if (!v.is_number()) ThrowBadInput(source + ": field '" + where + key + "' is not a number");
  return v.get<double>();
}

template <int N>
Eigen::Matrix<double, N, 1> Vector(const json& v, const std::string& source,
                                   const std::string& name) {
  if (!v.is_array() || v.size() != N) {
    ThrowBadInput(source + ": field '" + name + "' must be an array of " + std::to_string(N) +
                  " numbers");
  }
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) {
    if (!v[i].is_number()) ThrowBadInput(source + ": field '" + name + "' has a non-number");
    out[i] = v[i].get<double>();
  }
  return out;
}

}  // namespace

void CheckSchema(const json& j, const std::string& source, const char* schema, int max_version) {
  if (!j.is_object() || !j.contains("schema") || j["schema"] != schema) {
    ThrowBadInput(source + ": not a '" + schema + "' document (field 'schema')");
  }
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() < 1 ||
      j["version"].get<int>() > max_version) {
    ThrowBadInput(source + ": unsupported '" + schema + "' version (this build reads 1.." +
                  std::to_string(max_version) + ")");
  }
}

json CalibrationToJson(const StereoCalibration& c) {
  return {{"fx", c.fx},
          {"fy", c.fy},
          {"cx", c.cx},
          {"cy", c.cy},
          {"baseline_m", c.baseline_m},
          {"doffs_px", c.doffs_px},
          {"width", c.width},
          {"height", c.height},
          {"ndisp", c.ndisp}};
}

StereoCalibration CalibrationFromJson(const json& j, const std::string& source) {
  const std::string w = "calibration.";
  StereoCalibration c;
  c.fx = Number(j, source, w, "fx");
  c.fy = Number(j, source, w, "fy");
  c.cx = Number(j, source, w, "cx");
  c.cy = Number(j, source, w, "cy");
  c.baseline_m = Number(j, source, w, "baseline_m");
  c.doffs_px = j.value("doffs_px", 0.0);
  c.width = j.value("width", 0);
  c.height = j.value("height", 0);
  c.ndisp = j.value("ndisp", 0);
  c.Check(source.c_str());
  return c;
}

json SceneToJson(const PlanarScene& scene) {
  json planes = json::array();
  for (const ScenePlane& p : scene.planes) {
    json bpx = json::array(), b3 = json::array();
    for (const auto& v : p.boundary_px) bpx.push_back(Vec(v));
    for (const auto& v : p.boundary_in_cam) b3.push_back(Vec(v));
    json hpx = json::array(), h3 = json::array();
    for (const auto& hole : p.holes_px) {
      json poly = json::array();
      for (const auto& v : hole) poly.push_back(Vec(v));
      hpx.push_back(std::move(poly));
    }
    for (const auto& hole : p.holes_in_cam) {
      json poly = json::array();
      for (const auto& v : hole) poly.push_back(Vec(v));
      h3.push_back(std::move(poly));
    }
    planes.push_back(
        {{"id", p.id},
         {"name", p.name},
         {"class", ToString(p.plane_class)},
         {"normal_in_cam", Vec(p.plane_in_cam.normal)},
         {"offset_m", p.plane_in_cam.offset_m},
         {"disparity_plane", {{"a", p.disparity.a}, {"b", p.disparity.b}, {"c", p.disparity.c}}},
         {"centroid_in_cam", Vec(p.centroid_in_cam)},
         {"distance_m", p.distance_m},
         {"area_m2", p.area_m2},
         {"area_px", p.area_px},
         {"confidence", p.confidence},
         {"orientation", ToString(p.orientation)},
         {"orientation_reference", p.orientation_reference},
         {"fit",
          {{"points", p.fit_points},
           {"inliers", p.fit_inliers},
           {"rms_m", p.fit_rms_m},
           {"normal_sigma_deg", p.fit_normal_sigma_deg}}},
         {"regions", p.regions},
         {"boundary_px", bpx},
         {"boundary_in_cam", b3},
         {"holes_px", hpx},
         {"holes_in_cam", h3}});
  }
  json relations = json::array();
  for (const PlaneRelation& r : scene.relations) {
    relations.push_back({{"plane_a", r.plane_a},
                         {"plane_b", r.plane_b},
                         {"shared_boundary_px", r.shared_boundary_px},
                         {"dihedral_deg", r.dihedral_deg},
                         {"transition", ToString(r.transition)},
                         {"step_m", r.step_m},
                         {"line_point_in_cam", Vec(r.line_point_in_cam)},
                         {"line_direction_in_cam", Vec(r.line_direction_in_cam)}});
  }
  json out = {{"schema", kSceneSchema},
              {"version", kSceneSchemaVersion},
              {"calibration", CalibrationToJson(scene.calibration)},
              {"up_in_cam", Vec(scene.up_in_cam)},
              {"measured_from", ToString(scene.measured_from)},
              {"planes", planes},
              {"relations", relations}};
  if (scene.ground_in_cam) {
    out["ground"] = {{"normal_in_cam", Vec(scene.ground_in_cam->normal)},
                     {"offset_m", scene.ground_in_cam->offset_m},
                     {"source", scene.ground_estimated ? "estimated" : "given"}};
  }
  return out;
}

static PlanarScene SceneFromJsonUnchecked(const json& j, const std::string& source) {
  CheckSchema(j, source, kSceneSchema, kSceneSchemaVersion);
  PlanarScene scene;
  scene.calibration = CalibrationFromJson(Field(j, source, "", "calibration"), source);
  if (j.contains("up_in_cam")) scene.up_in_cam = Vector<3>(j["up_in_cam"], source, "up_in_cam");
  if (j.contains("measured_from")) {  // optional: files written before 2026-12-24 lack it
    const json& m = j["measured_from"];
    if (!m.is_string()) ThrowBadInput(source + ": measured_from must be a string, not " + m.dump());
    try {
      scene.measured_from = MeasuredFromFromString(m.get<std::string>());
    } catch (const Error& e) {
      ThrowBadInput(source + ": " + e.what());
    }
  }
  if (j.contains("ground")) {
    const json& g = j["ground"];
    const auto n =
        Vector<3>(Field(g, source, "ground.", "normal_in_cam"), source, "ground.normal_in_cam");
    scene.ground_in_cam = Plane::FromNormalOffset(n, Number(g, source, "ground.", "offset_m"));
    if (!scene.ground_in_cam) {
      ThrowBadInput(source + ": ground.normal_in_cam is zero or not finite");
    }
    // Optional; when present, one of the two values the writer gives.
    if (g.contains("source")) {
      const json& from = g["source"];
      if (!from.is_string() || (from != "given" && from != "estimated")) {
        ThrowBadInput(source + ": ground.source must be \"given\" or \"estimated\", not " +
                      from.dump());
      }
      scene.ground_estimated = from == "estimated";
    }
  }
  const json& planes = Field(j, source, "", "planes");
  if (!planes.is_array()) ThrowBadInput(source + ": field 'planes' must be an array");
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const json& pj = planes[i];
    const std::string w = "planes[" + std::to_string(i) + "].";
    ScenePlane p;
    p.id = static_cast<int>(Number(pj, source, w, "id"));
    p.name = pj.value("name", "");
    p.plane_class = PlaneClassFromString(pj.value("class", "unknown"));
    const auto n = Vector<3>(Field(pj, source, w, "normal_in_cam"), source, w + "normal_in_cam");
    const auto plane = Plane::FromNormalOffset(n, Number(pj, source, w, "offset_m"));
    if (!plane) ThrowBadInput(source + ": " + w + "normal_in_cam is zero or not finite");
    p.plane_in_cam = *plane;
    if (pj.contains("disparity_plane")) {
      const json& d = pj["disparity_plane"];
      p.disparity = {Number(d, source, w + "disparity_plane.", "a"),
                     Number(d, source, w + "disparity_plane.", "b"),
                     Number(d, source, w + "disparity_plane.", "c")};
    } else if (const auto dp = ToDisparityPlane(p.plane_in_cam, scene.calibration)) {
      p.disparity = *dp;
    }
    if (pj.contains("centroid_in_cam")) {
      p.centroid_in_cam = Vector<3>(pj["centroid_in_cam"], source, w + "centroid_in_cam");
    }
    p.distance_m = pj.value("distance_m", 0.0);
    p.area_m2 = pj.value("area_m2", 0.0);
    p.area_px = pj.value("area_px", 0);
    p.confidence = pj.value("confidence", 0.0);
    p.orientation = OrientationSourceFromString(pj.value("orientation", "measured"));
    p.orientation_reference = pj.value("orientation_reference", -1);
    if (pj.contains("fit")) {
      const json& f = pj["fit"];
      p.fit_points = static_cast<int>(Number(f, source, w + "fit.", "points"));
      p.fit_inliers = static_cast<int>(Number(f, source, w + "fit.", "inliers"));
      p.fit_rms_m = Number(f, source, w + "fit.", "rms_m");
      p.fit_normal_sigma_deg = f.value("normal_sigma_deg", 0.0);
      if (p.fit_points < 0 || p.fit_inliers < 0 || p.fit_inliers > p.fit_points ||
          !(p.fit_rms_m >= 0) || !(p.fit_normal_sigma_deg >= 0)) {
        ThrowBadInput(source + ": " + w +
                      "fit must have 0 <= inliers <= points, rms_m >= 0 and normal_sigma_deg >= 0");
      }
    }
    p.regions = pj.value("regions", std::vector<int>{});
    for (const auto& v : pj.value("boundary_px", json::array())) {
      p.boundary_px.push_back(Vector<2>(v, source, w + "boundary_px"));
    }
    for (const auto& v : pj.value("boundary_in_cam", json::array())) {
      p.boundary_in_cam.push_back(Vector<3>(v, source, w + "boundary_in_cam"));
    }
    for (const auto& hole : pj.value("holes_px", json::array())) {
      if (!hole.is_array()) ThrowBadInput(source + ": " + w + "holes_px must hold polygons");
      p.holes_px.emplace_back();
      for (const auto& v : hole) p.holes_px.back().push_back(Vector<2>(v, source, w + "holes_px"));
    }
    for (const auto& hole : pj.value("holes_in_cam", json::array())) {
      if (!hole.is_array()) ThrowBadInput(source + ": " + w + "holes_in_cam must hold polygons");
      p.holes_in_cam.emplace_back();
      for (const auto& v : hole) {
        p.holes_in_cam.back().push_back(Vector<3>(v, source, w + "holes_in_cam"));
      }
    }
    scene.planes.push_back(std::move(p));
  }
  for (const auto& rj : j.value("relations", json::array())) {
    PlaneRelation r;
    const std::string w = "relations[].";
    r.plane_a = static_cast<int>(Number(rj, source, w, "plane_a"));
    r.plane_b = static_cast<int>(Number(rj, source, w, "plane_b"));
    r.shared_boundary_px = rj.value("shared_boundary_px", 0);
    r.dihedral_deg = rj.value("dihedral_deg", 0.0);
    r.transition = TransitionTypeFromString(rj.value("transition", "unknown"));
    r.step_m = rj.value("step_m", 0.0);
    if (rj.contains("line_point_in_cam")) {
      r.line_point_in_cam = Vector<3>(rj["line_point_in_cam"], source, w + "line_point_in_cam");
    }
    if (rj.contains("line_direction_in_cam")) {
      r.line_direction_in_cam =
          Vector<3>(rj["line_direction_in_cam"], source, w + "line_direction_in_cam");
    }
    scene.relations.push_back(r);
  }
  return scene;
}

PlanarScene SceneFromJson(const json& j, const std::string& source) {
  try {
    return SceneFromJsonUnchecked(j, source);
  } catch (const json::exception& e) {
    // A field of the wrong type (nlohmann's type_error) is bad input like a missing one.
    ThrowBadInput(source + ": " + e.what());
  }
}

json ReadJson(const std::string& path) {
  const std::string text = ReadFile(path);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    ThrowBadInput(path + ": invalid JSON (" + e.what() + ")");
  }
}

void WriteJson(const std::string& path, const json& j) {
  WriteFileAtomically(path, j.dump(2) + "\n");
}

}  // namespace stereoplanes::io
