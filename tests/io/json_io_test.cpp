#include "stereoplanes/io/json_io.h"

#include <fstream>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;

PlanarScene Example() {
  PlanarScene s;
  s.calibration.fx = s.calibration.fy = 500;
  s.calibration.cx = 319.5;
  s.calibration.cy = 239.5;
  s.calibration.baseline_m = 0.12;
  s.calibration.width = 640;
  s.calibration.height = 480;
  ScenePlane p;
  p.id = 4;
  p.name = "floor";
  p.plane_class = PlaneClass::kFloor;
  p.plane_in_cam = *Plane::FromNormalOffset({0.01, -1, 0.02}, 0.25);
  p.disparity = *ToDisparityPlane(p.plane_in_cam, s.calibration);
  p.centroid_in_cam = {0.1, 0.25, 2.0};
  p.distance_m = p.centroid_in_cam.norm();
  p.area_m2 = 3.25;
  p.area_px = 12345;
  p.confidence = 0.875;
  p.fit_points = 412;
  p.fit_inliers = 398;
  p.fit_rms_m = 0.0021;
  p.regions = {1, 5, 9};
  p.boundary_px = {{0, 0}, {10, 0}, {10, 10}};
  p.boundary_in_cam = {{0, 0.25, 1}, {1, 0.25, 1}, {1, 0.25, 2}};
  p.holes_px = {{{2, 2}, {4, 2}, {4, 4}}, {{6, 6}, {7, 6}, {7, 7}, {6, 7}}};
  p.holes_in_cam = {{{0.1, 0.25, 1.1}, {0.2, 0.25, 1.1}, {0.2, 0.25, 1.2}},
                    {{0.3, 0.25, 1.3}, {0.4, 0.25, 1.3}, {0.4, 0.25, 1.4}, {0.3, 0.25, 1.4}}};
  s.planes.push_back(p);
  p.holes_px.clear();
  p.holes_in_cam.clear();
  p.id = 7;
  p.name = "wall";
  p.plane_class = PlaneClass::kWall;
  p.plane_in_cam = *Plane::FromNormalOffset({0, 0, -1}, 3);
  p.orientation = OrientationSource::kParallel;
  p.orientation_reference = 4;
  s.planes.push_back(p);
  PlaneRelation r;
  r.plane_a = 4;
  r.plane_b = 7;
  r.shared_boundary_px = 200;
  r.dihedral_deg = 90.5;
  r.transition = TransitionType::kConcave;
  r.line_point_in_cam = {0, 0.25, 3};
  r.line_direction_in_cam = {1, 0, 0};
  s.relations.push_back(r);
  return s;
}

TEST(JsonIo, SceneRoundTripsExactly) {
  TempDir dir;
  const PlanarScene s = Example();
  WriteJson(dir / "planes.json", SceneToJson(s));
  const PlanarScene back = SceneFromJson(ReadJson(dir / "planes.json"), "planes.json");
  ASSERT_EQ(back.planes.size(), 2u);
  const ScenePlane& a = s.planes[0];
  const ScenePlane& b = back.planes[0];
  EXPECT_EQ(b.id, a.id);
  EXPECT_EQ(b.name, a.name);
  EXPECT_EQ(b.plane_class, a.plane_class);
  EXPECT_EQ(b.plane_in_cam.normal, a.plane_in_cam.normal);  // 17 digits: exact
  EXPECT_EQ(b.plane_in_cam.offset_m, a.plane_in_cam.offset_m);
  EXPECT_EQ(b.disparity.c, a.disparity.c);
  EXPECT_EQ(b.regions, a.regions);
  EXPECT_EQ(b.boundary_in_cam, a.boundary_in_cam);
  EXPECT_EQ(b.holes_px, a.holes_px);
  EXPECT_EQ(b.holes_in_cam, a.holes_in_cam);
  EXPECT_TRUE(back.planes[1].holes_px.empty());
  EXPECT_EQ(b.area_px, a.area_px);
  EXPECT_EQ(b.fit_points, 412);
  EXPECT_EQ(b.fit_inliers, 398);
  EXPECT_EQ(b.fit_rms_m, 0.0021);
  EXPECT_EQ(b.orientation, OrientationSource::kMeasured);
  EXPECT_EQ(back.planes[1].orientation, OrientationSource::kParallel);
  EXPECT_EQ(back.planes[1].orientation_reference, 4);
  ASSERT_EQ(back.relations.size(), 1u);
  EXPECT_EQ(back.relations[0].transition, TransitionType::kConcave);
  EXPECT_EQ(back.relations[0].dihedral_deg, 90.5);
  EXPECT_EQ(back.calibration.baseline_m, 0.12);
  // Writing the read scene again gives the same bytes (deterministic output).
  EXPECT_EQ(SceneToJson(back).dump(), SceneToJson(s).dump());
  EXPECT_FALSE(back.ground_in_cam);
  EXPECT_FALSE(SceneToJson(s).contains("ground"));
}

TEST(JsonIo, TheGroundAndWhereItCameFromRoundTrip) {
  PlanarScene s = Example();
  s.ground_in_cam = Plane::FromNormalOffset({0.01, -1, 0.02}, 0.25);
  s.ground_estimated = true;
  nlohmann::json j = SceneToJson(s);
  EXPECT_EQ(j["ground"]["source"], "estimated");
  PlanarScene back = SceneFromJson(j, "planes.json");
  ASSERT_TRUE(back.ground_in_cam);
  EXPECT_EQ(back.ground_in_cam->normal, s.ground_in_cam->normal);
  EXPECT_EQ(back.ground_in_cam->offset_m, s.ground_in_cam->offset_m);
  EXPECT_TRUE(back.ground_estimated);
  s.ground_estimated = false;
  back = SceneFromJson(SceneToJson(s), "planes.json");
  EXPECT_FALSE(back.ground_estimated);
  EXPECT_EQ(SceneToJson(s)["ground"]["source"], "given");
  // A ground of unknown source is refused naming the field (not read as given).
  j["ground"]["source"] = "guessed";
  try {
    SceneFromJson(j, "planes.json");
    FAIL() << "a ground of unknown source was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ground.source"), std::string::npos) << e.what();
  }
  j["ground"]["source"] = "estimated";
  // A ground without a normal is refused naming the field.
  j["ground"].erase("normal_in_cam");
  try {
    SceneFromJson(j, "planes.json");
    FAIL() << "a ground without its normal was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ground.normal_in_cam"), std::string::npos) << e.what();
  }
}

// Every orientation source, `contact` (session 21) included, is written and read back.
TEST(JsonIo, EveryOrientationSourceRoundTrips) {
  for (const OrientationSource o : {OrientationSource::kMeasured, OrientationSource::kParallel,
                                    OrientationSource::kPerpendicular, OrientationSource::kGravity,
                                    OrientationSource::kContact}) {
    PlanarScene scene = Example();
    scene.planes[1].orientation = o;
    const PlanarScene back = SceneFromJson(SceneToJson(scene), "x.json");
    EXPECT_EQ(back.planes[1].orientation, o) << ToString(o);
  }
  EXPECT_STREQ(ToString(OrientationSource::kContact), "contact");
}

// What the planes were measured from is written and read back; a file without it (written before
// the field) reads as unknown, and an unknown value is refused naming the field.
TEST(JsonIo, WhatThePlanesWereMeasuredFromRoundTrips) {
  for (const MeasuredFrom m : {MeasuredFrom::kUnknown, MeasuredFrom::kStereo, MeasuredFrom::kRange,
                               MeasuredFrom::kTruth}) {
    PlanarScene scene = Example();
    scene.measured_from = m;
    const nlohmann::json j = SceneToJson(scene);
    EXPECT_EQ(j["measured_from"], ToString(m));
    EXPECT_EQ(SceneFromJson(j, "x.json").measured_from, m) << ToString(m);
  }
  PlanarScene scene = Example();
  scene.measured_from = MeasuredFrom::kRange;
  nlohmann::json j = SceneToJson(scene);
  j.erase("measured_from");
  EXPECT_EQ(SceneFromJson(j, "x.json").measured_from, MeasuredFrom::kUnknown);
  for (const nlohmann::json& bad : {nlohmann::json("lidar"), nlohmann::json(3)}) {
    j["measured_from"] = bad;
    try {
      SceneFromJson(j, "planes.json");
      FAIL() << "measured_from " << bad.dump() << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("planes.json: measured_from"), std::string::npos)
          << e.what();
    }
  }
}

TEST(JsonIo, RefusesOtherSchemasVersionsAndMissingFields) {
  nlohmann::json j = SceneToJson(Example());
  j["schema"] = "something.else";
  EXPECT_THROW(SceneFromJson(j, "x.json"), Error);
  j = SceneToJson(Example());
  j["version"] = 99;
  EXPECT_THROW(SceneFromJson(j, "x.json"), Error);
  j = SceneToJson(Example());
  j["planes"][1]["orientation"] = "sideways";
  EXPECT_THROW(SceneFromJson(j, "x.json"), Error);
  j = SceneToJson(Example());
  j["planes"][0].erase("normal_in_cam");
  try {
    SceneFromJson(j, "x.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("planes[0].normal_in_cam"), std::string::npos) << e.what();
  }
  j = SceneToJson(Example());
  j["planes"][0]["area_px"] = "many";
  EXPECT_THROW(SceneFromJson(j, "x.json"), Error);
  j = SceneToJson(Example());
  j["planes"][0]["fit"]["inliers"] = 500;  // more inliers than points
  EXPECT_THROW(SceneFromJson(j, "x.json"), Error);
  j = SceneToJson(Example());
  j["planes"][0]["fit"]["rms_m"] = -1;
  EXPECT_THROW(SceneFromJson(j, "x.json"), Error);
  j = SceneToJson(Example());
  j["planes"][0].erase("fit");  // optional: a plane that was not fitted
  EXPECT_EQ(SceneFromJson(j, "x.json").planes[0].fit_points, 0);
  TempDir dir;
  {
    std::ofstream f(dir / "bad.json");
    f << "{\"schema\": ";
  }
  EXPECT_THROW(ReadJson(dir / "bad.json"), Error);
}

}  // namespace
}  // namespace stereoplanes::io
