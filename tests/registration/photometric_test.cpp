#include "stereoplanes/registration/photometric.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/synth/synth.h"
#include "test_util.h"

namespace stereoplanes::registration {
namespace {

struct Pair {
  synth::RenderedFrame a, b;
  Pose truth;  // b_from_a
};

// Frames 0 and 1 of the textured room (5 cm forward, 0.5 deg of yaw), 320x240.
Pair RoomPair() {
  synth::SynthOptions o;
  o.width = 320;
  o.height = 240;
  o.fx = 250;
  o.supersample = 2;
  o.frames = 2;
  const synth::SynthScene scene = synth::MakeScene(o);
  Pair p{synth::RenderFrame(scene, 0), synth::RenderFrame(scene, 1), {}};
  p.truth = p.b.world_from_cam.Inverse() * p.a.world_from_cam;
  return p;
}

PhotometricInput InputOf(const Pair& p, const Pose& start) {
  return {p.a.left, p.b.left, p.a.depth_m, p.a.scene.calibration, start, std::nullopt};
}

void ExpectNear(const Pose& est, const Pose& truth, double tol_m, double tol_deg) {
  const Pose delta = truth.Inverse() * est;
  EXPECT_LT(delta.translation.norm(), tol_m);
  EXPECT_LT(delta.RotationAngleDeg(), tol_deg);
}

TEST(Photometric, AlignsConsecutiveFramesFromNoMotion) {
  const Pair p = RoomPair();
  const PhotometricResult r = AlignPhotometric(InputOf(p, Pose::Identity()), {});
  ASSERT_TRUE(r.success) << r.failure;
  ExpectNear(r.b_from_a, p.truth, 0.002, 0.05);
  EXPECT_LT(r.final_cost, 0.5 * r.initial_cost);
  EXPECT_GT(r.points, 1000);
  // The textured room fixes every direction to well under a millimetre.
  for (const Eigen::Vector3d d :
       {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()}) {
    EXPECT_LT(r.TranslationSigma(d), 0.001);
  }
  // 3 DOF about the floor's normal: the same motion, no translation along the normal.
  PhotometricInput in = InputOf(p, Pose::Identity());
  for (const auto& pl : p.b.scene.planes) {
    if (pl.name == "floor") in.ground_normal_in_b = pl.plane_in_cam.normal;
  }
  ASSERT_TRUE(in.ground_normal_in_b);
  const PhotometricResult r3 = AlignPhotometric(in, {});
  ASSERT_TRUE(r3.success) << r3.failure;
  ExpectNear(r3.b_from_a, p.truth, 0.002, 0.05);
  EXPECT_LT(r3.TranslationSigma(*in.ground_normal_in_b), 1e-9);
}

TEST(Photometric, AStartADegreeAndSeveralCentimetresOffConverges) {
  const Pair p = RoomPair();
  const Pose off = Pose::FromRotationTranslation(
      Eigen::AngleAxisd(1.0 * std::numbers::pi / 180, Eigen::Vector3d(0.2, 1, 0).normalized())
          .toRotationMatrix(),
      Eigen::Vector3d(0.04, -0.01, 0.05));
  const PhotometricResult r = AlignPhotometric(InputOf(p, off * p.truth), {});
  ASSERT_TRUE(r.success) << r.failure;
  ExpectNear(r.b_from_a, p.truth, 0.002, 0.05);
}

// View b taken with 20 % more gain and 6 grey levels more offset (b' = 1.2 b + 6, so a's
// intensity = b' / 1.2 - 5). Under brightness constancy the alignment from no motion is lost;
// with the brightness transfer estimated it finds the motion and the transfer.
TEST(Photometric, AnExposureChangeIsEstimatedWithTheAffineBrightnessTerm) {
  Pair p = RoomPair();
  cv::Mat brighter;
  p.b.left.convertTo(brighter, -1, 1.2, 6.0);  // saturates at 255 like a sensor
  p.b.left = brighter;
  PhotometricOptions constancy, affine;
  affine.affine_brightness = true;
  const PhotometricResult r0 = AlignPhotometric(InputOf(p, Pose::Identity()), constancy);
  const PhotometricResult r = AlignPhotometric(InputOf(p, Pose::Identity()), affine);
  ASSERT_TRUE(r.success) << r.failure;
  ExpectNear(r.b_from_a, p.truth, 0.002, 0.05);
  EXPECT_NEAR(r.brightness_gain, 1 / 1.2, 0.02);
  EXPECT_NEAR(r.brightness_offset, -6 / 1.2, 3.0);
  // Constancy either fails or lands far off with residuals well above the affine run's.
  if (r0.success) {
    EXPECT_LT(r.residual_sigma, 0.5 * r0.residual_sigma);
    const Pose d0 = p.truth.Inverse() * r0.b_from_a, d = p.truth.Inverse() * r.b_from_a;
    EXPECT_GT(d0.translation.norm(), 0.01);
    std::printf("constancy: %.2f mm %.3f deg, sigma %.2f; affine: %.2f mm %.3f deg, sigma %.2f\n",
                1000 * d0.translation.norm(), d0.RotationAngleDeg(), r0.residual_sigma,
                1000 * d.translation.norm(), d.RotationAngleDeg(), r.residual_sigma);
  }
}

TEST(Photometric, UntexturedImagesGiveAFailureNotAPose) {
  const Pair p = RoomPair();
  PhotometricInput in = InputOf(p, Pose::Identity());
  in.image_a = cv::Mat3b(p.a.left.size(), cv::Vec3b(90, 90, 90));
  in.image_b = in.image_a;
  const PhotometricResult r = AlignPhotometric(in, {});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.failure.find("textured"), std::string::npos) << r.failure;
  EXPECT_TRUE(r.b_from_a.IsApprox(Pose::Identity(), 0, 0));
}

// A fronto-parallel wall 2 m away with vertical stripes only: nothing in the image moves when the
// camera moves up or down, and the alignment must not claim to know that motion.
TEST(Photometric, StripesAlongOneDirectionLeaveTheMotionAlongThemFree) {
  const StereoCalibration c = stereoplanes::testing::SmallCalibration();
  cv::Mat3b a(240, 320), b(240, 320);
  const double shift_px = c.fx * 0.03 / 2.0;  // 3 cm to the left at 2 m
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      auto v = [](double u) {
        return cv::saturate_cast<uchar>(128 + 60 * std::sin(2 * std::numbers::pi * u / 24));
      };
      a(y, x) = cv::Vec3b::all(v(x));
      b(y, x) = cv::Vec3b::all(v(x + shift_px));
    }
  }
  PhotometricInput in{a, b, cv::Mat1f(240, 320, 2.0f), c, Pose::Identity(), std::nullopt};
  const PhotometricResult r = AlignPhotometric(in, {});
  EXPECT_TRUE(!r.success || r.TranslationSigma(Eigen::Vector3d::UnitY()) > 0.01)
      << "sigma along the stripes " << r.TranslationSigma(Eigen::Vector3d::UnitY());
  // With the motion kept level (3 DOF about the vertical) every remaining direction is fixed:
  // b's pixel x shows what a saw at x + 3.75 px: the wall's points lie 3 cm further left (-x)
  // in b's frame, and that is found.
  in.ground_normal_in_b = Eigen::Vector3d(0, -1, 0);
  const PhotometricResult r3 = AlignPhotometric(in, {});
  ASSERT_TRUE(r3.success) << r3.failure;
  EXPECT_NEAR(r3.b_from_a.translation.x(), -0.03, 0.002);
  EXPECT_LT(r3.TranslationSigma(Eigen::Vector3d::UnitX()), 0.001);
}

TEST(Photometric, RefusesBadInput) {
  const Pair p = RoomPair();
  PhotometricInput in = InputOf(p, Pose::Identity());
  in.depth_a = cv::Mat1f(10, 10, 1.f);
  EXPECT_THROW(AlignPhotometric(in, {}), Error);
  in = InputOf(p, Pose::Identity());
  in.image_b = cv::Mat1f(p.a.left.size(), 0.f);
  EXPECT_THROW(AlignPhotometric(in, {}), Error);
  PhotometricOptions o;
  o.levels = 0;
  EXPECT_THROW(AlignPhotometric(InputOf(p, Pose::Identity()), o), Error);
}

}  // namespace
}  // namespace stereoplanes::registration
