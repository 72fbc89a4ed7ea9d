#include "stereoplanes/fit/ground.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"

namespace stereoplanes::fit {
namespace {

StereoCalibration Calib() {
  StereoCalibration c;
  c.fx = c.fy = 500;
  c.cx = 319.5;
  c.cy = 239.5;
  c.baseline_m = 0.12;
  c.width = 640;
  c.height = 480;
  return c;
}

// A camera-frame plane with normal `n` (towards the camera) and offset d, in disparity space.
DisparityPlane Disp(const Eigen::Vector3d& n, double d) {
  return *ToDisparityPlane(*Plane::FromNormalOffset(n, d), Calib());
}

// `count` points of a region on `plane` with 0.1 px noise, inside the image box [x0, x1) x
// [y0, y1); a `outliers` share of them off it by 3-10 px.
std::vector<DisparityPoint> Points(const DisparityPlane& plane, int count, double x0, double x1,
                                   double y0, double y1, double outliers, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(x0, x1), uy(y0, y1), off(3, 10);
  std::normal_distribution<double> noise(0, 0.1);
  std::vector<DisparityPoint> pts;
  for (int i = 0; i < count; ++i) {
    const double x = ux(rng), y = uy(rng);
    const double d = plane.At(x, y) + noise(rng) + (i < outliers * count ? off(rng) : 0.0);
    pts.push_back({x, y, d, 5.0});
  }
  return pts;
}

struct Regions {
  std::vector<std::optional<DisparityPlane>> plane;
  std::vector<std::vector<DisparityPoint>> points;
  std::vector<int> area;
  void Add(const std::vector<DisparityPoint>& pts, int area_px, bool fitted = true) {
    plane.push_back(fitted ? LeastSquaresPlane(pts) : std::nullopt);
    points.push_back(pts);
    area.push_back(area_px);
  }
};

const double kDeg = std::numbers::pi / 180.0;
// The floor 0.3 m below a camera pitched 5 degrees down (up_in_cam = Rx(pitch) (0, -1, 0)).
const Eigen::Vector3d kUp(0, -std::cos(5 * kDeg), -std::sin(5 * kDeg));

// A room's regions: two pieces of floor (one with 10 % outliers), a wall larger than both, a
// smaller table top (also level, 0.1 m below the camera), a ceiling and a region without a plane.
Regions Room() {
  Regions g;
  const DisparityPlane floor = Disp(kUp, 0.3);
  g.Add(Points(floor, 30, 0, 300, 300, 480, 0.0, 1), 40000);
  g.Add(Points(floor, 25, 340, 640, 330, 480, 0.1, 2), 30000);
  g.Add(Points(Disp({0, 0, -1}, 3.0), 40, 0, 640, 0, 250, 0.0, 3), 90000);
  g.Add(Points(Disp(kUp, 0.1), 20, 250, 400, 260, 300, 0.0, 4), 20000);
  g.Add(Points(Disp(-kUp, 2.0), 20, 0, 640, 0, 100, 0.0, 5), 60000);
  g.Add(Points(floor, 2, 300, 340, 400, 480, 0.0, 6), 500, false);
  return g;
}

// A floor of six regions, each of many points with 0.1 px noise: the statistical uncertainty of
// its normal is small, and the regions agree, so the jackknife over them adds nothing much. The
// same floor with each region's points tilted by up to 0.1 degrees (a floor not quite flat, a
// bias of some regions' matches): the refit's residuals stay within its band and its statistical
// uncertainty barely moves, but the jackknife over the regions sees their disagreement.
TEST(Ground, TheNormalsUncertaintyIncludesTheRegionsDisagreement) {
  auto floor_of = [](double tilt_deg) {
    Regions g;
    for (int j = 0; j < 6; ++j) {
      const double t = (j % 3 - 1) * tilt_deg * kDeg;  // -tilt, 0, +tilt about the camera's x
      const Eigen::Vector3d n(0, kUp.y() * std::cos(t) - kUp.z() * std::sin(t),
                              kUp.y() * std::sin(t) + kUp.z() * std::cos(t));
      const double x0 = 100.0 * j + 20;
      g.Add(Points(Disp(n, 0.3), 200, x0, x0 + 90, 300, 480, 0.0, 10 + j), 20000);
    }
    return g;
  };
  const GroundEstimateOptions o;
  const Regions flat = floor_of(0), tilted = floor_of(0.1);
  const auto a =
      EstimateGround(flat.plane, flat.points, flat.area, 640 * 480, Calib(), FitOptions{}, o);
  const auto b =
      EstimateGround(tilted.plane, tilted.points, tilted.area, 640 * 480, Calib(), FitOptions{}, o);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->regions.size(), 6u);
  EXPECT_EQ(b->regions.size(), 6u);
  EXPECT_LT(a->normal_sigma_deg, 0.05);
  EXPECT_LT(a->normal_sigma_deg, 2 * a->statistical_normal_sigma_deg);
  EXPECT_LT(b->statistical_normal_sigma_deg, 0.05);
  EXPECT_GT(b->normal_sigma_deg, 3 * b->statistical_normal_sigma_deg);
  EXPECT_GT(b->normal_sigma_deg, 0.05);
}

TEST(Ground, TheLargestLevelSurfaceBelowTheCameraIsTheGround) {
  const Regions g = Room();
  const auto est = EstimateGround(g.plane, g.points, g.area, 640 * 480, Calib(), FitOptions{},
                                  GroundEstimateOptions{});
  ASSERT_TRUE(est);
  // Not the larger wall, the ceiling or the smaller table top; both floor pieces.
  EXPECT_EQ(est->regions, (std::vector<int>{0, 1}));
  EXPECT_LT(std::acos(std::min(1.0, est->plane_in_cam.normal.dot(kUp))) / kDeg, 0.3);
  EXPECT_NEAR(est->plane_in_cam.offset_m, 0.3, 0.003);
  EXPECT_GE(est->points, 50);
  EXPECT_LT(est->normal_sigma_deg, 0.5);
  // Its disparity form is its camera-frame form.
  const DisparityPlane back = *ToDisparityPlane(est->plane_in_cam, Calib());
  EXPECT_NEAR(back.At(320, 400), est->plane.At(320, 400), 1e-9);
}

TEST(Ground, NoneWithoutALevelSurfaceOfSomeSize) {
  Regions g = Room();
  // Only the wall and the ceiling: none.
  Regions walls;
  walls.Add(g.points[2], g.area[2]);
  walls.Add(g.points[4], g.area[4]);
  EXPECT_FALSE(EstimateGround(walls.plane, walls.points, walls.area, 640 * 480, Calib(),
                              FitOptions{}, GroundEstimateOptions{}));
  // The floor's pieces too small a share of the image: none either (the table top is smaller).
  GroundEstimateOptions o;
  o.min_area_fraction = 0.5;
  EXPECT_FALSE(EstimateGround(g.plane, g.points, g.area, 640 * 480, Calib(), FitOptions{}, o));
  // A floor tilted further from the camera's up than allowed is not the ground.
  o = {};
  o.max_tilt_deg = 4;
  EXPECT_FALSE(EstimateGround(g.plane, g.points, g.area, 640 * 480, Calib(), FitOptions{}, o));
}

TEST(Ground, AFloorSeenAlongOneEdgeIsNotTrusted) {
  // The floor's points along its far edge (a band 2 px high, with 0.1 px noise) fix its tilt
  // about that edge poorly.
  const DisparityPlane floor = Disp(kUp, 0.3);
  Regions g;
  std::vector<DisparityPoint> edge;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.1);
  for (int i = 0; i < 40; ++i) {
    const double x = 10.0 + 15 * i, y = 299.0 + (i % 3);
    edge.push_back({x, y, floor.At(x, y) + noise(rng), 5.0});
  }
  g.plane.push_back(floor);  // as if its fit had found the truth
  g.points.push_back(edge);
  g.area.push_back(100000);
  EXPECT_FALSE(EstimateGround(g.plane, g.points, g.area, 640 * 480, Calib(), FitOptions{},
                              GroundEstimateOptions{}));
  // It is the normal's uncertainty that refuses it: allowed any, the fit stands.
  GroundEstimateOptions any;
  any.max_normal_sigma_deg = 90;
  const auto est = EstimateGround(g.plane, g.points, g.area, 640 * 480, Calib(), FitOptions{}, any);
  ASSERT_TRUE(est);
  EXPECT_GT(est->normal_sigma_deg, 0.25);
}

TEST(Ground, OptionsAreChecked) {
  const Regions g = Room();
  GroundEstimateOptions o;
  o.max_tilt_deg = 90;
  EXPECT_THROW(EstimateGround(g.plane, g.points, g.area, 640 * 480, Calib(), FitOptions{}, o),
               Error);
  o = {};
  o.min_area_fraction = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_points = 2;
  EXPECT_THROW(o.Check(), Error);
  std::vector<int> short_area(g.area.begin(), g.area.end() - 1);
  EXPECT_THROW(EstimateGround(g.plane, g.points, short_area, 640 * 480, Calib(), FitOptions{},
                              GroundEstimateOptions{}),
               Error);
}

// The ground check (CheckGroundRegions) on a 200 x 120 label image: the ground g(x, y) = 0.1 y
// everywhere but the regions drawn on it; a box face in front of it at 30 px.
struct CheckScene {
  Segmentation seg;
  DisparityPlane ground{0, 0.1, 0};
  DisparityPlane face{0, 0, 30};
  std::vector<bool> is_ground;
  std::vector<std::optional<DisparityPlane>> plane;
  std::vector<std::vector<DisparityPoint>> points;
  // `colours` (B, G, R), when given, paints the ground (the first) and then each box.
  explicit CheckScene(const std::vector<cv::Rect>& boxes,
                      const std::vector<cv::Vec3b>& colours = {}) {
    cv::Mat1i labels(120, 200, 0);
    for (std::size_t k = 0; k < boxes.size(); ++k) labels(boxes[k]).setTo(static_cast<int>(k + 1));
    cv::Mat3b image;
    if (!colours.empty()) {
      image.create(labels.size());
      for (int y = 0; y < labels.rows; ++y) {
        for (int x = 0; x < labels.cols; ++x) image(y, x) = colours.at(labels(y, x));
      }
    }
    seg = BuildSegmentation(labels, image);
    const std::size_t n = seg.regions.size();
    is_ground.assign(n, true);
    plane.assign(n, std::nullopt);
    points.assign(n, {});
  }
  // Points every 3 px along the segment (x0, y0) - (x1, y1) of region r at `d`'s disparity.
  void Edge(int r, double x0, double y0, double x1, double y1, const DisparityPlane& d) {
    const int steps = static_cast<int>(std::hypot(x1 - x0, y1 - y0) / 3);
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / std::max(steps, 1);
      const double x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
      points[r].push_back({x, y, d.At(x, y), 5.0});
    }
  }
  GroundCheck Run(const GroundCheckOptions& o = {}) const {
    return CheckGroundRegions(points, seg, is_ground, ground, plane, FitOptions{}, o);
  }
};

TEST(GroundCheck, AFaceSeenAllRoundInFrontOfTheGroundIsNotGround) {
  CheckScene s({cv::Rect(40, 40, 40, 30)});
  // Its four edges at the face's disparity; its bottom edge, a contact, on the ground too.
  s.Edge(1, 40, 40, 40, 69, s.face);
  s.Edge(1, 79, 40, 79, 69, s.face);
  s.Edge(1, 40, 40, 79, 40, s.face);
  // The table's own points (its other edges) agree with it.
  s.Edge(0, 5, 100, 195, 110, s.ground);
  ASSERT_TRUE(GroundRegionsInDoubt(s.points, s.is_ground, s.ground, {})[1]);
  const GroundCheck c = s.Run();
  EXPECT_TRUE(c.contradicted[1]);
  EXPECT_EQ(c.agreeing[1], 0);
  EXPECT_GE(c.contradicting[1], 30);
  EXPECT_FALSE(c.contradicted[0]);
  EXPECT_GT(c.agreeing[0], 30);
  // Nothing in front of the ground: no doubt, no check.
  CheckScene flat({cv::Rect(40, 40, 40, 30)});
  flat.Edge(1, 40, 40, 40, 69, flat.ground);
  flat.Edge(1, 79, 40, 79, 69, flat.ground);
  EXPECT_FALSE(GroundRegionsInDoubt(flat.points, flat.is_ground, flat.ground, {})[1]);
  EXPECT_FALSE(flat.Run().contradicted[1]);
}

TEST(GroundCheck, AnOccludersEdgeExplainedByItsPlaneLeavesTheFloorGround) {
  // Region 1 a floor strip beside region 2, a table leg in front of it, not ground: the strip's
  // points along the leg carry the leg's disparity.
  CheckScene s({cv::Rect(20, 20, 60, 80), cv::Rect(80, 20, 10, 80)});
  s.is_ground[2] = false;
  s.Edge(1, 79, 20, 79, 99, s.face);
  s.Edge(1, 77, 21, 77, 98, s.face);  // two columns: a plane, not just a line, holds them
  s.Edge(2, 80, 20, 80, 99, s.face);
  s.Edge(2, 89, 20, 89, 99, s.face);
  s.plane[2] = s.face;
  EXPECT_FALSE(s.Run().contradicted[1]);
  // Without the leg's plane nothing explains them, and the strip, with no point on the ground,
  // is not ground.
  s.plane[2].reset();
  EXPECT_TRUE(s.Run().contradicted[1]);
  // Labelled ground, the leg explains nothing either.
  s.plane[2] = s.face;
  s.is_ground[2] = true;
  EXPECT_TRUE(s.Run().contradicted[1]);
}

TEST(GroundCheck, ABandOfAFaceWhosePlaneExplainsItAllRoundIsNotGround) {
  // Shading splits a uniform box face into bands: region 1, not ground, with the face's plane,
  // round region 2, a band labelled ground. Every point of the band in front of the ground lies
  // on the face's plane beside region 1: none contradicts the ground on its own, but region 1's
  // plane holds them all round the band.
  CheckScene s({cv::Rect(30, 30, 60, 40), cv::Rect(40, 45, 40, 6)});
  ASSERT_EQ(s.seg.labels(47, 60), 2);
  s.is_ground[1] = false;
  s.plane[1] = s.face;
  s.Edge(2, 40, 45, 79, 45, s.face);
  s.Edge(2, 40, 50, 79, 50, s.face);
  s.Edge(2, 40, 46, 40, 49, s.face);
  s.Edge(2, 79, 46, 79, 49, s.face);
  const GroundCheck c = s.Run();
  EXPECT_EQ(c.contradicting[2], 0);  // all explained by the face's other band
  EXPECT_TRUE(c.contradicted[2]);
}

TEST(GroundCheck, AFrontWhoseConvexEdgesItsNeighboursExplainIsNotGround) {
  // A box front on a table (region 1, labelled ground), its top (region 3) and right side
  // (region 2) beside it, not ground, with their planes; the front's plane leans back (the arm
  // camera looks down on it) and meets theirs along its top and right edges, whose points those
  // planes explain. Only five points on its left edge, beside the table, nothing explains: too
  // few to stand on, and each neighbour's plane holds its own edge only.
  CheckScene s({cv::Rect(40, 40, 40, 30), cv::Rect(80, 40, 10, 30), cv::Rect(40, 30, 50, 10)});
  ASSERT_EQ(s.seg.labels(50, 60), 1);
  ASSERT_EQ(s.seg.labels(50, 85), 2);
  ASSERT_EQ(s.seg.labels(35, 60), 3);
  const DisparityPlane front{0, -0.1, 36};                      // 32 at its top, 29.1 at its bottom
  const DisparityPlane side{0.5, -0.1, 36 - 0.5 * 79};          // through its right edge (x = 79)
  const DisparityPlane top{0, -0.3, 36 - 0.1 * 40 + 0.3 * 40};  // through its top edge (y = 40)
  s.is_ground[2] = s.is_ground[3] = false;
  s.plane[2] = side;
  s.plane[3] = top;
  s.Edge(1, 79, 40, 79, 69, front);
  s.Edge(1, 41, 40, 78, 40, front);
  s.Edge(1, 40, 57, 40, 69, front);
  const GroundCheck c = s.Run();
  EXPECT_EQ(c.contradicting[1], 5);
  EXPECT_TRUE(c.contradicted[1]);
  GroundCheckOptions neighbours_only;
  neighbours_only.fit_with_explained = false;
  EXPECT_FALSE(s.Run(neighbours_only).contradicted[1]);
  // Without the left edge's points every point in front is explained, as for background seen
  // past occluders: it stays ground.
  CheckScene past({cv::Rect(40, 40, 40, 30), cv::Rect(80, 40, 10, 30), cv::Rect(40, 30, 50, 10)});
  past.is_ground[2] = past.is_ground[3] = false;
  past.plane[2] = side;
  past.plane[3] = top;
  past.Edge(1, 79, 40, 79, 69, front);
  past.Edge(1, 41, 40, 78, 40, front);
  const GroundCheck p = past.Run();
  EXPECT_EQ(p.contradicting[1], 0);
  EXPECT_FALSE(p.contradicted[1]);
}

TEST(GroundCheck, AFaceOfTheColourOfTheNeighboursThatExplainItsEdgesIsNotGround) {
  // The box of the previous test, its front (region 1) labelled ground, with no point of its own
  // that nothing explains: its left edge is cut by the image border. Every point in front lies
  // on its side's or its top's plane, as for background seen past them, but it has their
  // colour (one red under three lights), not the table's (orange).
  const std::vector<cv::Rect> boxes = {cv::Rect(40, 40, 40, 30), cv::Rect(80, 40, 10, 30),
                                       cv::Rect(40, 30, 50, 10)};
  const cv::Vec3b table(60, 120, 200), front(18, 18, 89), side(21, 21, 104), top(48, 48, 238);
  const DisparityPlane front_plane{0, -0.1, 36};
  auto scene = [&](const cv::Vec3b& front_colour, const cv::Vec3b& side_colour) {
    CheckScene s(boxes, {table, front_colour, side_colour, top});
    s.is_ground[2] = s.is_ground[3] = false;
    s.plane[2] = DisparityPlane{0.5, -0.1, 36 - 0.5 * 79};
    s.plane[3] = DisparityPlane{0, -0.3, 36 - 0.1 * 40 + 0.3 * 40};
    s.Edge(1, 79, 40, 79, 69, front_plane);
    s.Edge(1, 41, 40, 78, 40, front_plane);
    s.Edge(0, 5, 100, 195, 110, s.ground);
    return s;
  };
  const CheckScene red = scene(front, side);
  const GroundCheck c = red.Run();
  EXPECT_EQ(c.contradicting[1], 0);
  EXPECT_TRUE(c.contradicted[1]);
  EXPECT_FALSE(c.contradicted[0]);
  GroundCheckOptions off;
  off.explainer_max_chroma = 0;
  EXPECT_FALSE(red.Run(off).contradicted[1]);
  // Of the table's colour, a shade darker: the table seen past the box. It stays ground.
  EXPECT_FALSE(scene(cv::Vec3b(30, 60, 100), side).Run().contradicted[1]);
  // A box of the table's colour says nothing: the front stays ground, as before.
  const cv::Vec3b dark_table(30, 60, 100);
  EXPECT_FALSE(scene(dark_table, dark_table).Run().contradicted[1]);
}

TEST(GroundCheck, TheGroundsColourIsTheLargestGroundRegions) {
  // The table (region 0, orange, the largest), a dark shade of it (region 1), a red face
  // (region 2), and a red face not labelled ground (region 3).
  const CheckScene s(
      {cv::Rect(10, 10, 30, 30), cv::Rect(50, 10, 40, 40), cv::Rect(100, 10, 50, 50)},
      {cv::Vec3b(60, 120, 200), cv::Vec3b(30, 60, 100), cv::Vec3b(18, 18, 89),
       cv::Vec3b(21, 21, 104)});
  std::vector<bool> ground = {true, true, true, false};
  const int largest = LargestGroundRegion(s.seg, ground);
  EXPECT_EQ(largest, 0);
  const GroundCheckOptions o;
  EXPECT_FALSE(OffGroundColour(s.seg, 0, largest, o));  // the ground itself
  EXPECT_FALSE(OffGroundColour(s.seg, 1, largest, o));  // in shadow
  EXPECT_TRUE(OffGroundColour(s.seg, 2, largest, o));
  EXPECT_NEAR(ChromaticityL1(s.seg, 2, 3), 0.0, 0.01);
  EXPECT_GT(ChromaticityL1(s.seg, 0, 2), 0.3);
  // Without ground regions there is no ground colour to differ from.
  ground.assign(4, false);
  EXPECT_EQ(LargestGroundRegion(s.seg, ground), -1);
  EXPECT_FALSE(OffGroundColour(s.seg, 2, -1, o));
}

TEST(GroundCheck, EdgesInACornerOfAFloorSeenOnItsOwnEdgesLeaveItGround) {
  // A textureless floor: 6 points of its own on the ground (its crease with a wall), and 14
  // along one edge of an object whose plane is off, which nothing explains. The contradicting
  // points lie along a line in a corner of the region: it stays ground.
  CheckScene s({cv::Rect(0, 40, 200, 80)});
  s.Edge(1, 100, 41, 115, 41, s.ground);
  s.Edge(1, 10, 60, 10, 78, s.face);
  s.Edge(1, 12, 61, 12, 79, s.face);
  ASSERT_EQ(s.points[1].size(), 6u + 14u);
  const GroundCheck c = s.Run();
  EXPECT_EQ(c.agreeing[1], 6);
  EXPECT_EQ(c.contradicting[1], 14);
  EXPECT_FALSE(c.contradicted[1]);
  GroundCheckOptions anywhere;  // without the coverage rule they would decide
  anywhere.min_coverage = 0;
  EXPECT_TRUE(s.Run(anywhere).contradicted[1]);
  // The same points round the whole region: it is a surface in front of the ground.
  CheckScene all({cv::Rect(0, 40, 200, 80)});
  all.Edge(1, 100, 41, 115, 41, all.ground);
  all.Edge(1, 0, 40, 0, 119, all.face);
  all.Edge(1, 199, 40, 199, 119, all.face);
  all.Edge(1, 0, 40, 199, 40, all.face);
  all.Edge(1, 0, 119, 199, 119, all.face);
  EXPECT_TRUE(all.Run().contradicted[1]);
}

TEST(GroundCheck, OptionsAreChecked) {
  GroundCheckOptions o;
  o.Check();
  o.front_px = 0.5;  // below agree_px
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_points = 2;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_share = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_texture = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.explainer_max_chroma = -0.1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.ground_min_chroma = std::nan("");
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_texture_off_colour = -1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes::fit
