#include "stereoplanes/mapping/map.h"

#include <algorithm>
#include <map>
#include <numbers>
#include <set>

#include <gtest/gtest.h>

#include "registration/block_views.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/core/scene_geometry.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/synth/synth.h"
#include "test_util.h"

namespace stereoplanes::mapping {
namespace {

// Six frames of a room (5 cm forward, 0.5 deg of yaw a frame), planes from each frame's depth:
// the chained trajectory follows the true one, and a plane seen in every frame (the floor, the
// far wall) ends as one plane of the map, not six.
TEST(Map, ChainsTheFramesAndMergesPlanesSeenAgain) {
  synth::SynthOptions so;
  so.width = 320;
  so.height = 240;
  so.fx = 250;
  so.supersample = 2;
  so.frames = 6;
  const synth::SynthScene scene = synth::MakeScene(so);
  std::vector<registration::View> views;
  std::vector<synth::RenderedFrame> frames;
  for (int k = 0; k < so.frames; ++k) {
    frames.push_back(synth::RenderFrame(scene, k));
    const synth::RenderedFrame& f = frames.back();
    patches::PatchesInput in{f.left, f.depth_m, f.scene.calibration, std::nullopt};
    for (const auto& p : f.scene.planes) {
      if (p.name == "floor") in.ground_in_cam = p.plane_in_cam;
    }
    const patches::PatchesResult r = patches::EstimatePatches(in, patches::PatchesOptions{});
    registration::View v;
    v.scene = r.scene;
    v.image = f.left;
    v.depth_m = f.depth_m;
    v.ground_in_cam = in.ground_in_cam;
    views.push_back(std::move(v));
  }
  const MapResult m = BuildMap(views, MapOptions{});
  ASSERT_EQ(m.world_from_cam.size(), 6u);
  for (int k = 0; k < so.frames; ++k) {
    ASSERT_TRUE(m.registered[k]) << k << ": " << m.failures[k];
    const Pose truth = frames[0].world_from_cam.Inverse() * frames[k].world_from_cam;
    const Pose delta = truth.Inverse() * m.world_from_cam[k];
    EXPECT_LT(delta.translation.norm(), 0.01) << k;
    EXPECT_LT(delta.RotationAngleDeg(), 0.3) << k;
  }
  EXPECT_TRUE(m.world_from_cam[0].IsApprox(Pose::Identity(), 0, 0));
  // Which ground-truth plane each map plane observed (majority of its pixels, all frames).
  std::map<std::string, std::vector<int>> map_planes_of;
  for (const MapPlane& p : m.planes) {
    std::map<int, long> votes;
    for (const Observation& ob : p.observations) {
      const cv::Mat1i& est = views[ob.frame].scene.plane_labels;
      const cv::Mat1i& gt = frames[ob.frame].scene.plane_labels;
      for (int i = 0; i < static_cast<int>(est.total()); ++i) {
        if (est(i) == ob.plane_id) ++votes[gt(i)];
      }
    }
    int best = -1;
    long n = 0;
    for (const auto& [id, c] : votes) {
      if (c > n) n = c, best = id;
    }
    const ScenePlane* g = frames[0].scene.FindPlane(best);
    if (g) map_planes_of[g->name].push_back(p.id);
  }
  for (const char* name : {"floor", "wall_north", "ceiling"}) {
    ASSERT_EQ(map_planes_of[name].size(), 1u) << name;
    const MapPlane& p = m.planes[map_planes_of[name].front()];
    // Seen in every frame (a wall cut by a door is two patches a frame, both merged).
    std::set<int> seen;
    for (const Observation& ob : p.observations) seen.insert(ob.frame);
    EXPECT_EQ(seen.size(), 6u) << name;
  }
  const ScenePlane* floor = nullptr;
  for (const auto& p : frames[0].scene.planes) {
    if (p.name == "floor") floor = &p;
  }
  ASSERT_NE(floor, nullptr);
  const MapPlane& mf = m.planes[map_planes_of["floor"].front()];
  EXPECT_LT(mf.plane_in_world.AngleToDeg(floor->plane_in_cam), 0.1);
  EXPECT_NEAR(mf.plane_in_world.offset_m, floor->plane_in_cam.offset_m, 0.005);
  EXPECT_GT(mf.area_m2, 1.0);
  EXPECT_GE(mf.hull_in_world.size(), 3u);
  // The map plane passes through its observations' weighted centroid, which lies among the
  // frames' floor patch centroids (within their spread).
  EXPECT_NEAR(mf.plane_in_world.SignedDistance(mf.centroid_in_world), 0.0, 1e-9);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const Observation& ob : mf.observations) {
    const Eigen::Vector3d c =
        m.world_from_cam[ob.frame] * views[ob.frame].scene.FindPlane(ob.plane_id)->centroid_in_cam;
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(mf.centroid_in_world[k], lo[k] - 0.01) << k;
    EXPECT_LE(mf.centroid_in_world[k], hi[k] + 0.01) << k;
  }
}

// A corridor walked at a constant step (5 cm forward, 1 cm sideways, 0.5 deg of yaw): its end
// wall is seen in frames 0 and 1 only (beyond a range sensor's reach later). From frame 2 the
// walls and the floor leave the motion along the corridor free: the map takes it from the
// velocity of the step before and says so; the poses follow the true ones (and with the end wall
// never seen, the camera is taken at rest along the corridor). Without the velocity
// prior those frames do not register.
TEST(Map, AMotionFreeAlongTheCorridorTakesThatComponentFromTheVelocity) {
  using stereoplanes::testing::BlockView;
  using stereoplanes::testing::CorridorBlocks;
  using stereoplanes::testing::CorridorPlanes;
  using stereoplanes::testing::Moved;
  const Pose step = Pose::FromRotationTranslation(
      Eigen::AngleAxisd(0.5 * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix(),
      Eigen::Vector3d(-0.01, 0, -0.05));
  std::vector<registration::View> views;
  std::vector<Pose> cam_from_first;  // the truth
  Pose pose = Pose::Identity();
  for (int k = 0; k < 4; ++k) {
    cv::Mat1i labels = CorridorBlocks(false);
    if (k >= 2) labels.setTo(-1, labels == 1);  // the end wall, out of range
    registration::View v = BlockView(labels, Moved(CorridorPlanes(1.0), pose));
    for (const ScenePlane& p : v.scene.planes) {
      if (p.id == 2) v.ground_in_cam = p.plane_in_cam;
    }
    views.push_back(std::move(v));
    cam_from_first.push_back(pose);
    pose = step * pose;
  }
  MapOptions o;
  o.registration.point_refine_iterations = 0;  // the planes' motion, then the velocity
  const MapResult m = BuildMap(views, o);
  ASSERT_EQ(m.from_velocity.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(m.registered[k]) << k << ": " << m.failures[k];
    EXPECT_EQ(m.from_velocity[k], k >= 2) << k;
    const Pose delta = cam_from_first[k] * m.world_from_cam[k];  // identity when right
    EXPECT_LT(delta.translation.norm(), 0.002) << k;
    EXPECT_LT(delta.RotationAngleDeg(), 0.05) << k;
  }
  for (const MapPlane& p : m.planes) {
    for (const Observation& ob : p.observations) {
      EXPECT_LT(ob.frame, 2) << "a frame placed by the velocity adds no planes";
    }
  }
  MapOptions off = o;
  off.free_motion_from_velocity = false;
  const MapResult n = BuildMap(views, off);
  EXPECT_TRUE(n.registered[1]);
  EXPECT_FALSE(n.registered[2]);
  EXPECT_FALSE(n.registered[3]);
  EXPECT_NE(n.failures[2].find("unconstrained"), std::string::npos) << n.failures[2];
  // With the end wall never seen there is no measured step: the camera is taken at rest along
  // the corridor, while its yaw and its sideways motion are measured.
  std::vector<registration::View> blind = views;
  for (registration::View& v : blind) {
    v.scene.plane_labels.setTo(-1, v.scene.plane_labels == 1);
    std::erase_if(v.scene.planes, [](const ScenePlane& p) { return p.id == 1; });
  }
  const MapResult b = BuildMap(blind, o);
  for (int k = 1; k < 4; ++k) {
    ASSERT_TRUE(b.registered[k]) << k << ": " << b.failures[k];
    EXPECT_TRUE(b.from_velocity[k]) << k;
    const Eigen::Vector3d truth = cam_from_first[k].Inverse().translation;
    const Eigen::Vector3d est = b.world_from_cam[k].translation;
    EXPECT_NEAR(est.x(), truth.x(), 0.002) << k;
    EXPECT_NEAR(est.z(), 0.0, 0.001) << k << ": at rest along the corridor";
    EXPECT_LT((cam_from_first[k] * b.world_from_cam[k]).RotationAngleDeg(), 0.05) << k;
  }
}

TEST(Map, AFrameThatDoesNotRegisterKeepsThePreviousPose) {
  // Two identical corridor views of parallel walls: the second cannot be registered.
  registration::View v;
  v.scene.calibration = stereoplanes::testing::SmallCalibration();
  v.scene.plane_labels = cv::Mat1i(240, 320, -1);
  v.scene.plane_labels(cv::Rect(0, 0, 110, 240)).setTo(0);
  v.scene.plane_labels(cv::Rect(210, 0, 110, 240)).setTo(1);
  for (int id : {0, 1}) {
    ScenePlane p;
    p.id = id;
    p.plane_in_cam.normal = Eigen::Vector3d(id == 0 ? 1 : -1, 0, 0);
    p.plane_in_cam.offset_m = 1;
    p.centroid_in_cam = Eigen::Vector3d(id == 0 ? -1 : 1, 0, 4);
    p.area_px = 110 * 240;
    v.scene.planes.push_back(p);
  }
  const MapResult m = BuildMap({v, v}, MapOptions{});
  ASSERT_EQ(m.registered.size(), 2u);
  EXPECT_FALSE(m.registered[1]);
  EXPECT_FALSE(m.failures[1].empty());
  EXPECT_TRUE(m.world_from_cam[1].IsApprox(m.world_from_cam[0], 0, 0));
  EXPECT_EQ(m.planes.size(), 2u) << "the unregistered frame adds nothing";
  MapOptions bad;
  bad.merge_angle_deg = 0;
  EXPECT_THROW(BuildMap({v}, bad), Error);
}

// The ground is one plane: a floor seen near and, beyond a box, far (6 m apart, far beyond
// merge_gap_m) ends as one map plane when it is the view's ground, as two when no ground is known.
TEST(Map, PiecesOfTheGroundAreOneMapPlane) {
  cv::Mat1i labels(240, 320, -1);
  labels(cv::Rect(0, 125, 320, 10)).setTo(0);  // far floor, 8-23 m
  labels(cv::Rect(0, 135, 320, 65)).setTo(1);  // a box's front, 2.5 m
  labels(cv::Rect(0, 200, 320, 40)).setTo(2);  // near floor, 1.0-1.6 m
  const Plane floor{{0, -1, 0}, 0.5};
  registration::View v =
      stereoplanes::testing::BlockView(labels, {floor, Plane{{0, 0, -1}, 2.5}, floor});
  DescribeScene(SceneGeometryOptions{}, v.scene);
  ASSERT_EQ(v.scene.planes.size(), 3u);
  auto floors = [](const MapResult& m) {
    int n = 0;
    for (const MapPlane& p : m.planes) n += p.plane_in_world.AngleToDeg(Plane{{0, -1, 0}, 0.5}) < 1;
    return n;
  };
  const MapResult apart = BuildMap({v}, MapOptions{});
  EXPECT_EQ(floors(apart), 2);
  v.ground_in_cam = floor;
  const MapResult one = BuildMap({v}, MapOptions{});
  ASSERT_EQ(floors(one), 1);
  for (const MapPlane& p : one.planes) {
    if (p.plane_in_world.AngleToDeg(floor) < 1) {
      EXPECT_TRUE(p.ground);
      EXPECT_EQ(p.observations.size(), 2u);
    } else {
      EXPECT_FALSE(p.ground);
    }
  }
  // A plane off the ground by more than the tolerance is not the ground.
  v.ground_in_cam = Plane{{0, -1, 0}, 0.51};
  EXPECT_EQ(floors(BuildMap({v}, MapOptions{})), 2);
}

// Map planes of a one-frame map whose normal is within 1 degree of n.
int CountFacing(const MapResult& m, const Eigen::Vector3d& n) {
  int count = 0;
  for (const MapPlane& p : m.planes) {
    count += p.plane_in_world.normal.dot(n) > std::cos(1 * std::numbers::pi / 180);
  }
  return count;
}

// Two patches of one wall 5 cm apart in depth, each fitted on range points as scattered as a
// structured-light sensor's at that depth (RMS 1.2 mm + 1.9 mm (z - 0.4 m)^2, 6 cm at 6 m): from
// 6 m that is within the 1 % of depth a far wall's estimate may be off (one map plane), from
// 1.5 m it is not (two); with merge_offset_share 0 the far ones stay two as well.
TEST(Map, TheOffsetToleranceGrowsWithTheDistanceThePlanesWereSeenFrom) {
  cv::Mat1i labels(240, 320, -1);
  labels(cv::Rect(0, 0, 160, 240)).setTo(0);
  labels(cv::Rect(160, 0, 160, 240)).setTo(1);
  const Eigen::Vector3d n(0, 0, -1);
  for (const double z : {6.0, 1.5}) {
    registration::View v =
        stereoplanes::testing::BlockView(labels, {Plane{n, z}, Plane{n, z + 0.05}});
    DescribeScene(SceneGeometryOptions{}, v.scene);
    ASSERT_EQ(v.scene.planes.size(), 2u);
    for (ScenePlane& p : v.scene.planes) {
      p.fit_points = p.fit_inliers = p.area_px;
      p.fit_rms_m = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
    }
    const MapResult m = BuildMap({v}, MapOptions{});
    EXPECT_EQ(CountFacing(m, n), z > 5 ? 1 : 2) << z;
    MapOptions fixed;
    fixed.merge_offset_share = 0;
    EXPECT_EQ(CountFacing(BuildMap({v}, fixed), n), 2) << z;
  }
}

// Three frames of a corridor (at rest) whose right wall has a door 3 cm proud of it, planes
// from a perfect range sensor: the door is within the merge tolerances of the wall (4 cm), but
// every frame sees both, 3 cm apart, as two surfaces, so the door is its own map plane with its
// three observations. With distinct_offset_m < 0 it becomes part of the wall's map plane. With
// fits of 3 mm RMS (a structured-light sensor's scatter 1.3 m away) it is two as well, with
// 2 cm RMS (fits whose offsets the frame does not know to 3 cm) one.
TEST(Map, ADoorProudOfItsWallIsItsOwnMapPlane) {
  using stereoplanes::testing::BlockView;
  using stereoplanes::testing::CorridorBlocks;
  using stereoplanes::testing::CorridorPlanes;
  const Eigen::Vector3d n(-1, 0, 0);
  const auto views = [](double rms) {
    std::vector<registration::View> out;
    for (int k = 0; k < 3; ++k) {
      registration::View v = BlockView(CorridorBlocks(true), CorridorPlanes(0.97));
      DescribeScene(SceneGeometryOptions{}, v.scene);
      for (ScenePlane& p : v.scene.planes) {
        p.fit_points = p.fit_inliers = p.area_px;
        p.fit_rms_m = rms;
      }
      out.push_back(std::move(v));
    }
    return out;
  };
  const MapResult m = BuildMap(views(0), MapOptions{});
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(m.registered[k]) << k << ": " << m.failures[k];
  ASSERT_EQ(CountFacing(m, n), 2);
  int doors = 0;
  for (const MapPlane& p : m.planes) {
    if (p.plane_in_world.normal.dot(n) < 0.99 || std::abs(p.plane_in_world.offset_m - 0.97) > 1e-6)
      continue;
    ++doors;
    ASSERT_EQ(p.observations.size(), 3u);
    for (const Observation& ob : p.observations) EXPECT_EQ(ob.plane_id, 3);
  }
  EXPECT_EQ(doors, 1);
  MapOptions off;
  off.distinct_offset_m = -1;
  EXPECT_EQ(CountFacing(BuildMap(views(0), off), n), 1);
  EXPECT_EQ(CountFacing(BuildMap(views(0.003), MapOptions{}), n), 2);
  EXPECT_EQ(CountFacing(BuildMap(views(0.02), MapOptions{}), n), 1);
  MapOptions bad;
  bad.distinct_sigmas = 0;
  EXPECT_THROW(bad.Check(), Error);
}

// Two estimates of one surface 4 degrees apart (more than merge_angle_deg), crossing at the
// middle of the patch: over a 0.4 m box front at 2.5 m they stay within 2 cm of each other
// (one map plane), over a wall 6 m across they part by 20 cm (two). With merge_angle_max_deg
// at merge_angle_deg the box front stays two as well.
TEST(Map, PlanesAFewDegreesApartMergeWhenTheyCoincideAcrossTheirExtents) {
  const double tilt = 4 * std::numbers::pi / 180;
  const Eigen::Vector3d n0(0, 0, -1), n1(std::sin(tilt), 0, -std::cos(tilt));
  for (const bool small : {true, false}) {
    cv::Mat1i labels(240, 320, -1);
    const cv::Rect box = small ? cv::Rect(120, 100, 80, 40) : cv::Rect(0, 0, 320, 240);
    labels(cv::Rect(box.x, box.y, box.width / 2, box.height)).setTo(0);
    labels(cv::Rect(box.x + box.width / 2, box.y, box.width / 2, box.height)).setTo(1);
    const double z = small ? 2.5 : 6.0;
    const Eigen::Vector3d centre(0, 0, z);  // both planes pass through it
    registration::View v = stereoplanes::testing::BlockView(
        labels, {Plane{n0, -n0.dot(centre)}, Plane{n1, -n1.dot(centre)}});
    DescribeScene(SceneGeometryOptions{}, v.scene);
    ASSERT_EQ(v.scene.planes.size(), 2u);
    EXPECT_EQ(BuildMap({v}, MapOptions{}).planes.size(), small ? 1u : 2u) << small;
    MapOptions strict;
    strict.merge_angle_max_deg = strict.merge_angle_deg;
    EXPECT_EQ(BuildMap({v}, strict).planes.size(), 2u) << small;
  }
  MapOptions bad;
  bad.merge_angle_max_deg = 2;  // below merge_angle_deg
  EXPECT_THROW(bad.Check(), Error);
  bad = MapOptions{};
  bad.merge_offset_share = -0.01;
  EXPECT_THROW(bad.Check(), Error);
}

// A small patch at a large wall's edge, its plane 2 degrees off the wall's: the wall's plane
// passes through the patch, the patch's plane misses the wall's centroid 1.9 m away by 6.6 cm.
// The distances are weighted by the pixels behind each plane: one map plane.
TEST(Map, ASmallPatchOfALargeWallMergesWhereTheWallsPlanePassesThroughIt) {
  cv::Mat1i labels(240, 320, -1);
  labels(cv::Rect(0, 0, 280, 240)).setTo(0);
  labels(cv::Rect(280, 100, 40, 40)).setTo(1);
  const Eigen::Vector3d n(0, 0, -1);
  const double tilt = 2 * std::numbers::pi / 180;
  const Eigen::Vector3d n1(std::sin(tilt), 0, -std::cos(tilt));
  const Eigen::Vector3d patch_centre((299.5 - 159.5) / 250 * 3, 0, 3);
  registration::View v =
      stereoplanes::testing::BlockView(labels, {Plane{n, 3}, Plane{n1, -n1.dot(patch_centre)}});
  DescribeScene(SceneGeometryOptions{}, v.scene);
  ASSERT_EQ(v.scene.planes.size(), 2u);
  const Plane patch = v.scene.planes[1].plane_in_cam;
  ASSERT_GT(std::abs(patch.SignedDistance(v.scene.planes[0].centroid_in_cam)), 0.05);
  const MapResult m = BuildMap({v}, MapOptions{});
  ASSERT_EQ(m.planes.size(), 1u);
  EXPECT_EQ(m.planes[0].observations.size(), 2u);
  EXPECT_LT(m.planes[0].plane_in_world.AngleToDeg(Plane{n, 3}), 0.1);
}

// Three frames of a corridor with its end wall (the same view: at rest); the second frame alone
// sees a box in front of the end wall. Each map plane knows how many frames saw it, and with
// min_frames 2 the box, seen once, is left out (the ids dense again).
// `frames` views of a static corridor, with a box in front of the end wall in frame 1 only.
std::vector<registration::View> CorridorWithABoxInFrameOne(int frames) {
  using stereoplanes::testing::BlockView;
  using stereoplanes::testing::CorridorBlocks;
  using stereoplanes::testing::CorridorPlanes;
  std::vector<registration::View> views;
  for (int k = 0; k < frames; ++k) {
    cv::Mat1i labels = CorridorBlocks(false);
    if (k == 1) labels(cv::Rect(140, 40, 40, 40)).setTo(5);  // the box, on the end wall's pixels
    std::vector<Plane> planes = CorridorPlanes(1.0);
    planes.push_back(Plane{{0, 0, -1}, 3.0});
    registration::View v = BlockView(labels, planes);
    DescribeScene(SceneGeometryOptions{}, v.scene);
    for (const ScenePlane& p : v.scene.planes) {
      if (p.id == 2) v.ground_in_cam = p.plane_in_cam;
    }
    views.push_back(std::move(v));
  }
  return views;
}

TEST(Map, PlanesSeenInFewerThanMinFramesAreLeftOut) {
  const std::vector<registration::View> views = CorridorWithABoxInFrameOne(3);
  auto box = [](const MapResult& m) -> const MapPlane* {
    for (const MapPlane& p : m.planes) {
      if (std::abs(p.plane_in_world.offset_m - 3.0) < 0.01) return &p;
    }
    return nullptr;
  };
  const MapResult all = BuildMap(views, MapOptions{});
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(all.registered[k]) << k << ": " << all.failures[k];
  ASSERT_EQ(all.planes.size(), 5u);  // two walls, end wall, floor, box
  ASSERT_NE(box(all), nullptr);
  EXPECT_EQ(FramesSeen(*box(all)), 1);
  for (const MapPlane& p : all.planes) {
    if (&p != box(all)) {
      EXPECT_EQ(FramesSeen(p), 3) << p.id;
    }
  }
  MapOptions o;
  o.min_frames = 2;
  const MapResult confirmed = BuildMap(views, o);
  ASSERT_EQ(confirmed.planes.size(), 4u);
  EXPECT_EQ(box(confirmed), nullptr);
  for (std::size_t k = 0; k < confirmed.planes.size(); ++k) {
    EXPECT_EQ(confirmed.planes[k].id, static_cast<int>(k));
  }
  o.min_frames = 0;
  EXPECT_THROW(o.Check(), Error);
}

// Six frames of a static corridor; a box in front of the end wall in frame 1 only. Every plane is
// in view of every frame from its first observation on (the box: frames 1-5); the box, seen in
// one of its five, is left out at the default share (1 < 0.25 x 5) and kept when the share is
// off or at most a fifth.
TEST(Map, PlanesSeenInFewOfTheFramesThatHadThemInViewAreLeftOut) {
  const std::vector<registration::View> views = CorridorWithABoxInFrameOne(6);
  auto has_box = [](const MapResult& m) {
    return std::any_of(m.planes.begin(), m.planes.end(), [](const MapPlane& p) {
      return std::abs(p.plane_in_world.offset_m - 3.0) < 0.01;
    });
  };
  MapOptions o;
  o.min_seen_share = 0;
  const MapResult all = BuildMap(views, o);
  for (int k = 0; k < 6; ++k) ASSERT_TRUE(all.registered[k]) << k << ": " << all.failures[k];
  ASSERT_EQ(all.planes.size(), 5u);
  EXPECT_TRUE(has_box(all));
  for (const MapPlane& p : all.planes) {
    const bool box = std::abs(p.plane_in_world.offset_m - 3.0) < 0.01;
    EXPECT_EQ(p.frames_in_view, box ? 5 : 6) << p.id;
  }
  o.min_seen_share = 0.2;
  EXPECT_TRUE(has_box(BuildMap(views, o)));
  const MapResult confirmed = BuildMap(views, MapOptions{});
  EXPECT_EQ(confirmed.planes.size(), 4u);
  EXPECT_FALSE(has_box(confirmed));
  o.min_seen_share = 1.5;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace stereoplanes::mapping
