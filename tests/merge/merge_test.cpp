#include "stereoplanes/merge/merge.h"

#include <algorithm>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/match/match.h"

#include "stereoplanes/synth/synth.h"

namespace stereoplanes::merge {
namespace {

// A small rendered room, and the ground-truth id of its floor.
synth::RenderedFrame SmallRoom() {
  synth::SynthOptions o;
  o.width = 200;
  o.height = 150;
  o.fx = 160;
  o.supersample = 2;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

int FloorId(const synth::RenderedFrame& f) {
  for (const auto& p : f.scene.planes) {
    if (p.name == "floor") return p.id;
  }
  return -1;
}

// The floor of a rendered room cut in two regions (as a shadow would cut it): both halves carry
// nearly the floor's plane; merging rejoins them into one group with one plane. A third region
// with no plane of its own adopts its neighbour's.
TEST(Merge, RejoinsAPlaneSplitInTwoAndFillsAPlanelessRegion) {
  const auto f = SmallRoom();
  const int floor = FloorId(f);
  cv::Mat1i labels(f.left.size(), 3);  // everything else
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) != floor) continue;
      labels(y, x) = x < 70 ? 0 : (x < 140 ? 1 : 2);
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = f.scene.FindPlane(floor)->disparity;
  std::vector<RegionHypothesis> hyp(4);
  auto points = [&](int x0, int x1, double bias) {
    std::vector<fit::DisparityPoint> pts;
    for (int x = x0; x < x1; x += 5) {
      for (int y = 110; y < 150; y += 5) {
        const double e = ((x + y) / 5) % 2 ? bias : -bias;  // matching noise of +-bias
        pts.push_back({double(x), double(y), gt.At(x, y) + e, 1});
      }
    }
    return pts;
  };
  hyp[0].plane = DisparityPlane{gt.a, gt.b, gt.c + 0.1};
  hyp[0].inliers = points(0, 70, 0.1);
  hyp[1].plane = DisparityPlane{gt.a, gt.b, gt.c - 0.1};
  hyp[1].inliers = points(70, 140, -0.1);
  // Region 2 has no plane; region 3 (the rest of the room) none either.
  const MergeResult r = MergePlanes(f.left, f.right, seg, hyp, f.scene.calibration, MergeOptions{},
                                    fit::FitOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  EXPECT_EQ(r.group_of_region[0], r.group_of_region[1]);
  EXPECT_EQ(r.group_of_region[2], r.group_of_region[0]) << "region 2 adopts the floor plane";
  const DisparityPlane& p = r.group_plane[r.group_of_region[0]];
  EXPECT_NEAR(p.At(100, 140), gt.At(100, 140), 0.05);
  EXPECT_EQ(r.group_of_region[3], -1) << "the floor plane does not explain the walls";
}

// A region whose own plane explains its pixels only within max_own_region_cost (a textured or
// slightly curved surface of a real image) keeps it when no neighbour's plane explains them
// better, and takes a neighbour's plane that does; a plane that is not a clear minimum of the
// cost (shifted by a pixel it costs less) is no fallback, unless its depth varies little over
// the region. The floor of the room in two halves:
// the left one with the true plane; the right one with a plane that turns about the half's
// centre column, 1.2 px off at its sides, whose cost lies between max_region_cost and
// max_own_region_cost.
TEST(Merge, AnOwnPlaneAboveTheCostLimitIsAFallbackANeighboursBetterPlaneOverrides) {
  const auto f = SmallRoom();
  const int floor = FloorId(f);
  cv::Mat1i labels(f.left.size(), 2);  // everything else
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) == floor) labels(y, x) = x < 100 ? 0 : 1;
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = f.scene.FindPlane(floor)->disparity;
  const double turn = 1.2 / 50;
  const DisparityPlane turned{gt.a + turn, gt.b, gt.c - 150 * turn};
  const DisparityPlane shifted{gt.a, gt.b, gt.c + 1.5};
  const cv::Mat3b left = f.left, right = f.right;
  auto cost = [&](int r, const DisparityPlane& p) {
    return match::RegionPlaneCost(left, right, seg, r, p, 2);
  };
  const double own_cost = cost(1, turned);
  MergeOptions o;
  o.max_region_cost = 0.5 * (cost(1, gt) + own_cost);
  o.max_own_region_cost = 2 * own_cost;
  // The case: the turned plane costs clearly more than the true one, and shifted by a pixel
  // either way more again; the left half's true plane is within max_region_cost.
  ASSERT_LT(cost(1, gt), 0.8 * own_cost);
  ASSERT_LT(cost(0, gt), o.max_region_cost);
  for (double s : {-1.0, 1.0}) {
    ASSERT_GT(cost(1, DisparityPlane{turned.a, turned.b, turned.c + s}),
              o.own_plane_min_cost_rise * own_cost);
  }
  ASSERT_GT(cost(1, shifted), o.max_region_cost);
  ASSERT_LT(cost(1, shifted), o.max_own_region_cost);
  auto points = [&](int x0, int x1, const DisparityPlane& p) {
    std::vector<fit::DisparityPoint> pts;
    for (int x = x0; x < x1; x += 5) {
      for (int y = 110; y < 150; y += 5) pts.push_back({double(x), double(y), p.At(x, y), 1});
    }
    return pts;
  };
  auto merge = [&](const std::vector<RegionHypothesis>& hyp, const MergeOptions& mo) {
    return MergePlanes(left, right, seg, hyp, f.scene.calibration, mo, fit::FitOptions{});
  };
  std::vector<RegionHypothesis> hyp(3);
  hyp[1].plane = turned;  // no points: a merged group's refit is not what this test is about
  {                       // No neighbour with a plane: the right half keeps its own.
    const MergeResult r = merge(hyp, o);
    ASSERT_GE(r.group_of_region[1], 0);
    EXPECT_NEAR(r.group_plane[r.group_of_region[1]].At(150, 140), turned.At(150, 140), 1e-6);
    EXPECT_EQ(r.group_of_region[2], -1);
  }
  {  // The same with the fallback off (max_own_region_cost no larger than max_region_cost).
    MergeOptions no_fallback = o;
    no_fallback.max_own_region_cost = o.max_region_cost;
    EXPECT_EQ(merge(hyp, no_fallback).group_of_region[1], -1);
  }
  // The shifted plane's depth over the right half's box (its corners) varies by this factor.
  const cv::Rect box = seg.regions[1].bbox;
  const double x1 = box.x + box.width - 1, y1 = box.y + box.height - 1;
  const double d[4] = {shifted.At(box.x, box.y), shifted.At(x1, box.y), shifted.At(box.x, y1),
                       shifted.At(x1, y1)};
  const auto [far, near] = std::minmax_element(d, d + 4);
  ASSERT_GT(*far, 0);
  const double depth_ratio = *near / *far;
  {  // A plane a pixel's shift makes cheaper is no fallback, within the cost limit or not ...
    std::vector<RegionHypothesis> off = hyp;
    off[1].plane = shifted;
    ASSERT_GT(depth_ratio, o.own_plane_exempt_depth_ratio);  // the default tests it
    EXPECT_EQ(merge(off, o).group_of_region[1], -1);
    // ... unless its depth varies little over its region's box: then it is not tested.
    MergeOptions exempt = o;
    exempt.own_plane_exempt_depth_ratio = 1.01 * depth_ratio;
    EXPECT_GE(merge(off, exempt).group_of_region[1], 0);
    exempt.own_plane_exempt_depth_ratio = 0.99 * depth_ratio;
    EXPECT_EQ(merge(off, exempt).group_of_region[1], -1);
  }
  // The left half with the true plane, which explains the right half better: it takes that.
  hyp[0].plane = gt;
  hyp[0].inliers = points(0, 100, gt);
  const MergeResult r = merge(hyp, o);
  ASSERT_GE(r.group_of_region[0], 0);
  EXPECT_EQ(r.group_of_region[1], r.group_of_region[0]);
  EXPECT_NEAR(r.group_plane[r.group_of_region[1]].At(150, 140), gt.At(150, 140), 0.05);
}

// A given (fixed) ground plane survives a merge with a near-identical neighbour, even when the
// neighbour has the lower label and so becomes the group's root.
// The floor cut in two bands of one colour (as shading cuts a textureless surface): band 0 with
// its plane on points all over it, band 1 with a few points in one corner and a plane through
// them that tilts away from the floor across the band (3 px off at its far corner). The planes
// differ at the boxes' corners, but band 0's plane explains band 1's points: band 1 is its
// fragment and takes that plane, its own points left out of the refit. Not when band 0 stands
// on fewer than twice band 1's points, nor with the rule off.
TEST(Merge, AFragmentWhosePlaneIsRightOnlyAtItsPointsJoinsItsNeighbour) {
  const auto f = SmallRoom();
  const int floor = FloorId(f);
  cv::Mat1i labels(f.left.size(), 2);  // everything else
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) == floor) labels(y, x) = x < 70 ? 0 : 1;
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = f.scene.FindPlane(floor)->disparity;
  auto run = [&](std::size_t strong_points, const MergeOptions& mo) {
    std::vector<RegionHypothesis> hyp(3);
    hyp[0].plane = gt;
    for (int y = 110; y < 150; y += 5) {
      for (int x = 2; x < 70; x += 5) {
        if (hyp[0].inliers.size() < strong_points) {
          hyp[0].inliers.push_back({double(x), double(y), gt.At(x, y), 1});
        }
      }
    }
    hyp[1].plane = DisparityPlane{gt.a + 0.04, gt.b + 0.03, gt.c - 0.04 * 77 - 0.03 * 117};
    for (int x = 72; x < 84; x += 3) {
      for (int y = 111; y < 124; y += 3) {
        hyp[1].inliers.push_back({double(x), double(y), hyp[1].plane->At(x, y), 1});
      }
    }
    return MergePlanes(f.left, f.right, seg, hyp, f.scene.calibration, mo, fit::FitOptions{});
  };
  const MergeResult r = run(1000, MergeOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  ASSERT_EQ(r.group_of_region[1], r.group_of_region[0]);
  const DisparityPlane& p = r.group_plane[r.group_of_region[0]];
  EXPECT_NEAR(p.At(139, 149), gt.At(139, 149), 1e-6) << "the fragment's points stay out";
  const MergeResult weak = run(39, MergeOptions{});  // band 1 has 20 points
  ASSERT_GE(weak.group_of_region[1], 0);
  EXPECT_NE(weak.group_of_region[1], weak.group_of_region[0]);
  MergeOptions off;
  off.fragment_max_chroma = 0;
  const MergeResult o = run(1000, off);
  ASSERT_GE(o.group_of_region[1], 0);
  EXPECT_NE(o.group_of_region[1], o.group_of_region[0]);
}

// Two walls of one paint at a crease: one colour, the right one 12 % brighter, with a step
// across their boundary and none inside either. The left wall's plane explains the right one's
// few points (near the crease, as a crease's points are), but an edge between them says two
// surfaces: no merge — unless the edge test is relaxed.
TEST(Merge, TwoSurfacesOfOneColourMeetingAtAStepAreNoFragments) {
  cv::Mat3b left(60, 100, cv::Vec3b(100, 100, 100));
  left(cv::Rect(50, 0, 50, 60)).setTo(cv::Vec3b(112, 112, 112));
  cv::Mat1i labels(60, 100, 0);
  labels(cv::Rect(50, 0, 50, 60)).setTo(1);
  const Segmentation seg = BuildSegmentation(labels, left);
  StereoCalibration calib;
  calib.fx = calib.fy = 100;
  calib.cx = 49.5;
  calib.cy = 29.5;
  calib.baseline_m = 0.1;
  std::vector<RegionHypothesis> hyp(2);
  hyp[0].plane = DisparityPlane{0, 0, 5};
  for (int y = 5; y < 60; y += 5) {
    for (int x = 5; x < 50; x += 5) hyp[0].inliers.push_back({double(x), double(y), 5.0, 1});
  }
  hyp[1].plane = DisparityPlane{0.05, 0, 5 - 0.05 * 55};
  for (int y = 5; y < 60; y += 6) {
    for (int x = 51; x < 60; x += 4) {
      hyp[1].inliers.push_back({double(x), double(y), hyp[1].plane->At(x, y), 1});
    }
  }
  const MergeResult r = MergePlanes(left, left, seg, hyp, calib, MergeOptions{}, fit::FitOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  ASSERT_GE(r.group_of_region[1], 0);
  EXPECT_NE(r.group_of_region[0], r.group_of_region[1]);
  MergeOptions relaxed;
  relaxed.fragment_edge_slack = 100;
  const MergeResult m = MergePlanes(left, left, seg, hyp, calib, relaxed, fit::FitOptions{});
  EXPECT_EQ(m.group_of_region[0], m.group_of_region[1]);
}

TEST(Merge, FixedGroundPlaneIsKeptExactly) {
  const auto f = SmallRoom();
  const int floor = FloorId(f);
  cv::Mat1i labels(f.left.size(), 2);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) == floor) labels(y, x) = x < 100 ? 0 : 1;
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = f.scene.FindPlane(floor)->disparity;
  std::vector<RegionHypothesis> hyp(3);
  hyp[0].plane = DisparityPlane{gt.a, gt.b, gt.c + 0.05};
  hyp[1].plane = gt;
  hyp[1].fixed = true;
  const MergeResult r = MergePlanes(f.left, f.right, seg, hyp, f.scene.calibration, MergeOptions{},
                                    fit::FitOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  ASSERT_EQ(r.group_of_region[0], r.group_of_region[1]);
  const DisparityPlane& p = r.group_plane[r.group_of_region[1]];
  EXPECT_EQ(p.c, gt.c);
  EXPECT_TRUE(r.group_fixed[r.group_of_region[1]]);
}

// The line prior's test scene: a textureless corridor whose ground-truth planes are the regions
// and the groups. Every plane but `target` gets exact points on a 6 px grid over its pixels (a
// well-constrained reference); `target` gets points along one image column only (x0), whose
// disparities follow `truth_slope` px/px across it, and its group plane is the truth tilted by
// `fit_slope` about that column (a RANSAC fit free to turn about the line).
struct LineCase {
  synth::RenderedFrame frame;
  Segmentation seg;
  std::vector<RegionHypothesis> hyp;
  std::vector<std::vector<fit::DisparityPoint>> points;
  MergeResult merged;
  int target = -1;
  DisparityPlane truth;
  std::optional<Eigen::Vector3d> up;  // gravity, when the case gives it
};

// Regions of a rendered frame: its ground-truth planes with pixels, numbered densely in the
// order of their ids (`region_of_id`); pixels of no plane form one more region.
cv::Mat1i GroundTruthRegions(const synth::RenderedFrame& f, std::map<int, int>* region_of_id) {
  for (const int id : f.scene.plane_labels) {
    if (id >= 0) region_of_id->try_emplace(id, 0);
  }
  int k = 0;
  for (auto& [id, r] : *region_of_id) r = k++;
  cv::Mat1i labels(f.left.size());
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const int id = f.scene.plane_labels(y, x);
      labels(y, x) = id >= 0 ? region_of_id->at(id) : k;
    }
  }
  return labels;
}

// Exact points of `plane` on a 6 px grid over the pixels of region r.
std::vector<fit::DisparityPoint> ExactPointsOnAGrid(const cv::Mat1i& labels, int r,
                                                    const DisparityPlane& plane) {
  std::vector<fit::DisparityPoint> pts;
  for (int y = 0; y < labels.rows; y += 6) {
    for (int x = 0; x < labels.cols; x += 6) {
      if (labels(y, x) == r) pts.push_back({double(x), double(y), plane.At(x, y), 1});
    }
  }
  return pts;
}

// A case's frame rendered, its regions the ground truth's, hypotheses and points sized: the
// labels.
cv::Mat1i StartCase(const synth::SynthOptions& so, LineCase* c, std::map<int, int>* region_of_id) {
  c->frame = synth::RenderFrame(synth::MakeScene(so), 0);
  const cv::Mat1i labels = GroundTruthRegions(c->frame, region_of_id);
  c->seg = BuildSegmentation(labels, c->frame.left);
  c->hyp.resize(c->seg.regions.size());
  c->points.resize(c->seg.regions.size());
  return labels;
}

// One group per region with a plane.
MergeResult OneGroupPerRegion(const std::vector<RegionHypothesis>& hyp,
                              const std::vector<std::vector<fit::DisparityPoint>>& points) {
  MergeResult m;
  const int n = static_cast<int>(hyp.size());
  m.group_of_region.assign(n, -1);
  for (int r = 0; r < n; ++r) {
    if (!hyp[r].plane) continue;
    m.group_of_region[r] = static_cast<int>(m.group_plane.size());
    m.group_plane.push_back(*hyp[r].plane);
    m.group_regions.push_back({r});
    m.group_cost.push_back(0.0);
    m.group_support.push_back(static_cast<int>(points[r].size()));
    m.group_fixed.push_back(false);
  }
  return m;
}

LineCase MakeLineCase(const std::string& target_name, double truth_slope, double fit_slope,
                      int columns) {
  LineCase c;
  synth::SynthOptions so;
  so.family = synth::SceneFamily::kCorridor;
  so.texture = synth::TextureMode::kNone;
  so.supersample = 2;
  std::map<int, int> region_of_id;
  const cv::Mat1i labels = StartCase(so, &c, &region_of_id);
  const auto& f = c.frame;
  for (const auto& [id, r] : region_of_id) {
    const ScenePlane* gp = f.scene.FindPlane(id);
    if (gp->name == target_name) {
      c.target = r;
      c.truth = gp->disparity;
    }
  }
  if (c.target < 0) return c;
  const cv::Rect box = c.seg.regions[c.target].bbox;
  const int x0 = box.x + 3;
  for (const auto& [id, r] : region_of_id) {
    const DisparityPlane gt = f.scene.FindPlane(id)->disparity;
    if (r == c.target) {
      for (int y = box.y + 2; y < box.y + box.height - 2; y += 3) {
        for (int j = 0; j < columns; ++j) {
          const int x = x0 + 2 * j;
          if (labels(y, x) != r) continue;
          c.points[r].push_back({double(x), double(y), gt.At(x, y) + truth_slope * (x - x0), 1});
        }
      }
      c.hyp[r].plane = DisparityPlane{gt.a + fit_slope, gt.b, gt.c - fit_slope * x0};
    } else {
      c.points[r] = ExactPointsOnAGrid(labels, r, gt);
      c.hyp[r].plane = gt;
    }
    c.hyp[r].inliers = c.points[r];
  }
  c.merged = OneGroupPerRegion(c.hyp, c.points);
  return c;
}

double AngleDeg(const DisparityPlane& p, const DisparityPlane& q, const StereoCalibration& calib) {
  return PlaneFromDisparityPlane(p, calib)->AngleToDeg(*PlaneFromDisparityPlane(q, calib));
}

// A group keeps the level orientation of its level regions (split off level by gravity) when
// they hold most of its points: in the strongly textured room's layout 7, a 103 px fragment of
// the underside with a plane of its own merged into its level part, and the group, refitted freely,
// came out 1.24 degrees off level (0.00 now). A group mostly of other regions is not level.
TEST(Merge, AGroupKeepsTheLevelOrientationOfTheRegionsHoldingMostOfItsPoints) {
  auto region = [](bool level, int points) {
    RegionHypothesis h;
    h.plane = DisparityPlane{0, 0.1, 5};
    h.level = level;
    h.inliers.assign(static_cast<std::size_t>(points), fit::DisparityPoint{});
    return h;
  };
  const std::vector<RegionHypothesis> hyp{region(false, 6), region(true, 66), region(true, 9),
                                          region(false, 80)};
  EXPECT_EQ(LevelRegionOfGroup({0, 1}, hyp), 1);
  EXPECT_EQ(LevelRegionOfGroup({1, 2}, hyp), 1);
  EXPECT_EQ(LevelRegionOfGroup({0, 2}, hyp), 2);   // 9 of 15 points
  EXPECT_EQ(LevelRegionOfGroup({1, 3}, hyp), -1);  // 66 of 146
  EXPECT_EQ(LevelRegionOfGroup({0, 3}, hyp), -1);
  RegionHypothesis planeless = region(true, 50);
  planeless.plane.reset();
  EXPECT_EQ(LevelRegionOfGroup({0, 4}, {hyp[0], hyp[1], hyp[2], hyp[3], planeless}), -1);
}

// A box's front cut in two regions, both with its plane: the left part's inliers are matches
// along its edge and ground contacts along its bottom, the right part's (a sliver of the box's
// side, as a segmentation leaves one) contacts receding on the floor beside it. They merge, and
// their union holds a plane neither has: the floor's, through every contact, outweighs the face's
// matches. The refit is refused and the group keeps the face.
TEST(Merge, TheRefitOfAMergedGroupStaysThePlaneItsRegionsAgreedOn) {
  const auto f = SmallRoom();
  const ScenePlane* face = nullptr;
  const ScenePlane* floor = nullptr;
  for (const auto& p : f.scene.planes) {
    if (p.name == "box1.front") face = &p;
    if (p.name == "floor") floor = &p;
  }
  ASSERT_TRUE(face && floor);
  cv::Mat1i labels(f.left.size(), 2);
  int bottom = 0;
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (f.scene.plane_labels(y, x) != face->id) continue;
      labels(y, x) = x < 40 ? 0 : 1;
      bottom = std::max(bottom, y);
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane gt = face->disparity, ground = floor->disparity;
  const double edge = bottom + 0.5;
  std::vector<RegionHypothesis> hyp(3);
  hyp[0].plane = hyp[1].plane = gt;
  for (int y = 66; y < bottom; y += 3) hyp[0].inliers.push_back({8, double(y), gt.At(8, y), 1});
  for (int x = 8; x < 40; x += 3)
    hyp[0].inliers.push_back({double(x), edge, ground.At(x, edge), 4});
  for (int k = 0; k < 15; ++k) {
    const double x = 40 + k, y = edge - 0.6 * k;
    hyp[1].inliers.push_back({x, y, ground.At(x, y), 4});
  }
  const auto& calib = f.scene.calibration;
  ASSERT_GT(AngleDeg(fit::FitDisparityPlane(
                         [&] {
                           auto all = hyp[0].inliers;
                           all.insert(all.end(), hyp[1].inliers.begin(), hyp[1].inliers.end());
                           return all;
                         }(),
                         fit::FitOptions{})
                         .plane,
                     gt, calib),
            30.0)
      << "the test needs the union's plane to be another";
  const MergeResult r =
      MergePlanes(f.left, f.right, seg, hyp, calib, MergeOptions{}, fit::FitOptions{});
  ASSERT_GE(r.group_of_region[0], 0);
  ASSERT_EQ(r.group_of_region[0], r.group_of_region[1]);
  EXPECT_LT(AngleDeg(r.group_plane[r.group_of_region[0]], gt, calib), 0.5);
}

// A door seen along its one free vertical edge, its fit turned 30-odd degrees about the edge:
// it takes the orientation of the walls (parallel to them) and so its true plane; the other
// planes stay as they were.
TEST(LinePrior, APlaneSeenAlongOneLineTakesTheParallelWallsOrientation) {
  LineCase c = MakeLineCase("door1", 0.0, 0.08, 1);
  ASSERT_GE(c.target, 0);
  const auto& calib = c.frame.scene.calibration;
  const int g = c.merged.group_of_region[c.target];
  ASSERT_GT(AngleDeg(c.merged.group_plane[g], c.truth, calib), 20.0) << "the test's tilted fit";
  const LinePriorResult r = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                           c.merged, calib, std::nullopt, LinePriorOptions{}, 2);
  EXPECT_LT(AngleDeg(r.group_plane[g], c.truth, calib), 0.3);
  EXPECT_NEAR(r.group_plane[g].At(320, 240), c.truth.At(320, 240), 0.2);
  EXPECT_EQ(r.source[g], OrientationSource::kParallel);
  ASSERT_GE(r.reference_group[g], 0);
  for (std::size_t h = 0; h < r.group_plane.size(); ++h) {
    if (static_cast<int>(h) == g) continue;
    EXPECT_LT(AngleDeg(r.group_plane[h], c.merged.group_plane[h], calib), 0.01);
    EXPECT_NEAR(r.group_plane[h].At(320, 240), c.merged.group_plane[h].At(320, 240), 1e-6);
  }
  // The same with the gravity direction known (the floor's normal): still the walls'.
  std::optional<Eigen::Vector3d> up;
  for (const auto& p : c.frame.scene.planes) {
    if (p.name == "floor") up = p.plane_in_cam.normal;
  }
  const LinePriorResult rg = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, up, LinePriorOptions{}, 2);
  EXPECT_LT(AngleDeg(rg.group_plane[g], c.truth, calib), 0.3);
  // Off: nothing changes.
  LinePriorOptions off;
  off.enabled = false;
  const LinePriorResult r0 = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, std::nullopt, off, 2);
  EXPECT_EQ(r0.group_plane[g].a, c.merged.group_plane[g].a);
  EXPECT_EQ(r0.source[g], OrientationSource::kMeasured);
}

// The same door, and ground contacts along its bottom edge on the plane through its line that is
// perpendicular to the walls (a door swung open 90 degrees would put them there): its matches
// alone cannot tell, the contacts rule out the walls' orientation and it takes the end wall's
// (perpendicular to the walls). Contacts that the walls' orientation explains change nothing.
TEST(LinePrior, GroundContactsLeftOutOfTheFitRuleOutOrientationsThatLiftTheEdge) {
  LineCase c = MakeLineCase("door1", 0.0, 0.08, 1);
  ASSERT_GE(c.target, 0);
  const auto& calib = c.frame.scene.calibration;
  const int g = c.merged.group_of_region[c.target];
  const cv::Rect box = c.seg.regions[c.target].bbox;
  const int x0 = box.x + 3;
  // The door's 3D line and the plane through it perpendicular to the walls (the truth's normal).
  const Plane truth = *PlaneFromDisparityPlane(c.truth, calib);
  const Eigen::Vector3d top = calib.BackProject(
                            x0, box.y + 2, calib.DepthFromDisparity(c.truth.At(x0, box.y + 2))),
                        bottom = calib.BackProject(
                            x0, box.y + box.height - 3,
                            calib.DepthFromDisparity(c.truth.At(x0, box.y + box.height - 3)));
  const Eigen::Vector3d normal = (top - bottom).cross(truth.normal).normalized();
  const DisparityPlane open =
      *ToDisparityPlane(*Plane::FromNormalOffset(normal, -normal.dot(top)), calib);
  ASSERT_GT(AngleDeg(open, c.truth, calib), 80.0);
  auto contacts_on = [&](const DisparityPlane& p) {
    std::vector<fit::DisparityPoint> pts;
    const double y = box.y + box.height - 0.5;
    for (int x = x0; x < box.x + box.width - 3; x += 3)
      pts.push_back({double(x), y, p.At(x, y), 4});
    return pts;
  };
  c.hyp[c.target].line_contacts = contacts_on(open);
  const LinePriorResult r = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                           c.merged, calib, std::nullopt, LinePriorOptions{}, 2);
  EXPECT_NE(r.source[g], OrientationSource::kMeasured);
  EXPECT_LT(AngleDeg(r.group_plane[g], open, calib), 0.5);
  c.hyp[c.target].line_contacts = contacts_on(c.truth);
  const LinePriorResult rt = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, std::nullopt, LinePriorOptions{}, 2);
  EXPECT_EQ(rt.source[g], OrientationSource::kParallel);
  EXPECT_LT(AngleDeg(rt.group_plane[g], c.truth, calib), 0.3);
}

// Two outliers 15 px off the door's line that its tilted fit explains (as matches whose window
// straddles three surfaces at a corner can be): each 0.6 px off the walls' orientation, three
// noise floors. Their chi-square is capped per point (max_point_chi2), so they cannot refuse the
// walls' orientation alone; uncapped they do.
TEST(LinePrior, TwoOutliersDoNotOutweighTheLinesOtherPoints) {
  LineCase c = MakeLineCase("door1", 0.0, 0.04, 1);
  ASSERT_GE(c.target, 0);
  const auto& calib = c.frame.scene.calibration;
  const int g = c.merged.group_of_region[c.target];
  const DisparityPlane fitted = c.merged.group_plane[g];
  const cv::Rect box = c.seg.regions[c.target].bbox;
  const int y = box.y + box.height / 2;
  for (const int x : {box.x + 3 + 15, box.x + 3 + 16}) {
    ASSERT_EQ(c.seg.labels(y, x), c.target);
    ASSERT_NEAR(fitted.At(x, y) - c.truth.At(x, y), 0.6, 0.05);  // explained by the fit only
    c.points[c.target].push_back({double(x), double(y), fitted.At(x, y), 1});
  }
  c.hyp[c.target].inliers = c.points[c.target];
  const LinePriorResult r = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                           c.merged, calib, std::nullopt, LinePriorOptions{}, 2);
  EXPECT_EQ(r.source[g], OrientationSource::kParallel);
  EXPECT_LT(AngleDeg(r.group_plane[g], c.truth, calib), 0.3);
  LinePriorOptions uncapped;
  uncapped.max_point_chi2 = 1e9;
  const LinePriorResult ru = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, std::nullopt, uncapped, 2);
  EXPECT_NE(ru.source[g], OrientationSource::kParallel);
}

// The door ajar: its points, on three close columns (2 px spread, still "along a line"), measure
// a tilt the walls' orientation contradicts (chi-square): the fit is kept.
TEST(LinePrior, KeepsATiltItsPointsMeasure) {
  LineCase c = MakeLineCase("door1", 0.06, 0.06, 3);
  ASSERT_GE(c.target, 0);
  const auto& calib = c.frame.scene.calibration;
  const int g = c.merged.group_of_region[c.target];
  const LinePriorResult r = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                           c.merged, calib, std::nullopt, LinePriorOptions{}, 2);
  EXPECT_EQ(r.source[g], OrientationSource::kMeasured);
  EXPECT_EQ(r.group_plane[g].a, c.merged.group_plane[g].a);
  // With a much larger noise floor the same points no longer contradict the walls.
  LinePriorOptions loose;
  loose.min_sigma_px = 2.0;
  const LinePriorResult rl = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, std::nullopt, loose, 2);
  EXPECT_EQ(rl.source[g], OrientationSource::kParallel);
}

// The wall-climbing scene (camera on the west wall, which is the "ground"): the ceiling is seen
// along its crease with the north wall and along the cabinet's edge in front of it, whose
// matches move with the cabinet. The plane through both lines is far off; the ceiling's texture
// prefers the plane along its own line with the cabinet in front (perpendicular to the wall).
// With `occluded` false the ceiling's points beside the cabinet are its own (as if the cabinet's
// edge left no mark): its fit is right, and its crease with the north wall, which the wall's plane
// explains too, must not be read as the wall's edge.
LineCase MakeLineCase(bool occluded) {
  LineCase c;
  synth::SynthOptions so;
  so.family = synth::SceneFamily::kWall;
  so.texture = synth::TextureMode::kMixed;
  so.seed = 2;
  so.supersample = 2;
  std::map<int, int> region_of_id;
  const cv::Mat1i labels = StartCase(so, &c, &region_of_id);
  const auto& f = c.frame;
  int north = -1, cabinet = -1;
  DisparityPlane cabinet_plane;
  for (const auto& [id, r] : region_of_id) {
    const ScenePlane* gp = f.scene.FindPlane(id);
    if (gp->name == "ceiling") c.target = r, c.truth = gp->disparity;
    if (gp->name == "wall_north") north = r;
    if (gp->name == "cabinet.front") cabinet = r, cabinet_plane = gp->disparity;
    if (gp->name == "wall_west") c.up = gp->plane_in_cam.normal;
  }
  if (c.target < 0 || north < 0 || cabinet < 0) return c;
  for (const auto& [id, r] : region_of_id) {
    const DisparityPlane gt = f.scene.FindPlane(id)->disparity;
    if (r == c.target) {
      // Its pixels beside the north wall (its own edge) and beside the cabinet (the cabinet's
      // edge: the cabinet's disparity), every third row.
      for (int y = 0; y < labels.rows; y += 3) {
        for (int x = 0; x + 1 < labels.cols; ++x) {
          if (labels(y, x) != r) continue;
          if (labels(y, x + 1) == north)
            c.points[r].push_back({double(x), double(y), gt.At(x, y), 1});
          if (labels(y, x + 1) == cabinet) {
            const double d = occluded ? cabinet_plane.At(x, y) : gt.At(x, y);
            c.points[r].push_back({double(x), double(y), d, 1});
          }
        }
      }
      c.hyp[r].plane = fit::LeastSquaresPlane(c.points[r]);
    } else if (r < static_cast<int>(region_of_id.size())) {
      c.points[r] = ExactPointsOnAGrid(labels, r, gt);
      c.hyp[r].plane = gt;
    }
    c.hyp[r].inliers = c.points[r];
  }
  c.merged = OneGroupPerRegion(c.hyp, c.points);
  return c;
}

// The occluder cases run without the gravity snap (tested on its own below): the wall scene's
// exact planes are vertical or level, and the snap would move them by rounding.
LinePriorOptions NoSnap() {
  LinePriorOptions o;
  o.gravity_snap_deg = 0;
  return o;
}

TEST(LinePrior, APlaneDrawnThroughAnOccludersEdgeTakesTheOrientationAlongItsOwnEdge) {
  LineCase c = MakeLineCase(true);
  ASSERT_GE(c.target, 0);
  ASSERT_TRUE(c.hyp[c.target].plane);
  const auto& calib = c.frame.scene.calibration;
  const int g = c.merged.group_of_region[c.target];
  ASSERT_GT(AngleDeg(c.merged.group_plane[g], c.truth, calib), 5.0) << "the test's fit";
  const LinePriorResult r = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                           c.merged, calib, c.up, NoSnap(), 2);
  EXPECT_LT(AngleDeg(r.group_plane[g], c.truth, calib), 1.0);
  const Eigen::Vector2d m = c.seg.regions[c.target].centroid_px;
  EXPECT_NEAR(r.group_plane[g].At(m.x(), m.y()), c.truth.At(m.x(), m.y()),
              0.01 * c.truth.At(m.x(), m.y()));
  EXPECT_NE(r.source[g], OrientationSource::kMeasured);
  for (std::size_t h = 0; h < r.group_plane.size(); ++h) {
    if (static_cast<int>(h) == g) continue;
    EXPECT_EQ(r.group_plane[h].c, c.merged.group_plane[h].c);
  }
  // Off: the fit stays.
  LinePriorOptions off = NoSnap();
  off.occluder_radius_px = 0;
  const LinePriorResult r0 = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, c.up, off, 2);
  EXPECT_EQ(r0.group_plane[g].a, c.merged.group_plane[g].a);
  EXPECT_EQ(r0.source[g], OrientationSource::kMeasured);
}

TEST(LinePrior, ACreaseTheNeighboursPlaneExplainsIsNotReadAsItsEdge) {
  LineCase c = MakeLineCase(false);
  ASSERT_GE(c.target, 0);
  ASSERT_TRUE(c.hyp[c.target].plane);
  const auto& calib = c.frame.scene.calibration;
  const int g = c.merged.group_of_region[c.target];
  ASSERT_LT(AngleDeg(c.merged.group_plane[g], c.truth, calib), 0.01) << "the test's fit";
  const LinePriorResult r = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                           c.merged, calib, c.up, NoSnap(), 2);
  EXPECT_EQ(r.group_plane[g].a, c.merged.group_plane[g].a);
  EXPECT_EQ(r.source[g], OrientationSource::kMeasured);
  // It is the pixels that keep it: taking any candidate, however poorly it explains them,
  // misreads the crease.
  LinePriorOptions lax = NoSnap();
  lax.occluder_cost_factor = 100;
  const LinePriorResult rl = ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points,
                                            c.merged, calib, c.up, lax, 2);
  EXPECT_GT(AngleDeg(rl.group_plane[g], c.truth, calib), 5.0);
}

// The gravity snap's test scene: the textureless corridor, its ground-truth planes the regions
// with exact points on a 6 px grid, but `target`, a vertical wall, whose points (on
// `points_plane`, plus Gaussian noise) come with a fit tilted 2 degrees out of vertical about a
// horizontal line through its centroid.
struct SnapCase {
  LineCase c;
  cv::Mat1i labels;
  std::map<int, int> region_of_id;
  std::optional<Eigen::Vector3d> up;
  const ScenePlane* target = nullptr;
  DisparityPlane tilted;

  explicit SnapCase(const std::string& name) {
    synth::SynthOptions so;
    so.family = synth::SceneFamily::kCorridor;
    so.texture = synth::TextureMode::kNone;
    so.supersample = 2;
    labels = StartCase(so, &c, &region_of_id);
    for (const auto& p : c.frame.scene.planes) {
      if (p.name == "floor") up = p.plane_in_cam.normal;
      if (p.name == name) target = &p;
    }
    if (!up || !target) return;
    tilted = Leaning(2.0);
  }
  // The target's plane turned by `deg` out of vertical about a horizontal line through its
  // centroid.
  DisparityPlane Leaning(double deg) const {
    const Eigen::Vector3d axis = target->plane_in_cam.normal.cross(*up).normalized();
    const Eigen::Vector3d n =
        Eigen::AngleAxisd(deg * std::numbers::pi / 180, axis) * target->plane_in_cam.normal;
    return *ToDisparityPlane(*Plane::FromNormalOffset(n, -n.dot(target->centroid_in_cam)),
                             c.frame.scene.calibration);
  }
  LinePriorResult Run(const DisparityPlane& points_plane, double noise_px,
                      const std::optional<Eigen::Vector3d>& gravity, const LinePriorOptions& o = {},
                      std::size_t target_points = std::numeric_limits<std::size_t>::max()) {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, noise_px);
    for (const auto& [id, r] : region_of_id) {
      const ScenePlane* gp = c.frame.scene.FindPlane(id);
      const bool is_target = gp == target;
      c.points[r] = ExactPointsOnAGrid(labels, r, is_target ? points_plane : gp->disparity);
      if (is_target) {
        c.target = r;
        for (auto& q : c.points[r]) q.disparity_px += noise(rng);
        if (c.points[r].size() > target_points) c.points[r].resize(target_points);
      }
      c.hyp[r].plane = is_target ? tilted : gp->disparity;
      c.hyp[r].inliers = c.points[r];
    }
    c.merged = OneGroupPerRegion(c.hyp, c.points);
    return ApplyLinePrior(c.frame.left, c.frame.right, c.seg, c.hyp, c.points, c.merged,
                          c.frame.scene.calibration, gravity, o, 2);
  }
};

// The corridor's east wall with noisy points (0.15 px) and the tilted fit: with the ground's
// normal as up it takes the least-squares vertical plane of its points; a tilt its points
// measure (exact points on the tilted plane) is kept, and without up nothing snaps.
TEST(LinePrior, AWallNearlyVerticalSnapsToVerticalUnlessItsPointsMeasureTheTilt) {
  SnapCase k("wall_east");
  ASSERT_TRUE(k.up && k.target);
  const auto& calib = k.c.frame.scene.calibration;
  const DisparityPlane truth = k.target->disparity;
  const LinePriorResult snapped = k.Run(truth, 0.15, k.up);
  const int g = k.c.merged.group_of_region[k.c.target];
  ASSERT_GE(g, 0);
  ASSERT_GT(k.c.points[k.c.target].size(), 100u);
  ASSERT_NEAR(AngleDeg(k.c.merged.group_plane[g], truth, calib), 2.0, 0.01);
  EXPECT_EQ(snapped.source[g], OrientationSource::kGravity);
  EXPECT_LT(AngleDeg(snapped.group_plane[g], truth, calib), 0.2);
  EXPECT_LT(std::abs(PlaneFromDisparityPlane(snapped.group_plane[g], calib)->normal.dot(*k.up)),
            1e-9);
  const Eigen::Vector2d centre = k.c.seg.regions[k.c.target].centroid_px;
  EXPECT_NEAR(snapped.group_plane[g].At(centre.x(), centre.y()), truth.At(centre.x(), centre.y()),
              0.05);
  // The points measure the tilt: kept.
  const LinePriorResult kept = k.Run(k.tilted, 0.02, k.up);
  EXPECT_EQ(kept.source[g], OrientationSource::kMeasured);
  EXPECT_EQ(kept.group_plane[g].a, k.tilted.a);
  // No gravity, nor the largest plane in its place: nothing snaps.
  LinePriorOptions no_support;
  no_support.support_min_share = 0;
  const LinePriorResult none = k.Run(truth, 0.15, std::nullopt, no_support);
  EXPECT_EQ(none.source[g], OrientationSource::kMeasured);
  EXPECT_EQ(none.group_plane[g].a, k.tilted.a);
  // Three points measure no noise about a plane: no snap, whatever min_reference_points allows.
  LinePriorOptions three;
  three.min_reference_points = 3;
  const LinePriorResult few = k.Run(truth, 0.15, k.up, three, 3);
  EXPECT_EQ(few.source[g], OrientationSource::kMeasured);
  EXPECT_EQ(few.group_plane[g].a, k.tilted.a);
}

// The west wall the same way: once vertical, it is within a Manhattan snap of 3 degrees of
// parallel to the largest vertical plane (the east wall) and takes its azimuth exactly; with the
// Manhattan snap off (the default) it keeps the azimuth of its noisy points.
TEST(LinePrior, AVerticalWallNearlyParallelToTheLargestTakesItsAzimuth) {
  SnapCase k("wall_west");
  ASSERT_TRUE(k.up && k.target);
  const auto& calib = k.c.frame.scene.calibration;
  const DisparityPlane truth = k.target->disparity;
  const ScenePlane* east = k.c.frame.scene.FindPlane(k.target->id);
  for (const auto& p : k.c.frame.scene.planes) {
    if (p.name == "wall_east") east = &p;
  }
  ASSERT_NE(east, k.target);
  LinePriorOptions manhattan;
  manhattan.manhattan_snap_deg = 3;
  const LinePriorResult r = k.Run(truth, 0.3, k.up, manhattan);
  const int g = k.c.merged.group_of_region[k.c.target];
  ASSERT_GE(g, 0);
  const int ge = k.c.merged.group_of_region.at(k.region_of_id.at(east->id));
  EXPECT_EQ(r.source[g], OrientationSource::kParallel);
  EXPECT_EQ(r.reference_group[g], ge);
  // (The two walls face each other: parallel planes, opposite normals.)
  const double between = AngleDeg(r.group_plane[g], r.group_plane[ge], calib);
  EXPECT_LT(std::min(between, 180 - between), 1e-6);
  EXPECT_LT(AngleDeg(r.group_plane[g], truth, calib), 1e-3);
  const LinePriorResult r0 = k.Run(truth, 0.3, k.up);  // off by default
  EXPECT_EQ(r0.source[g], OrientationSource::kGravity);
  EXPECT_GT(AngleDeg(r0.group_plane[g], truth, calib), 1e-3);
}

// The east wall's points exactly on a plane 1.3 degrees out of vertical: snapped, their chi-square
// rises by more than gravity_snap_max_chi2 over its 2012 points but by less than one per point
// (an RMS of about the 0.2 px noise floor: the bias of an edge's matches along its length, which
// the statistical test alone reads as a measured tilt). A quarter per point (the default before
// 2026-12-24) and the statistical test alone keep it as measured; 1.5 degrees is kept.
TEST(LinePrior, ASnapMayRaiseTheChiSquareByOnePerPoint) {
  SnapCase k("wall_east");
  ASSERT_TRUE(k.up && k.target);
  const auto& calib = k.c.frame.scene.calibration;
  const DisparityPlane leaning = k.Leaning(1.3);
  const LinePriorResult r = k.Run(leaning, 0.02, k.up);
  const int g = k.c.merged.group_of_region[k.c.target];
  ASSERT_GE(g, 0);
  ASSERT_EQ(k.c.points[k.c.target].size(), 2012u);
  EXPECT_EQ(r.source[g], OrientationSource::kGravity);
  EXPECT_LT(std::abs(PlaneFromDisparityPlane(r.group_plane[g], calib)->normal.dot(*k.up)), 1e-9);
  EXPECT_LT(AngleDeg(r.group_plane[g], k.target->disparity, calib), 0.5);  // its azimuth
  for (const double per_point : {0.0, 0.25}) {
    LinePriorOptions o;
    o.gravity_snap_chi2_per_point = per_point;
    EXPECT_EQ(k.Run(leaning, 0.02, k.up, o).source[g], OrientationSource::kMeasured) << per_point;
  }
  EXPECT_EQ(k.Run(k.Leaning(1.5), 0.02, k.up).source[g], OrientationSource::kMeasured);
}

// Without gravity, the largest plane (the corridor's floor, 39 % of the image) stands in for it:
// the east wall, its fit 2 degrees out of square with the floor, is made perpendicular to it. Off
// (support_min_share 0), or when the floor is under the share asked, nothing snaps.
TEST(LinePrior, WithoutGravityTheLargestPlaneStandsInForIt) {
  SnapCase k("wall_east");
  ASSERT_TRUE(k.up && k.target);
  const auto& calib = k.c.frame.scene.calibration;
  const DisparityPlane truth = k.target->disparity;
  const LinePriorResult r = k.Run(truth, 0.15, std::nullopt);
  const int g = k.c.merged.group_of_region[k.c.target];
  ASSERT_GE(g, 0);
  int floor_group = -1;
  for (const auto& p : k.c.frame.scene.planes) {
    if (p.name == "floor") floor_group = k.c.merged.group_of_region.at(k.region_of_id.at(p.id));
  }
  ASSERT_GE(floor_group, 0);
  EXPECT_EQ(r.source[g], OrientationSource::kPerpendicular);
  EXPECT_EQ(r.reference_group[g], floor_group);
  EXPECT_LT(AngleDeg(r.group_plane[g], truth, calib), 0.2);
  const double to_floor = AngleDeg(r.group_plane[g], k.c.merged.group_plane[floor_group], calib);
  EXPECT_NEAR(to_floor, 90.0, 1e-6);
  EXPECT_EQ(r.source[floor_group], OrientationSource::kMeasured);  // the reference stays
  for (const double share : {0.0, 0.9}) {
    LinePriorOptions o;
    o.support_min_share = share;
    const LinePriorResult none = k.Run(truth, 0.15, std::nullopt, o);
    EXPECT_EQ(none.source[g], OrientationSource::kMeasured) << share;
    EXPECT_EQ(none.group_plane[g].a, k.tilted.a) << share;
  }
}

TEST(LinePrior, OptionsAreChecked) {
  LinePriorOptions o;
  o.max_spread_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_line_tilt_deg = 50;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.perpendicular_share = 1.5;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.behind_margin_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.occluder_radius_px = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.occluder_cost_factor = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.occluder_max_depth_ratio = 0.5;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_point_chi2 = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.gravity_snap_chi2_per_point = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.support_min_share = 1.5;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.gravity_snap_deg = 30;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.gravity_snap_max_chi2 = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.manhattan_snap_deg = -1;
  EXPECT_THROW(o.Check(), Error);
  EXPECT_NO_THROW(LinePriorOptions{}.Check());
}

}  // namespace
}  // namespace stereoplanes::merge
