#include "stereoplanes/registration/registration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "registration/block_views.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/planes/planes.h"
#include "stereoplanes/synth/synth.h"
#include "test_util.h"

namespace stereoplanes::registration {
namespace {

using stereoplanes::testing::BlockView;
using stereoplanes::testing::CorridorBlocks;
using stereoplanes::testing::CorridorPlanes;
using stereoplanes::testing::Moved;

// Frames k and k + 1 of a rendered sequence (5 cm forward, 0.5 deg of yaw a frame), each turned
// into planar patches from its rendered depth, with the ground the robot knows (its floor).
struct Sequence {
  synth::SynthScene scene;
  std::vector<View> views;
  std::vector<Pose> world_from_cam;
};

Sequence Render(synth::SceneFamily family, int frames) {
  synth::SynthOptions o;
  o.family = family;
  o.width = 320;
  o.height = 240;
  o.fx = 250;
  o.supersample = 2;
  o.frames = frames;
  Sequence s;
  s.scene = synth::MakeScene(o);
  for (int k = 0; k < frames; ++k) {
    const synth::RenderedFrame f = synth::RenderFrame(s.scene, k);
    patches::PatchesInput in;
    in.image = f.left;
    in.depth_m = f.depth_m;
    in.calibration = f.scene.calibration;
    for (const auto& p : f.scene.planes) {
      if (p.name == "floor") in.ground_in_cam = p.plane_in_cam;
    }
    const patches::PatchesResult r = patches::EstimatePatches(in, patches::PatchesOptions{});
    View v;
    v.scene = r.scene;
    v.image = f.left;
    v.depth_m = f.depth_m;
    v.ground_in_cam = in.ground_in_cam;
    s.views.push_back(std::move(v));
    s.world_from_cam.push_back(f.world_from_cam);
  }
  return s;
}

Pose TruthBFromA(const Sequence& s, int a, int b) {
  return s.world_from_cam[b].Inverse() * s.world_from_cam[a];
}

// The bench's textureless corridor sequence (30 frames: its layout depends on the length).
synth::SynthScene StereoCorridor() {
  synth::SynthOptions so;
  so.family = synth::SceneFamily::kCorridor;
  so.texture = synth::TextureMode::kNone;
  so.frames = 30;
  return synth::MakeScene(so);
}

// A rendered frame as the stereo pipeline sees it: `planes` on its pair (searched up to its
// largest true disparity + 10 %, as the bench does), its image, its floor as the ground.
View StereoView(const synth::RenderedFrame& f, planes::PlanesOptions po = {}) {
  std::optional<Plane> ground;
  for (const auto& p : f.scene.planes) {
    if (p.name == "floor") ground = p.plane_in_cam;
  }
  double max_d = 0;
  for (const float d : f.disparity_left) {
    if (std::isfinite(d)) max_d = std::max(max_d, static_cast<double>(d));
  }
  po.match.max_disparity_px = std::min(255, static_cast<int>(1.1 * max_d) + 2);
  View v;
  v.scene = planes::EstimatePlanes({f.left, f.right, f.scene.calibration, ground}, po).scene;
  v.image = f.left;
  v.ground_in_cam = ground;
  return v;
}

// Frames k and k + 1 of the bench's stereo corridor as the stereo pipeline sees them, and the
// true motion between them.
struct StereoPair {
  View v[2];
  Pose truth;
};
StereoPair StereoCorridorPair(int k) {
  const synth::SynthScene scene = StereoCorridor();
  StereoPair p;
  Pose world_from_cam[2];
  for (int i = 0; i < 2; ++i) {
    const synth::RenderedFrame f = synth::RenderFrame(scene, k + i);
    world_from_cam[i] = f.world_from_cam;
    p.v[i] = StereoView(f);
  }
  p.truth = world_from_cam[1].Inverse() * world_from_cam[0];
  return p;
}

void ExpectNear(const Pose& est, const Pose& truth, double tol_m, double tol_deg) {
  const Pose delta = truth.Inverse() * est;
  EXPECT_LT(delta.translation.norm(), tol_m);
  EXPECT_LT(delta.RotationAngleDeg(), tol_deg);
}

TEST(Register, ThreeDofWithTheGroundRecoversTheMotionOfARoom) {
  const Sequence s = Render(synth::SceneFamily::kRoom, 3);
  for (int k = 0; k + 1 < 3; ++k) {
    const RegisterResult r = RegisterViews(s.views[k], s.views[k + 1], RegisterOptions{});
    ASSERT_TRUE(r.success) << r.failure;
    EXPECT_EQ(r.dof, 3);
    EXPECT_GE(r.votes, 3);
    ExpectNear(r.b_from_a, TruthBFromA(s, k, k + 1), 0.01, 0.2);
    EXPECT_LT(r.registration_error_m, 0.01);
    EXPECT_GT(r.error_points, 1000);
  }
  // Two frames apart: a larger motion, the same answer.
  const RegisterResult r = RegisterViews(s.views[0], s.views[2], RegisterOptions{});
  ASSERT_TRUE(r.success) << r.failure;
  ExpectNear(r.b_from_a, TruthBFromA(s, 0, 2), 0.01, 0.2);
}

TEST(Register, SixDofWithoutTheGround) {
  Sequence s = Render(synth::SceneFamily::kRoom, 2);
  for (View& v : s.views) v.ground_in_cam.reset();
  const RegisterResult r = RegisterViews(s.views[0], s.views[1], RegisterOptions{});
  ASSERT_TRUE(r.success) << r.failure;
  EXPECT_EQ(r.dof, 6);
  ExpectNear(r.b_from_a, TruthBFromA(s, 0, 1), 0.01, 0.3);
  // Without colours every pair is a candidate: still found, from geometry alone.
  for (View& v : s.views) v.image.release();
  const RegisterResult g = RegisterViews(s.views[0], s.views[1], RegisterOptions{});
  ASSERT_TRUE(g.success) << g.failure;
  EXPECT_GT(g.candidates, r.candidates);
  ExpectNear(g.b_from_a, TruthBFromA(s, 0, 1), 0.01, 0.3);
}

// Two parallel walls and a floor, seen again after a step along the corridor: every position
// along it explains them. The registration says so instead of returning a pose.
TEST(Register, ACorridorOfParallelWallsIsReportedUnconstrained) {
  View v;
  v.scene.calibration = stereoplanes::testing::SmallCalibration();
  v.scene.plane_labels = cv::Mat1i(240, 320, -1);
  v.scene.plane_labels(cv::Rect(0, 0, 110, 240)).setTo(0);
  v.scene.plane_labels(cv::Rect(210, 0, 110, 240)).setTo(1);
  v.scene.plane_labels(cv::Rect(110, 130, 100, 110)).setTo(2);
  auto add = [&](int id, Eigen::Vector3d n, double d, Eigen::Vector3d centroid) {
    ScenePlane p;
    p.id = id;
    p.plane_in_cam.normal = n;
    p.plane_in_cam.offset_m = d;
    p.centroid_in_cam = centroid;
    p.area_px = cv::countNonZero(v.scene.plane_labels == id);
    v.scene.planes.push_back(p);
  };
  add(0, {1, 0, 0}, 1.0, {-1, 0, 4});
  add(1, {-1, 0, 0}, 1.0, {1, 0, 4});
  add(2, {0, -1, 0}, 0.5, {0, 0.5, 4});
  v.ground_in_cam = v.scene.planes[2].plane_in_cam;
  const View w = v;  // a step along z changes none of these planes
  const RegisterResult r = RegisterViews(v, w, RegisterOptions{});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.failure.find("unconstrained"), std::string::npos) << r.failure;
  EXPECT_GT(std::abs(r.weakest_direction.z()), 0.99) << "free along the corridor";
  // Without the ground (6 DOF) there is no third independent normal at all.
  View v6 = v, w6 = w;
  v6.ground_in_cam.reset();
  w6.ground_in_cam.reset();
  const RegisterResult r6 = RegisterViews(v6, w6, RegisterOptions{});
  EXPECT_FALSE(r6.success);
  EXPECT_NE(r6.failure.find("not determined"), std::string::npos) << r6.failure;
}

// 5 cm forward, 1 cm sideways, 0.5 deg of yaw.
Pose SmallStep() {
  return Pose::FromRotationTranslation(
      Eigen::AngleAxisd(0.5 * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix(),
      Eigen::Vector3d(-0.01, 0, -0.05));
}

// A door 2 cm in front of its wall is a plane of its own in view a and merged into the wall in
// view b (both happen with real segmentations). Both planes of a lie under b's wall and agree with
// it within the tolerance: the wall keeps the pair (the better agreement), and the door does not
// pull the motion 2 cm towards it. Found on the synthetic corridor, where it cost 12 mm.
TEST(Register, ADoorMergedIntoItsWallInOneViewDoesNotTakeTheWallsPair) {
  const Pose b_from_a = SmallStep();
  View a = BlockView(CorridorBlocks(true), CorridorPlanes(0.98));
  // b: the door's pixels labelled as the wall (plane 3 has none).
  View b = BlockView(CorridorBlocks(false), Moved(CorridorPlanes(0.98), b_from_a));
  a.ground_in_cam = a.scene.planes[2].plane_in_cam;
  b.ground_in_cam = b.scene.planes[2].plane_in_cam;
  RegisterOptions o;
  o.point_refine_iterations = 0;  // the plane-based motion itself
  for (const bool ground : {true, false}) {
    View va = a, vb = b;
    if (!ground) va.ground_in_cam.reset(), vb.ground_in_cam.reset();
    const RegisterResult r = RegisterViews(va, vb, o);
    ASSERT_TRUE(r.success) << r.failure;
    for (const PlanePair& p : r.pairs) {
      if (p.b == 4) {
        EXPECT_EQ(p.a, 4) << "the wall's pair, not the door's";
      }
    }
    ExpectNear(r.b_from_a, b_from_a, 0.002, 0.05);
  }
}

// The planes of b carry fit errors (walls 6 mm and 4 mm off) that the plane-based motion takes
// over; the point-to-plane refinement against b's measured points removes them, in 3 and 6 DOF.
TEST(Register, PointToPlaneRefinementRemovesThePlanesFitErrors) {
  const Pose b_from_a = SmallStep();
  View a = BlockView(CorridorBlocks(false), CorridorPlanes(1.0));
  View b = BlockView(CorridorBlocks(false), Moved(CorridorPlanes(1.0), b_from_a));
  // Fit errors of b's planes: moved along their normals by 6 and 4 mm, centroids with them.
  for (const auto& [k, e] : {std::pair{0, 0.006}, std::pair{3, -0.004}}) {  // ids 0, 1, 2, 4
    ScenePlane& p = b.scene.planes[k];
    p.plane_in_cam.offset_m += e;
    p.centroid_in_cam -= e * p.plane_in_cam.normal;
  }
  a.ground_in_cam = a.scene.planes[2].plane_in_cam;
  b.ground_in_cam = b.scene.planes[2].plane_in_cam;
  for (const bool ground : {true, false}) {
    View va = a, vb = b;
    if (!ground) va.ground_in_cam.reset(), vb.ground_in_cam.reset();
    RegisterOptions off;
    off.point_refine_iterations = 0;
    const RegisterResult planes_only = RegisterViews(va, vb, off);
    ASSERT_TRUE(planes_only.success) << planes_only.failure;
    EXPECT_EQ(planes_only.refine_points, 0);
    const Pose e0 = b_from_a.Inverse() * planes_only.b_from_a;
    EXPECT_GT(e0.translation.norm(), 0.003) << "the fit errors show in the plane-based motion";
    const RegisterResult r = RegisterViews(va, vb, RegisterOptions{});
    ASSERT_TRUE(r.success) << r.failure;
    EXPECT_GT(r.refine_points, 1000);
    ExpectNear(r.b_from_a, b_from_a, 0.0005, 0.02);
    EXPECT_LT(r.registration_error_m, planes_only.registration_error_m);
    // Without a's depth there is nothing to refine with.
    va.depth_m.release();
    EXPECT_EQ(RegisterViews(va, vb, RegisterOptions{}).refine_points, 0);
  }
}

// Two views made as `planes` gives them: the range dropped, every vertical plane (not the
// floor, ceiling or table top) turned about the vertical by a Gaussian error of 1 degree and
// moved by one of 2 cm.
void WithStereoPlaneErrors(View (&v)[2], std::mt19937& rng) {
  std::normal_distribution<double> turn(0, 1.0), shift(0, 0.02);
  for (View& view : v) {
    view.depth_m.release();
    view.scene.measured_from = MeasuredFrom::kStereo;
    for (ScenePlane& p : view.scene.planes) {
      if (std::abs(p.plane_in_cam.normal.y()) > 0.5) continue;
      p.plane_in_cam.normal =
          Eigen::AngleAxisd(turn(rng) * std::numbers::pi / 180, Eigen::Vector3d::UnitY()) *
          p.plane_in_cam.normal;
      p.plane_in_cam.offset_m += shift(rng);
      p.centroid_in_cam -= p.plane_in_cam.SignedDistance(p.centroid_in_cam) * p.plane_in_cam.normal;
    }
  }
}

// Planes from stereo disagree between frames by a degree or centimetres. Here every vertical
// plane of two views of the room (from exact range, then the range dropped: the views are as
// `planes` gives them) is turned about the vertical by a Gaussian error of 1 degree and moved by
// one of 2 cm (seeded, 40 draws). At a depth camera's 5 mm scale every pair weighs as an outlier
// and the motion stays with the pairs of its hypothesis; at the scale for views without range
// data, the noise's size, the refinement averages the pairs.
TEST(Register, ViewsWithoutRangeDataTakeTheRefinementScaleOfStereoPlanes) {
  const Sequence s = Render(synth::SceneFamily::kRoom, 2);
  std::mt19937 rng(5);
  constexpr int kDraws = 40;
  double rot[2] = {0, 0}, trans[2] = {0, 0};
  int n[2] = {0, 0};
  for (int draw = 0; draw < kDraws; ++draw) {
    View v[2] = {s.views[0], s.views[1]};
    WithStereoPlaneErrors(v, rng);
    for (const bool stereo_scale : {false, true}) {
      RegisterOptions o;
      o.photometric.iterations = 0;  // the planes' motion alone (the image's: the next test)
      if (!stereo_scale) o.pair_refine_scale_no_range_m = o.pair_refine_scale_m;
      const RegisterResult r = RegisterViews(v[0], v[1], o);
      if (!r.success) continue;
      const Pose delta = TruthBFromA(s, 0, 1).Inverse() * r.b_from_a;
      rot[stereo_scale] += delta.RotationAngleDeg();
      trans[stereo_scale] += delta.translation.norm();
      ++n[stereo_scale];
    }
  }
  ASSERT_EQ(n[0], kDraws);
  ASSERT_EQ(n[1], kDraws);
  std::printf("mean errors over %d draws: rotation %.3f -> %.3f deg, translation %.1f -> %.1f mm\n",
              kDraws, rot[0] / kDraws, rot[1] / kDraws, 1000 * trans[0] / kDraws,
              1000 * trans[1] / kDraws);
  EXPECT_LT(rot[1], 0.95 * rot[0]);      // 0.63 -> 0.59 deg
  EXPECT_LT(trans[1], 0.95 * trans[0]);  // 46.3 -> 42.6 mm
}

// The same planes' errors (1 degree, 2 cm), now with the images: the photometric alignment
// starts from the planes' motion and from no motion, and takes the motion to within a few
// hundredths of a degree and a few millimetres, whatever the planes' error.
TEST(Register, TheImagesCorrectTheMotionOfPlanesWithErrors) {
  const Sequence s = Render(synth::SceneFamily::kRoom, 2);
  std::mt19937 rng(5);
  constexpr int kDraws = 8;
  double rot[2] = {0, 0}, trans[2] = {0, 0};
  for (int draw = 0; draw < kDraws; ++draw) {
    View v[2] = {s.views[0], s.views[1]};
    WithStereoPlaneErrors(v, rng);  // the planes' depth is wrong too
    for (const bool photometric : {false, true}) {
      RegisterOptions o;
      if (!photometric) o.photometric.iterations = 0;
      const RegisterResult r = RegisterViews(v[0], v[1], o);
      ASSERT_TRUE(r.success) << r.failure;
      EXPECT_EQ(r.photometric, photometric);
      const Pose delta = TruthBFromA(s, 0, 1).Inverse() * r.b_from_a;
      rot[photometric] += delta.RotationAngleDeg() / kDraws;
      trans[photometric] += delta.translation.norm() / kDraws;
    }
  }
  std::printf("mean errors over %d draws: rotation %.3f -> %.3f deg, translation %.1f -> %.1f mm\n",
              kDraws, rot[0], rot[1], 1000 * trans[0], 1000 * trans[1]);
  EXPECT_GT(rot[0], 0.3);
  EXPECT_LT(rot[1], 0.05);
  EXPECT_GT(trans[0], 0.01);
  EXPECT_LT(trans[1], 0.003);
}

// A scene that says its planes were measured from range data (a `patches` folder read without its
// depth) is judged as range data: the pairs' refinement scale of range planes and no stereo offset
// model, exactly as a stereo view with those two options set so; marked stereo, or not marked
// (a file written before the field), it takes the stereo scale.
TEST(Register, PlanesMeasuredFromRangeAreJudgedAsRangeDataWithoutTheirDepth) {
  const Sequence s = Render(synth::SceneFamily::kRoom, 2);
  std::mt19937 rng(5);
  View stereo[2] = {s.views[0], s.views[1]};
  WithStereoPlaneErrors(stereo, rng);
  RegisterOptions o;
  o.photometric.iterations = 0;
  View range[2] = {stereo[0], stereo[1]}, unmarked[2] = {stereo[0], stereo[1]};
  for (int i = 0; i < 2; ++i) {
    range[i].scene.measured_from = MeasuredFrom::kRange;
    unmarked[i].scene.measured_from = MeasuredFrom::kUnknown;
  }
  RegisterOptions as_range = o;
  as_range.pair_refine_scale_no_range_m = o.pair_refine_scale_m;
  as_range.max_free_sigma_m = 1e9;
  const RegisterResult r = RegisterViews(range[0], range[1], o);
  const RegisterResult expected = RegisterViews(stereo[0], stereo[1], as_range);
  const RegisterResult as_stereo = RegisterViews(stereo[0], stereo[1], o);
  const RegisterResult old_file = RegisterViews(unmarked[0], unmarked[1], o);
  ASSERT_TRUE(r.success && expected.success && as_stereo.success && old_file.success);
  EXPECT_EQ(r.b_from_a.translation, expected.b_from_a.translation);
  EXPECT_EQ(r.b_from_a.rotation.coeffs(), expected.b_from_a.rotation.coeffs());
  EXPECT_GT((r.b_from_a.translation - as_stereo.b_from_a.translation).norm(), 1e-6)
      << "the test needs the two scales to give different motions";
  EXPECT_EQ(old_file.b_from_a.translation, as_stereo.b_from_a.translation);
  EXPECT_EQ(r.weakest_sigma_m, 0) << "no stereo offset model for range planes";
  EXPECT_GT(as_stereo.weakest_sigma_m, 0);
}

// Frames 1 and 2 of the bench's room with a simulated structured-light sensor's range (the
// bench's draw): the point refinement fits the range's noise, and the image pins the motion
// better. The registration error, a mean over 40 000 noisy points, rises by 0.3 % under the
// aligned motion, which a strict comparison refused (5.6 mm and 0.09 degrees off).
TEST(Register, AnAlignmentWithinTheNoiseOfTheRegistrationErrorIsKept) {
  synth::SynthOptions so;
  so.frames = 30;
  const synth::SynthScene scene = synth::MakeScene(so);
  View v[2];
  Pose world_from_cam[2];
  for (int k = 1; k <= 2; ++k) {
    const synth::RenderedFrame f = synth::RenderFrame(scene, k);
    patches::PatchesInput in;
    in.image = f.left;
    in.depth_m = synth::SensorDepth(f.depth_m, 200 + k);
    in.calibration = f.scene.calibration;
    for (const auto& p : f.scene.planes) {
      if (p.name == "floor") in.ground_in_cam = p.plane_in_cam;
    }
    View& view = v[k - 1];
    view.scene = patches::EstimatePatches(in, patches::PatchesOptions{}).scene;
    view.image = f.left;
    view.depth_m = in.depth_m;
    view.ground_in_cam = in.ground_in_cam;
    world_from_cam[k - 1] = f.world_from_cam;
  }
  const Pose truth = world_from_cam[1].Inverse() * world_from_cam[0];
  for (const double rise : {0.05, 0.0}) {
    RegisterOptions o;
    o.photometric_max_error_rise = rise;
    const RegisterResult r = RegisterViews(v[0], v[1], o);
    ASSERT_TRUE(r.success) << r.failure;
    const Pose delta = truth.Inverse() * r.b_from_a;
    if (rise > 0) {
      EXPECT_TRUE(r.photometric);
      EXPECT_LT(delta.translation.norm(), 0.001);
      EXPECT_LT(delta.RotationAngleDeg(), 0.02);
    } else {
      EXPECT_FALSE(r.photometric);  // the case exists: the strict comparison refuses it
      EXPECT_GT(delta.translation.norm(), 0.003);
    }
  }
  RegisterOptions bad;
  bad.photometric_max_error_rise = -0.1;
  EXPECT_THROW(bad.Check(), Error);
}

// The corridor without its end wall: its walls and floor leave the motion along it free. The
// planes alone report that; with the images (the doors' and the floor's edges move in the
// image) the photometric alignment determines it.
TEST(Register, TheImagesDetermineWhatTheCorridorsPlanesLeaveFree) {
  const Sequence s = Render(synth::SceneFamily::kCorridor, 2);
  View v[2] = {s.views[0], s.views[1]};
  for (View& view : v) {
    view.depth_m.release();
    std::vector<ScenePlane> kept;
    for (const ScenePlane& p : view.scene.planes) {
      if (std::abs(p.plane_in_cam.normal.z()) > 0.3) {
        view.scene.plane_labels.setTo(-1, view.scene.plane_labels == p.id);
      } else {
        kept.push_back(p);
      }
    }
    view.scene.planes = kept;
  }
  RegisterOptions off;
  off.photometric.iterations = 0;
  const RegisterResult r0 = RegisterViews(v[0], v[1], off);
  ASSERT_FALSE(r0.success);
  EXPECT_TRUE(r0.unconstrained) << r0.failure;
  EXPECT_GT(std::abs(r0.weakest_direction.z()), 0.9);
  const RegisterResult r = RegisterViews(v[0], v[1], RegisterOptions{});
  ASSERT_TRUE(r.success) << r.failure;
  EXPECT_TRUE(r.photometric);
  EXPECT_FALSE(r.unconstrained);
  EXPECT_LT(r.photometric_sigma_m, 0.005);
  ExpectNear(r.b_from_a, TruthBFromA(s, 0, 1), 0.005, 0.05);
}

// Frames 9, 10 and 11 of the textureless corridor at the bench's 640x480, each seen by the
// stereo pipeline (no range data). Pair 10-11's planes pair wrongly (their motion 5.5 deg and
// 45 cm off) and leave a direction free, and the photometric runs from the planes' motion and
// from no motion do not agree: without a prediction the pair must not return a pose unless it is
// right. With the motion of pair 9-10 as registered (constant velocity, as mapping::BuildMap
// predicts) the pair registers to the true motion. (Before the coarse levels were checked
// against the finer ones, the run from that prediction walked off on the blurred third level.)
TEST(Register, APredictedMotionRegistersACorridorPairWhosePlanesPairWrongly) {
  const synth::SynthScene scene = StereoCorridor();
  View v[3];
  std::vector<Pose> world_from_cam;
  for (int k = 9; k <= 11; ++k) {
    const synth::RenderedFrame f = synth::RenderFrame(scene, k);
    world_from_cam.push_back(f.world_from_cam);
    v[k - 9] = StereoView(f);
  }
  const RegisterResult previous = RegisterViews(v[0], v[1], RegisterOptions{});
  ASSERT_TRUE(previous.success) << previous.failure;
  const Pose truth = world_from_cam[2].Inverse() * world_from_cam[1];
  const RegisterResult r0 = RegisterViews(v[1], v[2], RegisterOptions{});
  if (r0.success) ExpectNear(r0.b_from_a, truth, 0.005, 0.05);
  const RegisterResult r = RegisterViews(v[1], v[2], RegisterOptions{}, previous.b_from_a);
  ASSERT_TRUE(r.success) << r.failure;
  EXPECT_TRUE(r.photometric);
  ExpectNear(r.b_from_a, truth, 0.005, 0.05);
  // A prediction that also lifts the camera 3 cm and tilts it 1 deg (odometry's, say): in 3 DOF
  // its part about and across the ground is the start, and the result is the same (from the
  // prediction as given, which the 3 DOF steps cannot level, the pair did not register).
  const Eigen::Vector3d n = v[2].ground_in_cam->normal;
  Pose tilted = previous.b_from_a;
  tilted.translation += 0.03 * n;
  tilted.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 180, n.unitOrthogonal())) *
      tilted.rotation;
  const RegisterResult rt = RegisterViews(v[1], v[2], RegisterOptions{}, tilted);
  ASSERT_TRUE(rt.success) << rt.failure;
  EXPECT_LT(std::abs(n.dot(rt.b_from_a.translation)), 1e-9);
  ExpectNear(rt.b_from_a, truth, 0.005, 0.05);
}

// Frames 17 and 18 of the textureless corridor seen in stereo, with the shallow boundary
// segments sampled (`planes --segment-angle 13`): the winning hypothesis put the motion 2.9 m
// along the corridor, and the two walls, 1 degree from parallel as fitted, carried that into
// the other directions: 39 mm across the corridor (found when the map took the free component
// from its velocity). An unconstrained motion is now solved again with its free component held
// at the predicted motion's (none: at no motion), and is right across the free direction: 2-3
// mm, and 5-6 mm since frame 18's east wall is turned by its edge on the floor (session 21: 2.4
// -> 0.5 degrees off, frame 17's is 0.8), the error of the two frames' planes.
TEST(Register, AnUnconstrainedMotionIsRightAcrossItsFreeDirection) {
  const synth::SynthScene scene = StereoCorridor();
  planes::PlanesOptions po;
  po.boundary.min_segment_angle_deg = 13;  // as found (the default since)
  // As found, too: without points on the outlines of holes (the default since 2026-12-23). With
  // them frame 17's east wall moves by 1.5 mm (it is 4.7 cm off the truth either way), the vote
  // then prefers another pairing of the east side's planes, and the motion is 19 mm off across
  // the free direction instead of 5 mm: this pair's planes leave the choice nearly tied, which is
  // the planes' accuracy, not the free direction's handling that this test is about.
  po.boundary.min_hole_perimeter_px = 1 << 20;
  // Likewise without the penalty for ground contacts in front of a plane (the default since
  // 2026-12-24): 25 mm across with it, by the same near tie.
  po.fit.contact_front_penalty = 0;
  // And the gravity snap at 5 degrees (8 since 2026-12-24): at 8 a door plane and the corridor's
  // end wall 18 m away pair up too, and the walls pair differently. The far planes are the next
  // test's; with them the motion is 19 mm off across, from the west wall's planes, which are
  // 6 cm apart in the two frames.
  po.line_prior.gravity_snap_deg = 5;
  View v[2];  // with their images: the candidate pairs' colours
  std::vector<Pose> world_from_cam;
  for (int k = 16; k <= 18; ++k) {
    const synth::RenderedFrame f = synth::RenderFrame(scene, k);
    world_from_cam.push_back(f.world_from_cam);
    if (k > 16) v[k - 17] = StereoView(f, po);
  }
  RegisterOptions ro;
  ro.photometric.iterations = 0;  // the planes alone
  const Pose truth = world_from_cam[2].Inverse() * world_from_cam[1];
  const Pose previous = world_from_cam[1].Inverse() * world_from_cam[0];
  auto centre = [](const Pose& p) -> Eigen::Vector3d {
    return -(p.RotationMatrix().transpose() * p.translation);  // b's position in a
  };
  for (const bool predict : {false, true}) {
    SCOPED_TRACE(predict ? "with the last step as the prediction" : "without a prediction");
    const RegisterResult r =
        RegisterViews(v[0], v[1], ro, predict ? std::optional<Pose>(previous) : std::nullopt);
    ASSERT_FALSE(r.success);
    ASSERT_TRUE(r.unconstrained) << r.failure;
    const Eigen::Vector3d u = r.weakest_direction.normalized();
    EXPECT_GT(std::abs(u.z()), 0.98) << "free along the corridor";
    const Eigen::Vector3d e = centre(r.b_from_a) - centre(truth);
    EXPECT_LT((e - e.dot(u) * u).norm(), 0.008) << "across the free direction";
    // Along it: the prediction's component, or none.
    EXPECT_NEAR(centre(r.b_from_a).dot(u), predict ? centre(previous).dot(u) : 0.0, 0.002);
  }
}

// The stereo corridor's frames 17 and 18 with today's planes: besides the walls and the floor, a
// door 10 m away and the end wall 18 m away pair up, and they fix the motion along the corridor
// (a share of 0.34 of the constraint). But a plane from stereo that far is known only to
// decimetres (the end wall's offset is 0.37 m apart in the two frames), and from the planes
// alone the motion came out 0.5 m off, reported as a success. The direction is unconstrained,
// and the motion is solved across it.
TEST(Register, ADirectionOnlyFarStereoPlanesFixIsUnconstrained) {
  const StereoPair pair = StereoCorridorPair(17);
  const View(&v)[2] = pair.v;
  const Pose& truth = pair.truth;
  RegisterOptions ro;
  ro.photometric.iterations = 0;  // the planes alone
  auto centre = [](const Pose& p) -> Eigen::Vector3d {
    return -(p.RotationMatrix().transpose() * p.translation);
  };
  const RegisterResult r = RegisterViews(v[0], v[1], ro);
  ASSERT_FALSE(r.success);
  ASSERT_TRUE(r.unconstrained) << r.failure;
  EXPECT_GT(r.weakest_share, ro.min_constraint) << "the test needs a direction the share passes";
  EXPECT_GT(r.weakest_sigma_m, ro.max_free_sigma_m);
  EXPECT_NE(r.failure.find("far planes"), std::string::npos) << r.failure;
  const Eigen::Vector3d u = r.weakest_direction.normalized();
  EXPECT_GT(std::abs(u.z()), 0.98) << "free along the corridor";
  const Eigen::Vector3d e = centre(r.b_from_a) - centre(truth);
  // 18 mm: the west wall's planes are 6 cm apart in the two frames, the east wall's 5 mm.
  EXPECT_LT((e - e.dot(u) * u).norm(), 0.025) << "across the free direction";
  EXPECT_LT((truth.Inverse() * r.b_from_a).RotationAngleDeg(), 0.3);
  // Without the test the same planes give a success a decimetre and more off.
  ro.max_free_sigma_m = 1e9;
  const RegisterResult wrong = RegisterViews(v[0], v[1], ro);
  ASSERT_TRUE(wrong.success) << wrong.failure;
  EXPECT_GT((centre(wrong.b_from_a) - centre(truth)).norm(), 0.1);
}

// The bench's stereo corridor, frames 27 -> 28, planes alone: the east wall of frame 27 is 12 cm
// off, and the motion its pair proposes is refined with the west wall, the ceiling, the floor and a
// box face 3.6 m away whose yaw is 5 degrees apart in the two frames. The refined motion turns
// the west wall's pair 3.4 degrees apart, outside the 3 degree gate, and that pair was the only
// one fixing the motion across the corridor. Counted, it made a success 3.4 degrees and 18 cm
// off; the pairs that agree with the refined motion leave that direction free.
TEST(Register, APairTheRefinedMotionTurnsOutsideTheGateFixesNothing) {
  const auto [v, truth] = StereoCorridorPair(27);
  RegisterOptions ro;
  ro.photometric.iterations = 0;  // the planes alone
  const RegisterResult r = RegisterViews(v[0], v[1], ro);
  EXPECT_FALSE(r.success && (truth.Inverse() * r.b_from_a).RotationAngleDeg() > 1)
      << "a success 1 degree and more off";
  ASSERT_FALSE(r.success);
  EXPECT_TRUE(r.unconstrained) << r.failure;
  EXPECT_GT(std::abs(r.weakest_direction.x()), 0.98) << "free across the corridor";
  for (const PlanePair& p : r.pairs) EXPECT_LE(p.angle_deg, ro.agree_angle_deg);
  // The images determine it, from the motion predicted by the last pair's (the sequence moves at
  // a constant velocity: the true motion).
  const RegisterResult aligned = RegisterViews(v[0], v[1], RegisterOptions{}, truth);
  ASSERT_TRUE(aligned.success) << aligned.failure;
  ExpectNear(aligned.b_from_a, truth, 0.01, 0.2);
}

TEST(Register, RefusesViewsWithoutLabelsAndBadOptions) {
  View a, b;
  EXPECT_THROW(RegisterViews(a, b, RegisterOptions{}), Error);
  RegisterOptions o;
  o.min_agreeing = 1;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.max_colour_distance = 2;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.point_refine_max_m = 0;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.samples_per_patch = 0;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.sample_step_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.max_free_sigma_m = 0;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.stereo_disparity_sigma_px = -1;
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.pair_refine_scale_m = std::nan("");
  EXPECT_THROW(o.Check(), Error);
  o = RegisterOptions{};
  o.point_refine_min_points = 0;
  EXPECT_THROW(o.Check(), Error);
  EXPECT_NO_THROW(RegisterOptions{}.Check());
}

}  // namespace
}  // namespace stereoplanes::registration
