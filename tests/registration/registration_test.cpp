#include "stereoplanes/registration/registration.h"

#include <numbers>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/synth/synth.h"
#include "test_util.h"

namespace stereoplanes::registration {
namespace {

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

// A door 2 cm in front of its wall is a plane of its own in view a and merged into the wall in
// view b (both happen with real segmentations). Both planes of a lie under b's wall and agree with
// it within the tolerance: the wall keeps the pair (the better agreement), and the door does not
// pull the motion 2 cm towards it. Found on the synthetic corridor, where it cost 12 mm.
TEST(Register, ADoorMergedIntoItsWallInOneViewDoesNotTakeTheWallsPair) {
  View a;
  a.scene.calibration = stereoplanes::testing::SmallCalibration();
  const StereoCalibration& c = a.scene.calibration;
  cv::Mat1i& la = a.scene.plane_labels;
  la = cv::Mat1i(240, 320, -1);
  la(cv::Rect(0, 0, 110, 240)).setTo(0);      // left wall
  la(cv::Rect(110, 0, 100, 130)).setTo(1);    // end wall
  la(cv::Rect(110, 130, 100, 110)).setTo(2);  // floor
  la(cv::Rect(210, 0, 110, 240)).setTo(4);    // right wall
  la(cv::Rect(225, 20, 80, 200)).setTo(3);    // the door in it (most of the wall's image)
  const Eigen::Vector3d normals[5] = {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}, {-1, 0, 0}, {-1, 0, 0}};
  const double offsets[5] = {1.0, 6.0, 0.5, 0.98, 1.0};
  for (int id = 0; id < 5; ++id) {
    ScenePlane p;
    p.id = id;
    p.plane_in_cam.normal = normals[id];
    p.plane_in_cam.offset_m = offsets[id];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int y = 0; y < 240; ++y) {
      for (int x = 0; x < 320; ++x) {
        if (la(y, x) != id) continue;
        ++p.area_px;
        sum += c.BackProject(x, y, *p.plane_in_cam.DepthAtPixel(c, x, y));
      }
    }
    p.centroid_in_cam = sum / p.area_px;
    a.scene.planes.push_back(p);
  }
  a.ground_in_cam = a.scene.planes[2].plane_in_cam;
  // b: 5 cm forward, 1 cm sideways, 0.5 deg of yaw; the door's pixels labelled as the wall.
  const Pose b_from_a = Pose::FromRotationTranslation(
      Eigen::AngleAxisd(0.5 * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix(),
      Eigen::Vector3d(-0.01, 0, -0.05));
  View b = a;
  b.scene.plane_labels.setTo(4, b.scene.plane_labels == 3);
  b.scene.planes.erase(b.scene.planes.begin() + 3);
  for (ScenePlane& p : b.scene.planes) {
    p.plane_in_cam = p.plane_in_cam.Transformed(b_from_a);
    p.centroid_in_cam = b_from_a * p.centroid_in_cam;
  }
  b.ground_in_cam = b.scene.planes[2].plane_in_cam;
  for (const bool ground : {true, false}) {
    View va = a, vb = b;
    if (!ground) va.ground_in_cam.reset(), vb.ground_in_cam.reset();
    const RegisterResult r = RegisterViews(va, vb, RegisterOptions{});
    ASSERT_TRUE(r.success) << r.failure;
    for (const PlanePair& p : r.pairs) {
      if (p.b == 4) {
        EXPECT_EQ(p.a, 4) << "the wall's pair, not the door's";
      }
    }
    ExpectNear(r.b_from_a, b_from_a, 0.002, 0.05);
  }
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
}

}  // namespace
}  // namespace stereoplanes::registration
