#include "stereoplanes/synth/synth.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::synth {
namespace {

SynthOptions Small(SceneFamily family, TextureMode texture = TextureMode::kMixed) {
  SynthOptions o;
  o.family = family;
  o.texture = texture;
  o.width = 200;
  o.height = 150;
  o.fx = 160;
  o.supersample = 2;
  return o;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(Synth, SameSeedGivesIdenticalOutputDifferentSeedDoesNot) {
  const SynthOptions o = Small(SceneFamily::kRoom);
  const RenderedFrame a = RenderFrame(MakeScene(o), 0);
  const RenderedFrame b = RenderFrame(MakeScene(o), 0);
  EXPECT_TRUE(Same(a.left, b.left));
  EXPECT_TRUE(Same(a.right, b.right));
  EXPECT_TRUE(Same(a.disparity_left, b.disparity_left));
  EXPECT_TRUE(Same(a.scene.plane_labels, b.scene.plane_labels));
  SynthOptions other = o;
  other.seed = 2;
  EXPECT_FALSE(Same(a.left, RenderFrame(MakeScene(other), 0).left));
}

// Every labelled pixel's depth is where its viewing ray meets its plane, and the disparity is
// f B / Z: the ground truth is exact, not approximated.
TEST(Synth, GroundTruthDepthDisparityAndPlanesAgree) {
  for (SceneFamily f :
       {SceneFamily::kRoom, SceneFamily::kCorridor, SceneFamily::kWall, SceneFamily::kArm}) {
    const RenderedFrame r = RenderFrame(MakeScene(Small(f)), 0);
    const StereoCalibration& c = r.scene.calibration;
    int checked = 0;
    for (int y = 0; y < r.depth_m.rows; ++y) {
      for (int x = 0; x < r.depth_m.cols; ++x) {
        const int id = r.scene.plane_labels(y, x);
        if (id < 0) continue;
        const ScenePlane* p = r.scene.FindPlane(id);
        ASSERT_NE(p, nullptr);
        const auto z = p->plane_in_cam.DepthAtPixel(c, x, y);
        ASSERT_TRUE(z);
        const double zf = r.depth_m(y, x);
        ASSERT_NEAR(zf, *z, 2e-6 * *z) << ToString(f) << " at " << x << "," << y;
        ASSERT_NEAR(r.disparity_left(y, x), p->disparity.At(x, y),
                    1e-5 * (1 + std::abs(p->disparity.At(x, y))));
        ++checked;
      }
    }
    EXPECT_EQ(checked, r.depth_m.rows * r.depth_m.cols) << ToString(f) << ": every ray hits";
  }
}

// The right image is the left one seen from +baseline: with no noise and no gain difference,
// a left pixel and its match (x - d) in the right image look alike away from edges, and the
// right ground truth agrees with the left one.
TEST(Synth, StereoPairIsGeometricallyConsistent) {
  SynthOptions o = Small(SceneFamily::kRoom, TextureMode::kStrong);
  o.noise_sigma = 0;
  o.right_gain = 1;
  o.right_bias = 0;
  const RenderedFrame r = RenderFrame(MakeScene(o), 0);
  cv::Mat1f grey_l, grey_r;
  cv::Mat g;
  cv::cvtColor(r.left, g, cv::COLOR_BGR2GRAY);
  g.convertTo(grey_l, CV_32F);
  cv::cvtColor(r.right, g, cv::COLOR_BGR2GRAY);
  g.convertTo(grey_r, CV_32F);
  std::vector<float> diffs;
  int consistent = 0, total = 0;
  for (int y = 2; y < o.height - 2; ++y) {
    for (int x = 2; x < o.width - 2; ++x) {
      const float d = r.disparity_left(y, x);
      const float xr = static_cast<float>(x) - d;
      if (xr < 1 || xr > o.width - 2) continue;
      ++total;
      const int xi = static_cast<int>(std::lround(xr));
      if (std::abs(r.disparity_right(y, xi) - d) < 0.5f) {
        ++consistent;
        const int x0 = static_cast<int>(std::floor(xr));
        const float t = xr - static_cast<float>(x0);
        const float v = (1 - t) * grey_r(y, x0) + t * grey_r(y, x0 + 1);
        diffs.push_back(std::abs(v - grey_l(y, x)));
      }
    }
  }
  EXPECT_GT(consistent, 0.85 * total);  // the rest is occluded
  std::nth_element(diffs.begin(), diffs.begin() + diffs.size() / 2, diffs.end());
  EXPECT_LT(diffs[diffs.size() / 2], 2.0f);
}

TEST(Synth, FamiliesShowWhatTheyPromise) {
  const RenderedFrame room = RenderFrame(MakeScene(Small(SceneFamily::kRoom)), 0);
  const ScenePlane* floor = nullptr;
  for (const auto& p : room.scene.planes) {
    if (p.name == "floor") floor = &p;
  }
  ASSERT_NE(floor, nullptr);
  EXPECT_EQ(floor->plane_class, PlaneClass::kFloor);
  EXPECT_NEAR(floor->plane_in_cam.offset_m, 0.25, 1e-9);  // the camera height
  EXPECT_GT(floor->area_px, 0.2 * 200 * 150);
  bool concave_floor_wall = false;
  for (const auto& rel : room.scene.relations) {
    const auto* a = room.scene.FindPlane(rel.plane_a);
    const auto* b = room.scene.FindPlane(rel.plane_b);
    if ((a->name == "floor" && b->name == "wall_north") ||
        (b->name == "floor" && a->name == "wall_north")) {
      concave_floor_wall =
          rel.transition == TransitionType::kConcave && std::abs(rel.dihedral_deg - 90) < 1e-6;
    }
  }
  EXPECT_TRUE(concave_floor_wall);

  // On the wall, the robot's support is the west wall, seen at the bottom of the image.
  const RenderedFrame wall = RenderFrame(MakeScene(Small(SceneFamily::kWall)), 0);
  const ScenePlane* support = wall.scene.FindPlane(wall.scene.plane_labels(149, 100));
  ASSERT_NE(support, nullptr);
  EXPECT_EQ(support->name, "wall_west");
  EXPECT_EQ(support->plane_class, PlaneClass::kWall);
  EXPECT_NEAR(support->plane_in_cam.offset_m, 0.12, 1e-9);

  const RenderedFrame arm = RenderFrame(MakeScene(Small(SceneFamily::kArm)), 0);
  EXPECT_NEAR(arm.scene.calibration.baseline_m, 0.065, 1e-12);
  int objects = 0;
  for (const auto& p : arm.scene.planes)
    objects += p.name.rfind("object", 0) == 0 && p.area_px > 20;
  EXPECT_GE(objects, 5);  // at least one face of each of the five objects
}

double MeanGradient(const cv::Mat3b& img) {
  cv::Mat g, gx;
  cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  cv::Sobel(g, gx, CV_32F, 1, 0);
  return cv::mean(cv::abs(gx))[0];
}

TEST(Synth, TextureModesChangeTheAmountOfTexture) {
  SynthOptions none = Small(SceneFamily::kCorridor, TextureMode::kNone);
  none.noise_sigma = 0;
  SynthOptions strong = none;
  strong.texture = TextureMode::kStrong;
  EXPECT_LT(2.0 * MeanGradient(RenderFrame(MakeScene(none), 0).left),
            MeanGradient(RenderFrame(MakeScene(strong), 0).left));
}

TEST(Synth, SequencesMoveTheCameraAndKeepWorldPlanesFixed) {
  SynthOptions o = Small(SceneFamily::kCorridor);
  o.frames = 3;
  o.step_m = 0.1;
  o.yaw_step_deg = 1.0;
  const SynthScene scene = MakeScene(o);
  ASSERT_EQ(scene.world_from_cam.size(), 3u);
  const RenderedFrame f0 = RenderFrame(scene, 0), f2 = RenderFrame(scene, 2);
  // Two 10 cm steps along a heading that turns by 1 degree in between.
  EXPECT_NEAR((f2.world_from_cam.translation - f0.world_from_cam.translation).norm(), 0.2, 1e-4);
  // A plane seen in both frames maps from one camera frame to the other by the relative pose.
  const Pose c2_from_c0 = f2.world_from_cam.Inverse() * f0.world_from_cam;
  int compared = 0;
  for (const auto& p0 : f0.scene.planes) {
    const ScenePlane* p2 = f2.scene.FindPlane(p0.id);
    if (!p2) continue;
    EXPECT_TRUE(p0.plane_in_cam.Transformed(c2_from_c0).IsApprox(p2->plane_in_cam, 1e-9, 1e-9));
    ++compared;
  }
  EXPECT_GE(compared, 4);
  EXPECT_THROW(RenderFrame(scene, 3), Error);
}

TEST(Synth, OptionsCheckNamesTheField) {
  SynthOptions o;
  o.width = 3;
  try {
    o.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("SynthOptions.width = 3"), std::string::npos);
  }
  o = SynthOptions{};
  o.noise_sigma = std::nan("");
  EXPECT_THROW(o.Check(), Error);
  EXPECT_NO_THROW(SynthOptions{}.Check());
  EXPECT_THROW(SceneFamilyFromString("garden"), Error);
}

}  // namespace
}  // namespace stereoplanes::synth
