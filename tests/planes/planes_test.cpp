#include "stereoplanes/planes/planes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <numbers>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/eval/disparity_eval.h"
#include "stereoplanes/eval/peer.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::planes {
namespace {

// The default 640x480 room (at 320x240 the near box is still missed: docs/BENCHMARKS.md).
synth::RenderedFrame Room() {
  synth::SynthOptions o;
  o.supersample = 2;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

// Frame 0 of the room at the renderer's defaults but texture and layout.
synth::RenderedFrame RoomLayout(synth::TextureMode texture, std::uint64_t seed) {
  synth::SynthOptions o;
  o.texture = texture;
  o.seed = seed;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

// Frame 0 of the textureless corridor, layout `seed`.
synth::RenderedFrame Corridor(std::uint64_t seed = 1) {
  synth::SynthOptions o;
  o.family = synth::SceneFamily::kCorridor;
  o.texture = synth::TextureMode::kNone;
  o.seed = seed;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

// Frame 0 of the arm scene (boxes on a table, seen from above; no floor), layout `seed`.
synth::RenderedFrame Arm(std::uint64_t seed) {
  synth::SynthOptions o;
  o.family = synth::SceneFamily::kArm;
  o.seed = seed;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

PlanesOptions Options() {
  PlanesOptions o;
  o.match.max_disparity_px = 144;
  return o;
}

// A rendered frame's pair with its floor as the ground plane.
PlanesInput WithTheFloor(const synth::RenderedFrame& f) {
  PlanesInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  for (const auto& p : f.scene.planes) {
    if (p.name == "floor") in.ground_in_cam = p.plane_in_cam;
  }
  return in;
}

// An arm frame's pair with its table top as the ground plane.
PlanesInput WithTheTable(const synth::RenderedFrame& f) {
  PlanesInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  for (const auto& p : f.scene.planes) {
    if (p.name == "table.top") in.ground_in_cam = p.plane_in_cam;
  }
  return in;
}

// Default options searching up to the frame's largest true disparity (+10 %).
PlanesOptions RangeOf(const synth::RenderedFrame& f) {
  PlanesOptions o;
  double max_d = 0;
  for (float d : f.disparity_left) {
    if (IsValidDisparity(d)) max_d = std::max(max_d, static_cast<double>(d));
  }
  o.match.max_disparity_px = static_cast<int>(max_d * 1.1) + 2;
  return o;
}

const eval::PlaneMatch* Find(const eval::PlaneEvalReport& r, const std::string& name) {
  for (const auto& m : r.matches) {
    if (m.gt_name == name) return &m;
  }
  return nullptr;
}

// How `planes` with options `o` finds the ground-truth plane `name` of frame f given its floor
// (a default PlaneMatch, not found, when it does not).
eval::PlaneMatch FoundWithTheFloor(const synth::RenderedFrame& f, const PlanesOptions& o,
                                   const std::string& name) {
  const PlanesResult r = EstimatePlanes(WithTheFloor(f), o);
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
  const eval::PlaneMatch* m = Find(e, name);
  return m && m->found ? *m : eval::PlaneMatch{};
}

// `face` of `f`, given its floor, within 1 degree and 1 % of its depth with the default options
// (the bench's search range), and more than `off_deg` off with `off` applied to them.
void ExpectWithinOnlyWith(const synth::RenderedFrame& f, const std::string& face, double off_deg,
                          const std::function<void(PlanesOptions&)>& off) {
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch m = FoundWithTheFloor(f, o, face);
  ASSERT_TRUE(m.found) << face;
  EXPECT_LT(m.normal_error_deg, 1.0) << face;
  EXPECT_LT(m.depth_error_relative, 0.01) << face;
  off(o);
  EXPECT_GT(FoundWithTheFloor(f, o, face).normal_error_deg, off_deg)
      << face << ": the test needs the option";
}

// The per-pixel detail (stage 8) changes the dense maps only: the planes are those without it,
// the planes' own disparity is kept beside, and the disparity leaves it only at the pixels marked
// moved, within the band and the relative limit, where the depth follows the moved disparity.
// (Whether the moves help is the real scenes' tests' question: on the synthetic rooms, whose
// planes are exact where they are right, they do about as much harm as good, docs/BENCHMARKS.md.)
TEST(Planes, DetailMovesMarkedPixelsOnlyAndLeavesThePlanesAlone) {
  const auto f = Room();
  const PlanesInput in = WithTheFloor(f);
  PlanesOptions o = Options();
  o.fill_holes = false;            // the planes' pixels alone (the holes' test is below)
  o.plane_choice.enabled = false;  // and their own planes
  const PlanesResult with = EstimatePlanes(in, o);
  o.detail.enabled = false;
  const PlanesResult without = EstimatePlanes(in, o);
  ASSERT_EQ(with.scene.planes.size(), without.scene.planes.size());
  for (std::size_t i = 0; i < with.scene.planes.size(); ++i) {
    EXPECT_EQ(with.scene.planes[i].plane_in_cam.normal,
              without.scene.planes[i].plane_in_cam.normal);
    EXPECT_EQ(with.scene.planes[i].plane_in_cam.offset_m,
              without.scene.planes[i].plane_in_cam.offset_m);
  }
  EXPECT_EQ(cv::countNonZero(without.detail_moved), 0);
  const StereoCalibration& c = f.scene.calibration;
  long moved = 0;
  for (int y = 0; y < f.left.rows; ++y) {
    for (int x = 0; x < f.left.cols; ++x) {
      const double own = with.plane_disparity_px(y, x), got = with.disparity_px(y, x);
      // Without the detail: the same map (inf where no plane).
      const double before = without.disparity_px(y, x);
      ASSERT_TRUE(own == before || (std::isnan(own) && std::isnan(before)));
      if (!with.detail_moved(y, x)) {
        ASSERT_TRUE(got == own || (std::isnan(got) && std::isnan(own))) << x << "," << y;
        continue;
      }
      ++moved;
      const double step = std::abs(got - own);
      ASSERT_GT(step, 0);
      ASSERT_LE(step, o.detail.radius_px);
      ASSERT_LE(step, o.detail_max_relative_offset * (own + c.doffs_px));
      ASSERT_NEAR(with.depth_m(y, x), c.fx * c.baseline_m / (got + c.doffs_px), 1e-4);
    }
  }
  EXPECT_GT(moved, 100);
}

// Holes (pixels of no plane) take the farther of the nearest plane pixels along their row, and
// are marked: on the room most are the background beside a nearer object, hidden from the right
// camera, and the fill gives most of them their true disparity (5408 of the 7566 filled pixels
// within 1 px after the detail).
TEST(Planes, HolesTakeTheFartherSurfaceBesideThemAndAreMarked) {
  const auto f = Room();
  const PlanesInput in = WithTheFloor(f);
  PlanesOptions o = Options();
  const PlanesResult r = EstimatePlanes(in, o);
  o.fill_holes = false;
  const PlanesResult unfilled = EstimatePlanes(in, o);
  EXPECT_EQ(cv::countNonZero(unfilled.filled), 0);
  long filled = 0, within = 0;
  for (int y = 0; y < f.left.rows; ++y) {
    bool row_has_plane = false;
    for (int x = 0; x < f.left.cols; ++x) row_has_plane |= r.scene.plane_labels(y, x) >= 0;
    for (int x = 0; x < f.left.cols; ++x) {
      const bool on_plane = r.scene.plane_labels(y, x) >= 0;
      ASSERT_EQ(unfilled.scene.plane_labels(y, x), r.scene.plane_labels(y, x));
      if (!on_plane || !std::isfinite(unfilled.disparity_px(y, x))) {
        ASSERT_FALSE(std::isfinite(unfilled.disparity_px(y, x)) && !on_plane);
        // Filled wherever the row has a plane pixel, and marked.
        ASSERT_EQ(r.filled(y, x) != 0, row_has_plane) << x << "," << y;
      } else {
        ASSERT_EQ(r.filled(y, x), 0);
      }
      if (!r.filled(y, x)) continue;
      ++filled;
      ASSERT_TRUE(std::isfinite(r.disparity_px(y, x)) && std::isfinite(r.depth_m(y, x)));
      const float truth = f.disparity_left(y, x);
      within += std::isfinite(truth) && std::abs(r.disparity_px(y, x) - truth) <= 1;
    }
  }
  EXPECT_GT(filled, 1000);
  EXPECT_GT(within, 0.6 * static_cast<double>(filled)) << within << " of " << filled;
}

TEST(Planes, RecoversTheFloorAndTheNearBoxOfARoom) {
  const auto f = Room();
  PlanesInput in;
  in.left = f.left;
  in.right = f.right;
  in.calibration = f.scene.calibration;
  in.ground_in_cam = GroundPlaneFromAttitude(0.25, 0, 0);
  const PlanesResult r = EstimatePlanes(in, Options());
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
  const eval::PlaneMatch* floor = Find(e, "floor");
  ASSERT_NE(floor, nullptr);
  EXPECT_TRUE(floor->found);
  EXPECT_LT(floor->normal_error_deg, 0.01);
  EXPECT_GT(floor->iou, 0.9);
  const eval::PlaneMatch* box = Find(e, "box1.front");
  ASSERT_NE(box, nullptr);
  EXPECT_TRUE(box->found);
  EXPECT_LT(box->normal_error_deg, 5.0);
  EXPECT_LT(box->depth_error_relative, 0.01);
  // The floor is classed as floor and is related to the box at a right angle. (Its transition
  // is not asserted: along the yawed box the boundary mixes the contact edge with occlusion
  // edges, and the median makes it an occlusion; see docs/BENCHMARKS.md.)
  const ScenePlane* est_floor = r.scene.FindPlane(floor->est_id);
  EXPECT_EQ(est_floor->plane_class, PlaneClass::kFloor);
  bool corner = false;
  for (const auto& rel : r.scene.relations) {
    if ((rel.plane_a == floor->est_id && rel.plane_b == box->est_id) ||
        (rel.plane_b == floor->est_id && rel.plane_a == box->est_id)) {
      corner = std::abs(rel.dihedral_deg - 90) < 5;
    }
  }
  EXPECT_TRUE(corner);
  // The fits behind the planes: none for the given ground; the box's on dozens of matched points
  // whose 3D distance to its plane is that of a few hundredths of a pixel at 1.9 m.
  EXPECT_EQ(est_floor->fit_points, 0);
  const ScenePlane* est_box = r.scene.FindPlane(box->est_id);
  EXPECT_GE(est_box->fit_points, 30);
  EXPECT_GE(est_box->fit_inliers, 0.8 * est_box->fit_points);
  EXPECT_LE(est_box->fit_inliers, est_box->fit_points);
  EXPECT_GT(est_box->fit_rms_m, 0);
  EXPECT_LT(est_box->fit_rms_m, 0.01);
  // Its normal's uncertainty from that fit: well under the 5 degrees asserted above.
  EXPECT_GT(est_box->fit_normal_sigma_deg, 0);
  EXPECT_LT(est_box->fit_normal_sigma_deg, 3.0);
  // Dense disparity from the planes: right on the floor.
  int n = 0, ok = 0;
  for (int y = 0; y < f.left.rows; ++y) {
    for (int x = 0; x < f.left.cols; ++x) {
      if (r.scene.plane_labels(y, x) != floor->est_id || f.scene.plane_labels(y, x) != floor->gt_id)
        continue;
      ++n;
      ok += std::abs(r.disparity_px(y, x) - f.disparity_left(y, x)) < 0.5f;
    }
  }
  EXPECT_GT(ok, 0.99 * n);
}

// The largest finite depth of a depth map, metres.
float LargestDepth(const cv::Mat1f& depth_m) {
  float out = 0;
  for (float z : depth_m) {
    if (std::isfinite(z)) out = std::max(out, z);
  }
  return out;
}

double TotalArea(const PlanarScene& s) {
  double out = 0;
  for (const auto& p : s.planes) out += p.area_m2;
  return out;
}

double LargestArea(const PlanarScene& s) {
  double out = 0;
  for (const auto& p : s.planes) out = std::max(out, p.area_m2);
  return out;
}

// The room as `stereoplanes synth` renders it (3x3 samples a pixel): one region there takes a
// plane seen nearly edge-on, whose depth at the far edge of the region grazes to infinity. Its
// pixels beyond twice the farthest supporting point get no depth (without the limit: 1624 m,
// and that plane 156 458 m^2); nothing is reported much beyond the room. (Without the ground
// contacts, which change the planes there, and with the gravity snap's statistical test alone:
// with its allowance per point the plane is snapped upright and reaches 37 m without the limit.
// The case is what the test needs.)
TEST(Planes, NoPixelTakesADepthFarBeyondItsPlanesPoints) {
  synth::SynthOptions so;
  so.supersample = 3;
  const auto f = synth::RenderFrame(synth::MakeScene(so), 0);
  const float gt_max = LargestDepth(f.depth_m);
  PlanesInput in{f.left, f.right, f.scene.calibration, GroundPlaneFromAttitude(0.25, 0, 0)};
  for (double ratio : {2.0, 0.0}) {
    PlanesOptions o = Options();
    o.ground_contact_weight = 0;
    o.line_prior.gravity_snap_chi2_per_point = 0;
    o.max_extrapolation_depth_ratio = ratio;
    const PlanesResult r = EstimatePlanes(in, o);
    if (ratio > 0) {
      EXPECT_LT(LargestDepth(r.depth_m), 1.5f * gt_max);
      EXPECT_LT(LargestArea(r.scene), TotalArea(f.scene));
    } else {
      // The case exists: the limit is what keeps it out.
      EXPECT_GT(LargestDepth(r.depth_m), 10 * gt_max);
    }
  }
}

// Frame 21 of the bench's 30-frame room: the door's region, its own edges hidden by the table
// in front, merged into a group whose plane is the table's side extended, edge-on to the door.
// One region of the group has inliers (of its own fit) that the group's plane passes beyond
// infinity; counted as the farthest supporting point, they lifted the limit, and that plane
// reached 97 000 m^2 and depths of 1277 m. Only the inliers the group's plane explains count now.
TEST(Planes, TheDepthLimitCountsOnlyPointsTheGroupsPlaneExplains) {
  synth::SynthOptions so;
  so.frames = 30;
  const auto f = synth::RenderFrame(synth::MakeScene(so), 21);
  const PlanesResult r = EstimatePlanes(WithTheFloor(f), RangeOf(f));
  // (The limit allows twice the farthest supporting point: the far wall's 5 m.)
  EXPECT_LT(LargestDepth(r.depth_m), 2.2f * LargestDepth(f.depth_m));
  EXPECT_LT(LargestArea(r.scene), TotalArea(f.scene));
}

// The textureless corridor's near door: its only edge off the image border is one vertical
// line, so its points leave it free to turn about that line (42 degrees off without the line
// prior); the prior gives it the walls' orientation, and says so. (With points sampled on
// segments down to 20 degrees. At the default 13 its bottom edge, shallower than 20 degrees on
// the image, has points too: the door is no longer seen along one line, and its own fit is 1.5
// degrees off.)
TEST(Planes, ADoorSeenAlongOneEdgeTakesItsWallsOrientation) {
  const auto f = Corridor();
  const PlanesInput in = WithTheFloor(f);
  PlanesOptions o = RangeOf(f);
  o.boundary.min_segment_angle_deg = 20;
  const PlanesResult r = EstimatePlanes(in, o);
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
  const eval::PlaneMatch* door = Find(e, "door1");
  ASSERT_NE(door, nullptr);
  ASSERT_TRUE(door->found);
  EXPECT_LT(door->normal_error_deg, 1.0);
  EXPECT_LT(door->depth_error_relative, 0.01);
  const ScenePlane* est = r.scene.FindPlane(door->est_id);
  EXPECT_NE(est->orientation, OrientationSource::kMeasured);
  // Its own points, along one line, leave its orientation free, and their fit says so: the
  // least certain normal of the large planes (the walls' 0.1-0.5 degrees). (A statistical
  // figure: its free fit was 42 degrees off, far beyond it.)
  EXPECT_GT(est->fit_normal_sigma_deg, 1.0);
  for (const ScenePlane& p : r.scene.planes) {
    if (p.id != est->id && p.area_px * 20 > f.left.rows * f.left.cols) {
      EXPECT_LT(p.fit_normal_sigma_deg, est->fit_normal_sigma_deg) << p.id;
    }
  }
  o.line_prior.enabled = false;
  const PlanesResult off = EstimatePlanes(in, o);
  const eval::PlaneEvalReport e0 =
      eval::EvaluatePlanes(f.scene, off.scene, eval::PlaneEvalOptions{});
  EXPECT_GT(Find(e0, "door1")->normal_error_deg, 10.0) << "the test needs the prior";
}

// The textureless corridor, layout 5: the near door's only steep edge off the image border is
// one vertical line, matched more than half a pixel off over its lower half, and the line prior
// turned the door about it to a wrong reference's orientation, 31 degrees off. Its bottom edge
// on the floor rises less than 20 degrees on the image (the limit for sampled points before
// session 17): with the limit at 13 degrees (the default) the points sampled along it hold the
// door. Without them, its ground contacts (left out of its fit, a region seen along one line)
// rule out the wrong orientation in the line prior (session 21): either holds it.
TEST(Planes, PointsOnShallowEdgesHoldAPlane) {
  const auto f = Corridor(5);
  PlanesOptions o = RangeOf(f);
  o.boundary.min_segment_angle_deg = 20;
  o.line_prior.max_contact_rms_px = 1e9;  // contacts rule nothing out
  EXPECT_GT(FoundWithTheFloor(f, o, "door1").normal_error_deg, 10.0)
      << "the test needs the shallow edge";
  for (const auto& [angle, contact_rms] : {std::pair{13.0, 1e9}, std::pair{20.0, 0.5}}) {
    o.boundary.min_segment_angle_deg = angle;
    o.line_prior.max_contact_rms_px = contact_rms;
    const eval::PlaneMatch held = FoundWithTheFloor(f, o, "door1");
    ASSERT_TRUE(held.found) << angle;
    EXPECT_LT(held.normal_error_deg, 1.0) << angle;
    EXPECT_LT(held.depth_error_relative, 0.01) << angle;
  }
}

// The textureless room, layout 1: box1's front is seen along its one free vertical edge (the
// image border cuts its other one) and is turned relative to every other plane of the room. The
// line prior gave it the nearest of their orientations, 2 degrees off; the edges its contacts
// found on the floor (0.02 px RMS about the plane through its line that fits them, 0.19 px about
// that orientation) turn it (session 21).
TEST(Planes, ABoxFaceSeenAlongOneEdgeIsTurnedByItsEdgeOnTheFloor) {
  const auto f = RoomLayout(synth::TextureMode::kNone, 1);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch held = FoundWithTheFloor(f, o, "box1.front");
  ASSERT_TRUE(held.found);
  EXPECT_LT(held.normal_error_deg, 1.0);
  EXPECT_LT(held.depth_error_relative, 0.01);
  o.line_prior.contact_fit_min_points = 1 << 20;
  EXPECT_GT(FoundWithTheFloor(f, o, "box1.front").normal_error_deg, 1.5)
      << "the test needs the contacts' fit";
}

// The textureless corridor (layout 2): its east wall recedes along the whole view, matched only
// along a few edges, and its fit was 5.9 degrees off. Its bottom edge on the floor, at the
// floor's disparity, holds it (1.1 degrees). (Since 2026-12-23 the wall's shading bands also join
// the band with the most points as its fragments, which holds it as well: off for the
// counter-test.)
TEST(Planes, AWallStandingOnTheFloorIsHeldByItsContactLine) {
  const auto f = Corridor(2);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch with = FoundWithTheFloor(f, o, "wall_east");
  ASSERT_TRUE(with.found);
  EXPECT_LT(with.normal_error_deg, 1.5);
  EXPECT_LT(with.depth_error_relative, 0.015);
  o.merge.fragment_max_chroma = 0;
  EXPECT_LT(FoundWithTheFloor(f, o, "wall_east").normal_error_deg, 1.5);
  o.ground_contact_weight = 0;
  o.line_prior.gravity_snap_deg = 5;  // at 8 (the default since 2026-12-24) the snap holds it too
  EXPECT_GT(FoundWithTheFloor(f, o, "wall_east").normal_error_deg, 4.0)
      << "the test needs the contact";
}

// The textureless room's second box: its right edge is a table leg's, whose matches move with
// the leg, and the plane through its own left edge and the leg's was 59 degrees off. The leg's
// contour runs on past the box's top edge (a T-junction): the box is behind it, and takes the
// plane along its own edge.
TEST(Planes, ABoxBehindATableLegTakesThePlaneAlongItsOwnEdge) {
  const auto f = RoomLayout(synth::TextureMode::kNone, 1);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch with = FoundWithTheFloor(f, o, "box2.front");
  ASSERT_TRUE(with.found);
  EXPECT_LT(with.normal_error_deg, 1.0);
  EXPECT_LT(with.depth_error_relative, 0.01);
  o.line_prior.occluder_t_junction = false;
  EXPECT_GT(FoundWithTheFloor(f, o, "box2.front").normal_error_deg, 10.0)
      << "the test needs the T-junction";
}

// The room (layout 1, mixed textures): the table's underside and the front of a leg below it
// have one colour and are one region, whose plane is the leg's (its two vertical edges hold
// most of the points); the underside, seen along one receding edge, took it, 88 degrees off.
// The pixels cannot back a split (the underside is textureless in the table's shadow), but
// gravity can: the points the leg's plane leaves out lie along a level line, the leg stands
// upright, and the level plane through that line takes the rest of the region (stage 5b's
// level split). Its fits then only place that orientation.
TEST(Planes, ATableLegAndTheUndersideOfItsColourAreSplitByGravity) {
  const auto f = RoomLayout(synth::TextureMode::kMixed, 1);
  PlanesOptions o = RangeOf(f);
  o.split.level_split = false;
  const PlanesResult joined = EstimatePlanes(WithTheFloor(f), o);
  EXPECT_GT(FoundWithTheFloor(f, o, "table.bottom").normal_error_deg, 45.0)
      << "the test needs the joined region";
  // The pixels' backing waived instead: the same split, but the underside's plane then is
  // fitted freely on the few points its part holds.
  o.split.min_decided_share = 0;
  const eval::PlaneMatch unbacked = FoundWithTheFloor(f, o, "table.bottom");
  ASSERT_TRUE(unbacked.found);
  EXPECT_GT(unbacked.depth_error_relative, 0.02);
  o = RangeOf(f);
  const eval::PlaneMatch split = FoundWithTheFloor(f, o, "table.bottom");
  ASSERT_TRUE(split.found);
  EXPECT_LT(split.normal_error_deg, 0.05);
  EXPECT_LT(split.depth_error_relative, 0.01);
  // Deterministic as the rest: the same input, the same regions and depth.
  const PlanesResult a = EstimatePlanes(WithTheFloor(f), o), b = EstimatePlanes(WithTheFloor(f), o);
  EXPECT_EQ(a.segmentation.regions.size(), joined.segmentation.regions.size() + 1);  // one split
  EXPECT_EQ(cv::countNonZero(a.segmentation.labels != b.segmentation.labels), 0);
  EXPECT_EQ(cv::countNonZero(a.disparity_px != b.disparity_px), 0);
}

// Layout 5: the underside's back edge has 9 points the leg's plane leaves out, fewer than the
// 10 a second surface needs; with gravity fixing the orientation they need only place the line.
TEST(Planes, AFewPointsAlongALevelLinePlaceTheUnderside) {
  const auto f = RoomLayout(synth::TextureMode::kMixed, 5);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch split = FoundWithTheFloor(f, o, "table.bottom");
  ASSERT_TRUE(split.found);
  EXPECT_LT(split.normal_error_deg, 0.05);
  EXPECT_LT(split.depth_error_relative, 0.01);
  o.split.level_split_min_points = 10;
  EXPECT_GT(FoundWithTheFloor(f, o, "table.bottom").normal_error_deg, 45.0)
      << "the test needs the points to be fewer than 10";
}

// The textureless room, layout 5: the leg's plane, extrapolated 180 px, also explains one point
// of the underside's back edge. In the hull of the leg's points it took 5 of the underside's 14
// points, and the level split, which needs the level part to hold 80 % of them, was undone.
TEST(Planes, ALoneLegPointOnTheUndersideDoesNotUndoTheLevelSplit) {
  const auto f = RoomLayout(synth::TextureMode::kNone, 5);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch split = FoundWithTheFloor(f, o, "table.bottom");
  ASSERT_TRUE(split.found);
  EXPECT_LT(split.normal_error_deg, 0.05);
  EXPECT_LT(split.depth_error_relative, 0.01);
  o.split.hull_isolation_px = 0;
  EXPECT_GT(FoundWithTheFloor(f, o, "table.bottom").normal_error_deg, 45.0)
      << "the test needs the lone point in the hull";
}

// The textureless room, layout 8: the points the leg's plane leaves out spread over a band, not
// along one line, so no level plane through a line is offered; their own plane is near level,
// and the level plane that fits them is the underside (90 degrees off and 28 % deep without the
// level split).
TEST(Planes, ALevelBandOfPointsPlacesTheUnderside) {
  const auto f = RoomLayout(synth::TextureMode::kNone, 8);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch split = FoundWithTheFloor(f, o, "table.bottom");
  ASSERT_TRUE(split.found);
  EXPECT_LT(split.normal_error_deg, 0.05);
  EXPECT_LT(split.depth_error_relative, 0.01);
  o.split.level_split = false;
  EXPECT_GT(FoundWithTheFloor(f, o, "table.bottom").normal_error_deg, 45.0);
}

// The strongly textured room, layout 1: the table's underside, seen at a grazing angle from
// below, is one region with the inner faces of two legs, whose edges hold the reliable points; its
// own boundary points span 3-4 px of disparity across a fronto-parallel window, so they match
// about right but rarely reliably, and the region took the legs' upright plane (90 degrees off).
// With gravity, the level plane most of the region's matches off that plane agree on, reliable or
// not, is split off where the pixels decide it (stage 5b, SplitOptions::level_from_unreliable).
TEST(Planes, ATexturedUndersideSeenAtAGrazingAngleIsSplitOffLevel) {
  const auto f = RoomLayout(synth::TextureMode::kStrong, 1);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch split = FoundWithTheFloor(f, o, "table.bottom");
  ASSERT_TRUE(split.found);
  EXPECT_LT(split.normal_error_deg, 0.05);
  EXPECT_LT(split.depth_error_relative, 0.01);
  o.split.level_from_unreliable = false;
  EXPECT_GT(FoundWithTheFloor(f, o, "table.bottom").normal_error_deg, 45.0)
      << "the test needs the legs' plane";
}

// Layout 7 of the same room: the underside's level part and a 103 px fragment of the underside
// with a plane of its own, merged, keep the part's level orientation (merge::LevelRegionOfGroup;
// 1.24 degrees off when the group was refitted freely).
TEST(Planes, AnUndersideMergedWithAFragmentStaysLevel) {
  const auto f = RoomLayout(synth::TextureMode::kStrong, 7);
  const eval::PlaneMatch split = FoundWithTheFloor(f, RangeOf(f), "table.bottom");
  ASSERT_TRUE(split.found);
  EXPECT_LT(split.normal_error_deg, 0.05);
  EXPECT_LT(split.depth_error_relative, 0.01);
}

// The split from all the matches must not take a wall's top edge: in the room's layout 1 (the
// demo), 15 of the 16 points that agree on a
// level plane off the west wall's first plane lie along a piece of the ceiling whose plane that
// is. They are the crease the wall shares with it; split off, a band of 1338 px of the wall took
// the ceiling's plane, and the wall's own plane turned 3.3 -> 9.3 degrees.
TEST(Planes, AWallsTopEdgeOnTheCeilingsPlaneSplitsNoLevelPartOff) {
  const auto f = RoomLayout(synth::TextureMode::kMixed, 1);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch kept = FoundWithTheFloor(f, o, "wall_west");
  ASSERT_TRUE(kept.found);
  EXPECT_LT(kept.normal_error_deg, 5.0);
  o.split.level_unreliable_neighbour_radius_px = 0;  // no point is beside another region
  EXPECT_GT(FoundWithTheFloor(f, o, "wall_west").normal_error_deg, 7.0)
      << "the test needs the false split";
}

// Nor a part its level plane explains worse than the region's plane explains the rest: in the
// room's layout 6, a level plane through a few points of the door's edge took 1600 px of the door
// (such parts cost 15-17 grey levels under their level plane in three other layouts, their rest
// 7-10 under the region's), and the cabinet's side beside it turned 0.7 -> 3.2 degrees.
TEST(Planes, ALevelPartItsPlaneExplainsWorseThanTheRestIsNotSplitOff) {
  const auto f = RoomLayout(synth::TextureMode::kMixed, 6);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch kept = FoundWithTheFloor(f, o, "cabinet.right");
  ASSERT_TRUE(kept.found);
  EXPECT_LT(kept.normal_error_deg, 1.0);
  o.split.level_unreliable_max_cost_ratio = 1e9;  // any cost
  EXPECT_GT(FoundWithTheFloor(f, o, "cabinet.right").normal_error_deg, 2.0)
      << "the test needs the false split";
}

// The textureless room, layout 5: the east wall is one region whose points off its plane (a
// band matched with a bias) agree on another plane, 24 degrees from the first but only 1.1 px
// from it where the two parts would meet: neither a crease nor an occlusion step. The split is
// not made; made, the wall's larger part kept 21 points and a plane 19 degrees off.
TEST(Planes, ASurfaceMatchedWithABiasIsNotSplit) {
  const auto f = RoomLayout(synth::TextureMode::kNone, 5);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch kept = FoundWithTheFloor(f, o, "wall_east");
  ASSERT_TRUE(kept.found);
  EXPECT_LT(kept.normal_error_deg, 2.0);
  o.split.min_cut_step_px = 0;  // every split stands
  EXPECT_GT(FoundWithTheFloor(f, o, "wall_east").normal_error_deg, 10.0)
      << "the test needs the false split";
}

// The arm scene, layout 1, given its table top as the ground: a box's top, uniform, passes the
// global match's SAD test under the table's plane and was labelled table. Its own edges stand
// in front of the table, where no plane beside them explains them, and the check gives it back
// its plane.
TEST(Planes, AUniformBoxTopIsNotTakenForTheTableUnderIt) {
  const auto f = Arm(1);
  const PlanesInput in = WithTheTable(f);
  ASSERT_TRUE(in.ground_in_cam);
  auto found = [&](const PlanesOptions& o) {
    const PlanesResult r = EstimatePlanes(in, o);
    const eval::PlaneEvalReport e =
        eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
    const eval::PlaneMatch* m = Find(e, "object4.top");
    return m && m->found ? *m : eval::PlaneMatch{};
  };
  PlanesOptions o = RangeOf(f);
  o.ground_check.enabled = false;
  EXPECT_FALSE(found(o).found) << "the test needs the box top labelled table";
  o.ground_check.enabled = true;
  const eval::PlaneMatch top = found(o);
  ASSERT_TRUE(top.found);
  EXPECT_LT(top.normal_error_deg, 1.0);
  EXPECT_LT(top.depth_error_relative, 0.01);
}

// A face of a result (by its ground-truth name): the share of its pixels in regions labelled
// ground, and the median disparity error over them.
std::pair<double, double> FaceOnGround(const synth::RenderedFrame& f, const PlanesResult& r,
                                       const std::string& name) {
  const ScenePlane* gp = nullptr;
  for (const auto& p : f.scene.planes) {
    if (p.name == name) gp = &p;
  }
  EXPECT_NE(gp, nullptr) << name;
  if (!gp) return {1.0, 1e9};
  int px = 0, ground = 0;
  std::vector<double> err;
  for (int y = 0; y < f.left.rows; ++y) {
    for (int x = 0; x < f.left.cols; ++x) {
      if (f.scene.plane_labels(y, x) != gp->id) continue;
      ++px;
      ground += r.ground_regions[r.segmentation.labels(y, x)];
      const float d = r.disparity_px(y, x);
      err.push_back(IsValidDisparity(d) ? std::abs(static_cast<double>(d - f.disparity_left(y, x)))
                                        : 1e9);
    }
  }
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  return {static_cast<double>(ground) / px, err[err.size() / 2]};
}

// The arm scene, layout 6, given its table top as the ground: two boxes' fronts, uniform, pass
// the global match's SAD test under the table's plane. Their top and side edges lie on the
// planes of the box's top and side faces, which explain them as they would an occluder's edge;
// only a few points on their other edges stand unexplained in front of the table. The plane of
// all their points in front stands on them, and they are not ground.
TEST(Planes, ABoxFrontMeetingItsSidesIsNotTakenForTheTableUnderIt) {
  const auto f = Arm(6);
  const PlanesInput in = WithTheTable(f);
  ASSERT_TRUE(in.ground_in_cam);
  auto face = [&](const PlanesResult& r, const std::string& name) {
    return FaceOnGround(f, r, name);
  };
  const PlanesOptions o = RangeOf(f);
  PlanesOptions neighbours_only = o;
  neighbours_only.ground_check.fit_with_explained = false;
  neighbours_only.ground_check.explainer_max_chroma = 0;  // (each front has its sides' colour)
  const PlanesResult with = EstimatePlanes(in, o), without = EstimatePlanes(in, neighbours_only);
  for (const char* name : {"object3.front", "object5.front"}) {
    const auto [ground, error] = face(with, name);
    const auto [ground_before, error_before] = face(without, name);
    ASSERT_GT(ground_before, 0.4) << name << ": the test needs the front labelled table";
    EXPECT_LT(ground, 0.05) << name;
    // 1.6 and 0.5 px (5.1 and 1.8 as the table's): the fronts' own points are biased where the
    // face leans back steeply, but they are the face's.
    EXPECT_LT(error, 2.0) << name;
    EXPECT_LT(error, error_before) << name;
  }
}

// The arm scene, layout 7, given its table: box 5's front, uniform, passes the global match's SAD
// test under the table. Its top edge lies on its top face's plane, its bottom edge on the table
// (the contact line), and its right edge, where the right camera sees past it, is matched up to
// 6 px behind the face. The plane of its points in front alone, tilted by that edge, leaves the
// contact line and does not stand; with the points that agree with the table it does, and the
// front is not ground.
TEST(Planes, ABoxFrontIsNotTheTableWhenItsPlaneHoldsItsContactLine) {
  const auto f = Arm(7);
  const PlanesInput in = WithTheTable(f);
  ASSERT_TRUE(in.ground_in_cam);
  auto face = [&](const PlanesResult& r) { return FaceOnGround(f, r, "object5.front"); };
  const PlanesOptions o = RangeOf(f);
  PlanesOptions in_front_only = o;
  in_front_only.ground_check.fit_with_agreeing = false;
  in_front_only.ground_check.explainer_max_chroma = 0;  // (the front has its top's colour too)
  const auto [ground, error] = face(EstimatePlanes(in, o));
  const auto [ground_before, error_before] = face(EstimatePlanes(in, in_front_only));
  ASSERT_GT(ground_before, 0.8) << "the test needs the front labelled table";  // 0.90
  EXPECT_LT(ground, 0.05);
  EXPECT_LT(error, 0.5);         // 0.14 px
  EXPECT_GT(error_before, 1.0);  // 5.7 px: the table's
}

// The textureless room, layout 3: box 1's front is one region with a strip of its left face,
// which recedes from it. The strip's outer edge gives 33 of the region's 66 points, 6-7 px
// behind the front; with the front's right edge they outweighed its bottom edge, and the plane
// through both edges was 38 degrees off. The plane of the region beside it (the rest of the
// strip, and floor in the box's shadow) passes through those points, and the plane of the
// front's other points has them far behind it: they are dropped
// (OwnershipOptions::behind_margin_px).
TEST(Planes, PointsOfASurfaceBehindAFaceDoNotTurnIt) {
  ExpectWithinOnlyWith(RoomLayout(synth::TextureMode::kNone, 3), "box1.front", 10.0,
                       [](PlanesOptions& o) { o.ownership.behind_margin_px = 0; });
}

// The arm scene given its table: `face` is labelled table with `off` applied to the default
// options, and is not ground, its plane its own (median disparity error under 0.5 px, against
// over 2 px as the table's), with the defaults.
void ExpectNotTheTableOnlyWith(int layout, const std::string& face,
                               const std::function<void(PlanesOptions&)>& off) {
  const auto f = Arm(layout);
  const PlanesInput in = WithTheTable(f);
  ASSERT_TRUE(in.ground_in_cam);
  const PlanesOptions o = RangeOf(f);
  PlanesOptions without = o;
  off(without);
  const auto [ground, error] = FaceOnGround(f, EstimatePlanes(in, o), face);
  const auto [ground_before, error_before] = FaceOnGround(f, EstimatePlanes(in, without), face);
  ASSERT_GT(ground_before, 0.8) << face << ": the test needs it labelled table";
  EXPECT_LT(ground, 0.05) << face;
  EXPECT_LT(error, 0.5) << face;
  EXPECT_GT(error_before, 2.0) << face;
}

// The arm scene, layout 5, given its table: box 1's front, uniform and dark red, passes the
// global match's SAD test under the table. Its left edge is cut by the image border and its top
// edge is horizontal (no points); its points in front are those along its crease with its right
// face, which that face's plane explains, as it would the table's edge seen past the box. But
// the front has its right face's colour, not the table's, and is not ground.
TEST(Planes, ABoxFrontOfItsSidesColourWhoseCreaseTheyExplainIsNotTheTable) {
  ExpectNotTheTableOnlyWith(5, "object1.front",
                            [](PlanesOptions& o) { o.ground_check.explainer_max_chroma = 0; });
}

// The arm scene, layout 8, given its table: box 2's front, dark blue, has a little texture of
// its own (3.25, over GroundCheckOptions::max_texture) and still passes the global match's SAD
// test under the table. Not of the table's colour, it is matched for the ground check as a
// uniform region would be, and its edges stand it in front of the table.
TEST(Planes, ABoxFrontOfAnotherColourThanTheTableIsCheckedThoughSlightlyTextured) {
  ExpectNotTheTableOnlyWith(8, "object2.front",
                            [](PlanesOptions& o) { o.ground_check.max_texture_off_colour = 0; });
}

// The arm scene, layout 8: box 5's front and left faces are one colour and one region. The
// region's plane was the table's, through the two faces' bottom edges, and painted both faces
// 87-88 degrees off; the faces' other edges, in front of it, were taken for an occluder's. The
// pair of planes that covers the region's points is the two faces, cut where they meet. (The
// scene has no floor: no ground is given, as in the bench's arm/mixed row.)
TEST(Planes, TwoFacesOfABoxInOneRegionAreSplitAtTheirCrease) {
  const auto f = Arm(8);
  PlanesOptions o = RangeOf(f);
  for (const char* face : {"object5.front", "object5.left"}) {
    const eval::PlaneMatch m = FoundWithTheFloor(f, o, face);
    ASSERT_TRUE(m.found) << face;
    EXPECT_LT(m.normal_error_deg, 1.0) << face;
    EXPECT_LT(m.depth_error_relative, 0.01) << face;
    EXPECT_GT(m.iou, 0.9) << face;
  }
  o.split.other_pair = false;
  EXPECT_GT(FoundWithTheFloor(f, o, "object5.front").normal_error_deg, 45.0)
      << "the test needs the pair";
}

// The arm scene, layout 5: past box 4's front's right edge the right camera sees its right face,
// of the front's colour, as a strip the left image barely shows. The front's points along that
// edge match the right face's far edge, 0.6-8 px behind the front, confidently: with its bottom
// edge they outvoted its left and top edges, and its plane, 90 degrees off, cost more than the
// merge allows (no plane). Without them its plane is the one its other edges give
// (PlanesOptions::silhouette).
TEST(Planes, ABoxFrontWhoseRightEdgeSeesASideFaceKeepsItsPlane) {
  const auto f = Arm(5);
  PlanesOptions o = RangeOf(f);
  const eval::PlaneMatch m = FoundWithTheFloor(f, o, "object4.front");
  ASSERT_TRUE(m.found);
  EXPECT_LT(m.normal_error_deg, 1.0);
  EXPECT_LT(m.depth_error_relative, 0.01);
  o.silhouette.enabled = false;
  const eval::PlaneMatch off = FoundWithTheFloor(f, o, "object4.front");
  EXPECT_FALSE(off.found && off.normal_error_deg < 10.0) << "the test needs the side face's edge";
}

TEST(Planes, OptionsAreChecked) {
  PlanesOptions o;
  EXPECT_NO_THROW(o.Check());
  o.ground_contact_weight = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.ground_contact_step_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.ground_contact_edge_contrast = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.ground_estimate.max_tilt_deg = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_plane_disparity_px = -1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.silhouette.behind_px = -1;
  EXPECT_THROW(o.Check(), Error);
}

TEST(Planes, SameInputSameOutput) {
  const auto f = Room();
  PlanesInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  const PlanesResult a = EstimatePlanes(in, Options()), b = EstimatePlanes(in, Options());
  ASSERT_EQ(a.scene.planes.size(), b.scene.planes.size());
  EXPECT_EQ(cv::countNonZero(a.disparity_px != b.disparity_px), 0);
  for (std::size_t i = 0; i < a.scene.planes.size(); ++i) {
    EXPECT_EQ(a.scene.planes[i].plane_in_cam.normal, b.scene.planes[i].plane_in_cam.normal);
  }
}

TEST(Planes, BadInputIsRefused) {
  const auto f = Room();
  PlanesInput in{f.left, cv::Mat3b(10, 10), f.scene.calibration, std::nullopt};
  EXPECT_THROW(EstimatePlanes(in, Options()), Error);
  in.right = f.right;
  in.calibration.baseline_m = 0;
  EXPECT_THROW(EstimatePlanes(in, Options()), Error);
  EXPECT_THROW(GroundPlaneFromAttitude(-1, 0, 0), Error);
  // An all-black left image is bad input, not an empty scene.
  in.calibration = f.scene.calibration;
  PlanesInput black{cv::Mat3b(f.left.size(), cv::Vec3b(0, 0, 0)), f.right, f.scene.calibration,
                    std::nullopt};
  try {
    EstimatePlanes(black, Options());
    FAIL() << "an all-black image was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
  // A right image that shows something else entirely: no plane, and a clear error.
  in.calibration = f.scene.calibration;
  cv::Mat3b noise(f.left.size());
  cv::randu(noise, 0, 255);
  in.right = noise;
  try {
    const PlanesResult r = EstimatePlanes(in, Options());
    // If anything survives, it must not pass for a good reconstruction of the room.
    const auto e = eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
    EXPECT_LT(e.found, e.summarised);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no plane found"), std::string::npos);
  }
}

// A pair with no disparity: the same image twice is bad input; the image against itself with
// fresh noise (a scene at infinity, or a camera whose other half saw the same view) gives no
// planes and a clear error. (Planes 16 km away with areas of 10^11 m^2 had been reported.)
TEST(Planes, APairWithoutDisparityGivesNoPlanes) {
  const auto f = Room();
  PlanesInput in{f.left, f.left.clone(), f.scene.calibration, std::nullopt};
  try {
    EstimatePlanes(in, Options());
    FAIL() << "the same image twice was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("identical"), std::string::npos) << e.what();
  }
  cv::Mat noise(f.left.size(), CV_16SC3);
  cv::setRNGSeed(7);
  cv::randn(noise, 0, 1.0);
  cv::Mat right;
  cv::add(f.left, noise, right, cv::noArray(), CV_8UC3);
  in.right = right;
  PlanesOptions o = Options();
  try {
    const PlanesResult r = EstimatePlanes(in, o);
    FAIL() << r.scene.planes.size() << " planes from a pair at infinity";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no plane found"), std::string::npos) << e.what();
  }
  // Without the floor on the planes' disparity they come back, beyond any range the pair
  // resolves.
  o.min_plane_disparity_px = 0;
  const PlanesResult all = EstimatePlanes(in, o);
  ASSERT_FALSE(all.scene.planes.empty());
  for (const ScenePlane& p : all.scene.planes) {
    EXPECT_GT(p.distance_m, f.scene.calibration.fx * f.scene.calibration.baseline_m) << p.id;
  }
}

// Without a given ground the pipeline estimates it from the regions' first planes and then runs
// as if it had been given: the room's floor to a few hundredths of a degree and a millimetre,
// and the same floor, box and dense disparity as with the true ground given.
TEST(Planes, EstimatesTheGroundWhenNoneIsGiven) {
  const auto f = Room();
  const Plane truth = WithTheFloor(f).ground_in_cam.value();
  PlanesInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  const PlanesResult r = EstimatePlanes(in, Options());
  ASSERT_TRUE(r.ground_estimated);
  ASSERT_TRUE(r.ground_in_cam);
  EXPECT_LT(r.ground_in_cam->AngleToDeg(truth), 0.05);
  EXPECT_NEAR(r.ground_in_cam->offset_m, truth.offset_m, 0.001);
  EXPECT_LT(r.ground_normal_sigma_deg, 0.05);
  EXPECT_GT(r.ground_estimate_regions.size(), 1u);
  // The scene says so, and its gravity is the estimate's.
  ASSERT_TRUE(r.scene.ground_in_cam);
  EXPECT_TRUE(r.scene.ground_estimated);
  EXPECT_EQ(r.scene.up_in_cam, r.ground_in_cam->normal);
  // The global match ran under it: ground regions, and the right camera's response (the renderer
  // gives the right camera a gain of 1.03).
  EXPECT_GT(std::count(r.ground_regions.begin(), r.ground_regions.end(), true), 0);
  EXPECT_NEAR(r.gain_bias.gain[1], 1.03, 0.01);
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, eval::PlaneEvalOptions{});
  const eval::PlaneMatch* floor = Find(e, "floor");
  ASSERT_NE(floor, nullptr);
  EXPECT_TRUE(floor->found);
  EXPECT_LT(floor->normal_error_deg, 0.05);
  EXPECT_EQ(r.scene.FindPlane(floor->est_id)->plane_class, PlaneClass::kFloor);
  const eval::PlaneMatch* box = Find(e, "box1.front");
  ASSERT_NE(box, nullptr);
  EXPECT_TRUE(box->found);
  EXPECT_LT(box->depth_error_relative, 0.01);
  // Without the estimate (and without a ground) none of that happens.
  PlanesOptions off = Options();
  off.ground_estimate.enabled = false;
  const PlanesResult n = EstimatePlanes(in, off);
  EXPECT_FALSE(n.ground_estimated);
  EXPECT_FALSE(n.ground_in_cam);
  EXPECT_FALSE(n.scene.ground_in_cam);
  EXPECT_EQ(std::count(n.ground_regions.begin(), n.ground_regions.end(), true), 0);
  // The right camera's response then comes from the regions' first planes.
  EXPECT_NEAR(n.gain_bias.gain[1], 1.03, 0.01);
  // A given ground is used as given, and gives the response.
  const PlanesResult g = EstimatePlanes(WithTheFloor(f), Options());
  EXPECT_FALSE(g.ground_estimated);
  EXPECT_FALSE(g.gain_bias_from_planes);
  ASSERT_TRUE(g.ground_in_cam);
  EXPECT_EQ(g.ground_in_cam->normal, truth.normal);
}

// Without a ground plane (none given, and the textureless floor gives none to estimate) the right
// camera's response comes from the regions' first planes. The renderer's 1.03 x - 2 left
// uncompensated is 4 grey levels on the room's bright cabinet, whose edges are then matched
// 0.05-0.1 px off: layout 3's cabinet side 1.8 degrees off without the estimate, within 0.5 with
// it.
TEST(Planes, WithoutAGroundTheRightCamerasResponseComesFromThePlanes) {
  synth::SynthOptions so;
  so.texture = synth::TextureMode::kNone;
  so.seed = 3;
  const auto f = synth::RenderFrame(synth::MakeScene(so), 0);
  const PlanesInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  PlanesOptions o = RangeOf(f);
  const PlanesResult r = EstimatePlanes(in, o);
  ASSERT_FALSE(r.ground_in_cam);
  ASSERT_GT(r.gain_bias.pixels, 10000);
  EXPECT_TRUE(r.gain_bias_from_planes);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(r.gain_bias.gain[c], so.right_gain, 0.005) << c;
    EXPECT_NEAR(r.gain_bias.bias[c], so.right_bias, 0.6) << c;
  }
  auto cabinet = [&](const PlanesResult& res) {
    const eval::PlaneEvalReport e =
        eval::EvaluatePlanes(f.scene, res.scene, eval::PlaneEvalOptions{});
    const eval::PlaneMatch* m = Find(e, "cabinet.right");
    return m && m->found ? *m : eval::PlaneMatch{};
  };
  const eval::PlaneMatch with = cabinet(r);
  ASSERT_TRUE(with.found);
  EXPECT_LT(with.normal_error_deg, 0.5);
  EXPECT_LT(with.depth_error_relative, 0.005);
  o.match.compensate_gain = false;
  const PlanesResult n = EstimatePlanes(in, o);
  EXPECT_EQ(n.gain_bias.pixels, 0);
  const eval::PlaneMatch without = cabinet(n);
  ASSERT_TRUE(without.found);
  EXPECT_GT(without.normal_error_deg, 1.0);
}

// Small spots on a textured wall (red squares 4 cm wide, 10 px, turned 15 degrees about the
// vertical, 8 mm in front: stickers): each fits a plane of its own from its few edge points, not
// the wall's, and too small to be kept (PlanesOptions::min_plane_px). They take the wall's plane,
// which explains their pixels: every pixel of them within 0.5 px of its true disparity. Without
// that, two of the three keep no depth.
TEST(Planes, SmallSpotsTakeThePlaneOfTheWallTheyAreOn) {
  synth::SynthOptions so;
  so.width = 320;
  so.height = 240;
  synth::SynthScene sc = synth::MakeScene(so);
  sc.world_from_cam = {Pose::Identity()};
  sc.surfaces.clear();
  synth::Surface wall;
  wall.name = "wall";
  wall.origin_in_world = {0, 0, 2.0};
  wall.half_u_m = wall.half_v_m = 3;
  wall.texture = synth::Texture::kStrong;
  wall.albedo_bgr = {150, 160, 170};
  sc.surfaces.push_back(wall);
  const double tilt = 15 * std::numbers::pi / 180;
  for (int k = 0; k < 3; ++k) {
    synth::Surface spot;
    spot.name = "spot" + std::to_string(k);
    spot.origin_in_world = {-0.5 + 0.5 * k, 0.1, 2.0 - 0.008};
    spot.u = Eigen::Vector3d(std::cos(tilt), 0, std::sin(tilt));
    spot.half_u_m = spot.half_v_m = 0.02;
    spot.albedo_bgr = {40, 60, 200};
    sc.surfaces.push_back(spot);
  }
  const synth::RenderedFrame f = synth::RenderFrame(sc, 0);
  PlanesOptions o;
  o.match.max_disparity_px = 60;
  o.fill_holes = false;  // the planes' own depth: whether the spots keep theirs
  // Per option: the spots' pixels, those with a disparity, and those within 0.5 px.
  auto spots = [&](const PlanesOptions& po) {
    const PlanesResult r = EstimatePlanes({f.left, f.right, f.scene.calibration, std::nullopt}, po);
    std::array<long, 3> n{};
    for (int y = 0; y < f.left.rows; ++y) {
      for (int x = 0; x < f.left.cols; ++x) {
        if (f.scene.plane_labels(y, x) < 1) continue;
        ++n[0];
        const float d = r.disparity_px(y, x);
        if (!std::isfinite(d)) continue;
        ++n[1];
        n[2] += std::abs(d - f.disparity_left(y, x)) <= 0.5f;
      }
    }
    return n;
  };
  const std::array<long, 3> joined = spots(o);
  ASSERT_GT(joined[0], 200);
  EXPECT_EQ(joined[2], joined[0]);
  o.join_small_planes = false;
  const std::array<long, 3> dropped = spots(o);
  EXPECT_LT(dropped[1], joined[0] / 2);
}

// A real scene: Middlebury 2014's Motorcycle at a quarter of its size, as Debian's
// python3-skimage ships it (`make real-data` puts it in .cache/realdata), without a ground.
// Scored as mbeval.py scores it without a right ground truth (every pixel with ground truth,
// invalid counted as bad, 10 px border): bad1 12.7 % with every pixel given a disparity, better
// than StereoSGBM on the same pair (21.6 %, peer_sgbm.py's settings; the first version of this
// test, session 35: 25.6 %; session 36 20.7 %, docs/BENCHMARKS.md); 13.4 % without the pixels'
// choice of an adjacent plane, 13.7 % without the per-pixel detail, 16.4 % without the holes
// filled (93 % covered), 19.5 % with none of the three (the planes' own disparity). Before the
// three, the planes of regions whose own plane explains them less well than max_region_cost
// dropped (as before session 35) cost 14 points, the shift test for every fallback plane 5; the
// dense maps' later stages recover part of both.
TEST(Planes, RealMotorcycleMostPixelsWithinAPixelWhenPresent) {
  const std::string base = std::string(SP_REAL_DATA_DIR) + "/middlebury2014/Motorcycle-quarter/";
  if (!std::filesystem::exists(base + "disp0.pfm")) {
    GTEST_SKIP() << base << " not present (make real-data fetches it)";
  }
  const cv::Mat l = io::ReadImage(base + "im0.png"), r = io::ReadImage(base + "im1.png");
  const io::CalibrationFile cf = io::ReadCalibrationFile(base + "calib.txt");
  ASSERT_TRUE(cf.rectified);
  StereoCalibration calib = *cf.rectified;
  calib.width = l.cols;
  calib.height = l.rows;
  const cv::Mat1f gt = io::ReadDisparity(base + "disp0.pfm");
  PlanesOptions o;
  o.match.max_disparity_px = calib.ndisp - 1;
  const eval::DisparityEvalOptions eo;
  const eval::DisparityMasks masks = eval::DeriveDisparityMasks(gt, cv::Mat1f(), eo);
  auto score = [&](const PlanesOptions& po) {
    return *eval::EvaluateDisparity(
                gt, EstimatePlanes({l, r, calib, std::nullopt}, po).disparity_px, masks, eo)
                .Find("all");
  };
  const eval::MaskScore s = score(o);
  // StereoSGBM as ../shared/tools/peer_sgbm.py (and bench_planes) runs it.
  const cv::Mat1f peer = eval::PeerSgbmDisparity(l, r, calib.ndisp);
  const double peer_bad1 = eval::EvaluateDisparity(gt, peer, masks, eo).Find("all")->bad_percent[1];
  EXPECT_GT(peer_bad1, 21.0);  // the peer as measured: 21.63 %
  EXPECT_LT(s.bad_percent[1], peer_bad1 - 7);
  EXPECT_GT(s.coverage_percent, 99.0);
  PlanesOptions no_choice = o;
  no_choice.plane_choice.enabled = false;
  EXPECT_GT(score(no_choice).bad_percent[1], s.bad_percent[1] + 0.4);
  PlanesOptions no_detail = o;
  no_detail.detail.enabled = false;
  EXPECT_GT(score(no_detail).bad_percent[1], s.bad_percent[1] + 0.6);
  PlanesOptions no_fill = o;
  no_fill.fill_holes = false;
  EXPECT_GT(score(no_fill).bad_percent[1], s.bad_percent[1] + 2);
  PlanesOptions no_fallback = o;
  no_fallback.merge.max_own_region_cost = o.merge.max_region_cost;
  EXPECT_GT(score(no_fallback).bad_percent[1], s.bad_percent[1] + 5);
  PlanesOptions all_shift_tested = o;
  all_shift_tested.merge.own_plane_exempt_depth_ratio = 1;
  EXPECT_GT(score(all_shift_tested).bad_percent[1], s.bad_percent[1] + 0.5);
}

// A second real scene: Middlebury 2006's Aloe as OpenCV's samples ship it (opencv-doc's full-size
// JPEG pair and left ground truth; `make real-data` puts them in .cache/realdata), brought to the
// third size of the 2006 scenes, its occlusions from the left ground truth
// (eval::DownsamplePair), with a nominal calibration and no ground, as bench_planes scores it:
// bad1 nonocc 7.8 % with every pixel given a disparity, StereoSGBM 24.9 % with 80 %; 11.6 %
// without the pixels' choice of an adjacent plane, 9.7 % without the per-pixel detail (the
// leaves are curved), 10.1 % without the holes filled (95 % covered); with none of the three, the
// planes' own disparity, 16.8 %, and 19.9 % without the small planes joining their neighbours
// (the backdrop's spots). A plant's curved leaves before a patterned backdrop.
TEST(Planes, RealAloeBetterThanStereoSgbmWhenPresent) {
  const std::string base = std::string(SP_REAL_DATA_DIR) + "/opencv-samples/";
  if (!std::filesystem::exists(base + "aloeGT.png")) {
    GTEST_SKIP() << base << " not present (make real-data fetches it)";
  }
  const eval::DownsampledPair p =
      eval::DownsamplePair(io::ReadImage(base + "aloeL.jpg"), io::ReadImage(base + "aloeR.jpg"),
                           io::ReadScaledDisparity(base + "aloeGT.png", 1), cv::Mat1f(), 3);
  ASSERT_EQ(p.left.cols, 427);
  ASSERT_EQ(p.left.rows, 370);
  StereoCalibration calib;
  calib.fx = calib.fy = 1000;
  calib.cx = 0.5 * (p.left.cols - 1);
  calib.cy = 0.5 * (p.left.rows - 1);
  calib.baseline_m = 0.1;
  calib.width = p.left.cols;
  calib.height = p.left.rows;
  PlanesOptions o;
  o.match.max_disparity_px = 80;
  o.ground_estimate.enabled = false;
  const eval::DisparityEvalOptions eo;
  const eval::DisparityMasks masks = eval::DeriveDisparityMasks(p.gt_left, p.gt_right, eo);
  ASSERT_FALSE(masks.nonocc.empty());
  auto score = [&](const PlanesOptions& po) {
    return *eval::EvaluateDisparity(
                p.gt_left, EstimatePlanes({p.left, p.right, calib, std::nullopt}, po).disparity_px,
                masks, eo)
                .Find("nonocc");
  };
  const eval::MaskScore s = score(o);
  const eval::MaskScore peer =
      *eval::EvaluateDisparity(p.gt_left, eval::PeerSgbmDisparity(p.left, p.right, 80), masks, eo)
           .Find("nonocc");
  EXPECT_GT(peer.bad_percent[1], 24.0);  // the peer as measured: 24.88 %
  EXPECT_LT(s.bad_percent[1], peer.bad_percent[1] - 15);
  EXPECT_GT(s.coverage_percent, 99.0);
  PlanesOptions no_choice = o;
  no_choice.plane_choice.enabled = false;
  EXPECT_GT(score(no_choice).bad_percent[1], s.bad_percent[1] + 2.5);
  PlanesOptions no_detail = o;
  no_detail.detail.enabled = false;
  EXPECT_GT(score(no_detail).bad_percent[1], s.bad_percent[1] + 1.5);
  PlanesOptions no_fill = o;
  no_fill.fill_holes = false;
  EXPECT_GT(score(no_fill).bad_percent[1], s.bad_percent[1] + 1.5);
  // The planes alone, with and without the small planes joining their neighbours.
  no_fill.detail.enabled = false;
  const double planes_only = score(no_fill).bad_percent[1];
  no_fill.join_small_planes = false;
  EXPECT_GT(score(no_fill).bad_percent[1], planes_only + 2);
}

TEST(Planes, GroundFromAttitude) {
  const Plane level = GroundPlaneFromAttitude(0.3, 0, 0);
  EXPECT_NEAR(level.normal.y(), -1, 1e-12);
  EXPECT_NEAR(level.offset_m, 0.3, 1e-12);
  const Plane down = GroundPlaneFromAttitude(0.3, 90, 0);  // looking straight down
  EXPECT_NEAR(down.normal.z(), -1, 1e-12);
}

}  // namespace
}  // namespace stereoplanes::planes
