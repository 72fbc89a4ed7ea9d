#include "stereoplanes/core/scene_geometry.h"

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"

namespace stereoplanes {
namespace {

// A camera at the origin before a wall (z = 3) on a floor (y = 0.25, camera frame y down), with a
// box standing on the floor against the wall: front face z = 2, x in [0.5, 1.5], and its left
// face x = 0.5, z in [2, 3], both up to y = -0.3.
struct Face {
  int id;
  Plane plane;
  std::function<bool(const Eigen::Vector3d&)> inside;
};

PlanarScene MakeScene() {
  PlanarScene s;
  s.calibration.fx = s.calibration.fy = 300;
  s.calibration.cx = 159.5;
  s.calibration.cy = 119.5;
  s.calibration.baseline_m = 0.1;
  const std::vector<Face> faces = {
      {0, *Plane::FromNormalOffset({0, -1, 0}, 0.25), [](const auto& p) { return p.z() <= 3; }},
      {1, *Plane::FromNormalOffset({0, 0, -1}, 3), [](const auto& p) { return p.y() <= 0.25; }},
      {2, *Plane::FromNormalOffset({0, 0, -1}, 2),
       [](const auto& p) { return p.x() >= 0.5 && p.x() <= 1.5 && p.y() >= -0.3; }},
      {3, *Plane::FromNormalOffset({-1, 0, 0}, 0.5),
       [](const auto& p) { return p.z() >= 2 && p.z() <= 3 && p.y() >= -0.3 && p.y() <= 0.25; }},
  };
  s.plane_labels = cv::Mat1i(240, 320, -1);
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      double best = 1e9;
      for (const Face& f : faces) {
        const auto z = f.plane.DepthAtPixel(s.calibration, x, y);
        if (z && *z < best && f.inside(s.calibration.BackProject(x, y, *z))) {
          best = *z;
          s.plane_labels(y, x) = f.id;
        }
      }
    }
  }
  for (const Face& f : faces) {
    ScenePlane p;
    p.id = f.id;
    p.plane_in_cam = f.plane;
    s.planes.push_back(p);
  }
  return s;
}

const PlaneRelation* Find(const PlanarScene& s, int a, int b) {
  for (const auto& r : s.relations) {
    if (r.plane_a == a && r.plane_b == b) return &r;
  }
  return nullptr;
}

TEST(SceneGeometry, ClassesAreasAndTransitions) {
  PlanarScene s = MakeScene();
  DescribeScene(SceneGeometryOptions{}, s);
  EXPECT_EQ(s.planes[0].plane_class, PlaneClass::kFloor);
  EXPECT_EQ(s.planes[1].plane_class, PlaneClass::kWall);
  EXPECT_EQ(s.planes[3].plane_class, PlaneClass::kWall);
  // The box front is x in [0.5, 1.5] by y in [-0.3, 0.25], cut by the image edge at
  // x = (319.5 - 159.5) / 300 * 2 m: 0.5667 m x 0.55 m visible, up to pixel quantisation.
  EXPECT_NEAR(s.planes[2].area_m2, (320.0 / 300.0 - 0.5) * 0.55, 0.01);
  EXPECT_NEAR(s.planes[2].centroid_in_cam.z(), 2.0, 1e-9);
  EXPECT_GE(s.planes[2].boundary_px.size(), 4u);
  for (const auto& q : s.planes[2].boundary_in_cam) EXPECT_NEAR(q.z(), 2.0, 1e-9);

  const PlaneRelation* floor_wall = Find(s, 0, 1);
  ASSERT_NE(floor_wall, nullptr);
  EXPECT_EQ(floor_wall->transition, TransitionType::kConcave);
  EXPECT_NEAR(floor_wall->dihedral_deg, 90, 1e-9);
  EXPECT_NEAR(std::abs(floor_wall->line_direction_in_cam.x()), 1, 1e-12);
  EXPECT_NEAR(floor_wall->line_point_in_cam.y(), 0.25, 1e-12);
  EXPECT_NEAR(floor_wall->line_point_in_cam.z(), 3, 1e-12);

  const PlaneRelation* edge = Find(s, 2, 3);
  ASSERT_NE(edge, nullptr);
  EXPECT_EQ(edge->transition, TransitionType::kConvex);
  EXPECT_NEAR(edge->dihedral_deg, 90, 1e-9);

  const PlaneRelation* step = Find(s, 1, 2);
  ASSERT_NE(step, nullptr);
  EXPECT_EQ(step->transition, TransitionType::kOcclusion);
  EXPECT_NEAR(step->step_m, 1.0, 0.01);

  const PlaneRelation* box_on_floor = Find(s, 0, 2);
  ASSERT_NE(box_on_floor, nullptr);
  EXPECT_EQ(box_on_floor->transition, TransitionType::kConcave);
}

// A wall (z = 3) with a picture on it (z = 2.95, pixels x 100..179, y 80..139) and an 8x8
// speck without a plane: the wall's extent is its boundary less one hole, the picture's outline,
// on the wall's plane; the speck (64 px) is under min_hole_area_px. The picture has no hole.
TEST(SceneGeometry, HolesInAPlaneAreItsPolygonsToo) {
  PlanarScene s;
  s.calibration.fx = s.calibration.fy = 300;
  s.calibration.cx = 159.5;
  s.calibration.cy = 119.5;
  s.calibration.baseline_m = 0.1;
  s.plane_labels = cv::Mat1i(240, 320, 0);
  s.plane_labels(cv::Rect(100, 80, 80, 60)).setTo(1);
  s.plane_labels(cv::Rect(20, 20, 8, 8)).setTo(-1);
  ScenePlane wall, picture;
  wall.id = 0;
  wall.plane_in_cam = *Plane::FromNormalOffset({0, 0, -1}, 3);
  picture.id = 1;
  picture.plane_in_cam = *Plane::FromNormalOffset({0, 0, -1}, 2.95);
  s.planes = {wall, picture};
  DescribeScene(SceneGeometryOptions{}, s);
  const ScenePlane& w = s.planes[0];
  ASSERT_EQ(w.holes_px.size(), 1u);
  ASSERT_EQ(w.holes_in_cam.size(), 1u);
  ASSERT_GE(w.holes_px[0].size(), 4u);
  EXPECT_EQ(w.holes_in_cam[0].size(), w.holes_px[0].size());
  for (const Eigen::Vector2d& q : w.holes_px[0]) {
    // On the picture's outline, to a pixel.
    EXPECT_GE(q.x(), 99);
    EXPECT_LE(q.x(), 180);
    EXPECT_GE(q.y(), 79);
    EXPECT_LE(q.y(), 140);
    EXPECT_TRUE(q.x() <= 100 || q.x() >= 179 || q.y() <= 80 || q.y() >= 139) << q.transpose();
  }
  for (const Eigen::Vector3d& q : w.holes_in_cam[0]) EXPECT_NEAR(q.z(), 3.0, 1e-9);
  EXPECT_TRUE(s.planes[1].holes_px.empty());
  // The wall's area counts its own pixels only: less the picture and the speck.
  EXPECT_EQ(w.area_px, 240 * 320 - 80 * 60 - 64);
  SceneGeometryOptions small;
  small.min_hole_area_px = 10;  // the speck too, the larger hole first
  DescribeScene(small, s);
  ASSERT_EQ(s.planes[0].holes_px.size(), 2u);
  EXPECT_GT(s.planes[0].holes_px[0].size(), 0u);
  for (const Eigen::Vector2d& q : s.planes[0].holes_px[1]) {
    EXPECT_NEAR(q.x(), 23.5, 5);
    EXPECT_NEAR(q.y(), 23.5, 5);
  }
}

TEST(SceneGeometry, ClassifyAndIntersect) {
  const Eigen::Vector3d up(0, -1, 0);
  EXPECT_EQ(ClassifyPlane(*Plane::FromNormalOffset({0, 1, 0}, 2.0), up, 15), PlaneClass::kCeiling);
  EXPECT_EQ(ClassifyPlane(*Plane::FromNormalOffset({0, -1, -1}, 2.0), up, 15),
            PlaneClass::kSlanted);
  EXPECT_FALSE(IntersectPlanes(*Plane::FromNormalOffset({0, 0, -1}, 2.0),
                               *Plane::FromNormalOffset({0, 0, -1}, 3.0)));
}

TEST(SceneGeometry, OptionsCheck) {
  SceneGeometryOptions o;
  EXPECT_NO_THROW(o.Check());
  o.class_tolerance_deg = 60;
  EXPECT_THROW(o.Check(), Error);
  o = SceneGeometryOptions{};
  o.min_hole_area_px = 0;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes
