// Planar patches from an image and range (seed 001) against the synthetic ground truth.
#include <cmath>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using namespace stereoplanes::patches;

synth::RenderedFrame Frame(synth::SceneFamily family, synth::TextureMode texture) {
  synth::SynthOptions o;
  o.family = family;
  o.texture = texture;
  o.width = 320;
  o.height = 240;
  o.fx = 250;
  o.supersample = 1;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

std::optional<Plane> Gt(const synth::RenderedFrame& f, const std::string& name) {
  for (const ScenePlane& p : f.scene.planes) {
    if (p.name == name) return p.plane_in_cam;
  }
  return std::nullopt;
}

TEST(Patches, DenseRangeGivesTheExactPlanes) {
  const auto f = Frame(synth::SceneFamily::kCorridor, synth::TextureMode::kNone);
  PatchesInput in{f.left, f.depth_m, f.scene.calibration, Gt(f, "floor")};
  const PatchesResult r = EstimatePatches(in, {});
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, {});
  EXPECT_GE(e.summarised, 4);
  EXPECT_EQ(e.found, e.summarised);
  EXPECT_LT(e.max_normal_error_deg, 0.5);
  EXPECT_LT(e.max_depth_error_relative, 0.005);
  int vertical = 0;
  for (const RegionFit& g : r.regions) vertical += g.planar && g.vertical_model;
  EXPECT_GT(vertical, 0);  // the walls come from the paper's ground-projection model
  // Each plane reports the fit behind it: on the exact depth nearly every point is an inlier, and
  // the inliers lie within millimetres of the plane (the few that do not lie on it are pixels of
  // the adjoining surface at a corner, inside the inlier band of 1 cm + 1 % of the depth); the
  // same from the range alone.
  PatchesOptions from_range;
  from_range.planes_from = PlaneSource::kRange;
  for (const PatchesResult& res : {r, EstimatePatches(in, from_range)}) {
    ASSERT_FALSE(res.scene.planes.empty());
    for (const ScenePlane& p : res.scene.planes) {
      EXPECT_GT(p.fit_points, 0) << p.id;
      EXPECT_LE(p.fit_inliers, p.fit_points) << p.id;
      EXPECT_GT(p.fit_inliers, 0.9 * p.fit_points) << p.id;
      EXPECT_LT(p.fit_rms_m, 3e-3) << p.id;
      EXPECT_LT(p.fit_normal_sigma_deg, 0.05) << p.id;  // thousands of points within mm
    }
  }
}

TEST(Patches, SparseNoisyRangeWithinTwoDegreesAndFilledWithinTwoPercent) {
  const auto f = Frame(synth::SceneFamily::kRoom, synth::TextureMode::kMixed);
  PatchesInput in{f.left, synth::SparsifyDepth(f.depth_m, 0.1, 0.05, 3), f.scene.calibration,
                  Gt(f, "floor")};
  PatchesOptions o;
  o.min_points = 10;
  const PatchesResult r = EstimatePatches(in, o);
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(f.scene, r.scene, {});
  // At 320x240 one or two small planes lose their region to a neighbour (the bench, at 640x480,
  // finds 9 of 10); the found ones must be right.
  EXPECT_GE(e.found, e.summarised - 2);
  EXPECT_LT(e.max_normal_error_deg, 2.0);
  long covered = 0, within = 0, filled = 0;
  for (int y = 0; y < f.depth_m.rows; ++y) {
    for (int x = 0; x < f.depth_m.cols; ++x) {
      const float z = f.depth_m(y, x);
      if (!std::isfinite(z) || r.scene.plane_labels(y, x) < 0) continue;
      ++covered;
      within += std::abs(r.filled_depth_m(y, x) - z) <= 0.02f * z;
      filled += r.filled_mask(y, x) != 0;
    }
  }
  ASSERT_GT(covered, 0);
  EXPECT_GT(static_cast<double>(within) / covered, 0.9);
  EXPECT_GT(static_cast<double>(filled) / covered, 0.85);  // most had no range
}

TEST(Patches, HolesGetThePlaneDepthAndNonPlanarRegionsKeepTheirPoints) {
  const auto f = Frame(synth::SceneFamily::kCorridor, synth::TextureMode::kNone);
  // A 24x24 hole inside one ground-truth plane nearer than 4 m.
  cv::Rect hole;
  for (int y = 0; y + 24 <= f.depth_m.rows && hole.empty(); y += 8) {
    for (int x = 0; x + 24 <= f.depth_m.cols && hole.empty(); x += 8) {
      const cv::Rect b(x, y, 24, 24);
      const cv::Mat1i l = f.scene.plane_labels(b);
      double zmin, zmax, lmin, lmax;
      cv::minMaxLoc(f.depth_m(b), &zmin, &zmax);
      cv::minMaxLoc(l, &lmin, &lmax);
      if (lmin == lmax && lmin >= 0 && zmax < 4) hole = b;
    }
  }
  ASSERT_FALSE(hole.empty());
  cv::Mat1f depth = f.depth_m.clone();
  depth(hole).setTo(0.0f);
  PatchesInput in{f.left, depth, f.scene.calibration, Gt(f, "floor")};
  const PatchesResult r = EstimatePatches(in, {});
  int checked = 0;
  for (int y = hole.y; y < hole.y + hole.height; ++y) {
    for (int x = hole.x; x < hole.x + hole.width; ++x) {
      if (r.filled_mask(y, x) != 1) continue;
      ++checked;
      EXPECT_NEAR(r.filled_depth_m(y, x), f.depth_m(y, x), 0.005 * double{f.depth_m(y, x)});
    }
  }
  EXPECT_GT(checked, 24 * 24 / 2);
  // Random depths everywhere: nothing is planar and nothing is filled.
  cv::Mat1f noise(f.depth_m.size());
  cv::randu(noise, 0.5, 8.0);
  in.depth_m = noise;
  in.ground_in_cam.reset();
  const PatchesResult n = EstimatePatches(in, {});
  for (const RegionFit& g : n.regions) EXPECT_FALSE(g.planar);
  EXPECT_EQ(cv::countNonZero(n.filled_mask), 0);
  EXPECT_FALSE(n.ground_in_cam);
}

TEST(Patches, AVerticalPatchSupportedOnlyAtItsEndsIsRefused) {
  // One uniform region: a wall at 45 degrees (x + z = 3 m), the floor 0.5 m below the camera.
  StereoCalibration c;
  c.fx = c.fy = 200;
  c.cx = 99.5;
  c.cy = 49.5;
  c.baseline_m = 0.1;
  c.width = 200;
  c.height = 100;
  const cv::Mat3b image(100, 200, cv::Vec3b(120, 140, 160));
  cv::Mat1f depth(100, 200);
  for (int v = 0; v < 100; ++v) {
    for (int u = 0; u < 200; ++u) depth(v, u) = static_cast<float>(3.0 / (c.Ray(u, v).x() + 1));
  }
  const Plane floor = *Plane::FromNormalOffset({0, -1, 0}, 0.5);
  PatchesOptions o;
  o.min_plane_px = 1;
  const PatchesResult whole = EstimatePatches({image, depth, c, floor}, o);
  ASSERT_EQ(whole.regions.size(), 1u);
  EXPECT_TRUE(whole.regions[0].planar);
  EXPECT_LT(whole.regions[0].plane.AngleToDeg(*Plane::FromNormalOffset({1, 0, 1}, -3)), 0.1);
  // The same points at the two ends only (the paper's Fig. 5): no plane.
  cv::Mat1f ends = depth.clone();
  ends(cv::Rect(20, 0, 160, 100)).setTo(0.0f);
  const PatchesResult spurious = EstimatePatches({image, ends, c, floor}, o);
  ASSERT_EQ(spurious.regions.size(), 1u);
  EXPECT_FALSE(spurious.regions[0].planar);
  EXPECT_TRUE(spurious.scene.planes.empty());
}

TEST(Patches, EstimatesTheGroundFromTheRange) {
  const auto f = Frame(synth::SceneFamily::kRoom, synth::TextureMode::kMixed);
  PatchesInput in{f.left, synth::SparsifyDepth(f.depth_m, 0.2, 0.05, 3), f.scene.calibration,
                  std::nullopt};
  const PatchesResult r = EstimatePatches(in, {});
  ASSERT_TRUE(r.ground_in_cam);
  EXPECT_TRUE(r.ground_estimated);
  const Plane floor = *Gt(f, "floor");
  EXPECT_LT(r.ground_in_cam->AngleToDeg(floor), 1.0);
  EXPECT_NEAR(r.ground_in_cam->offset_m, floor.offset_m, 0.01);
  // The scene carries it (planes.json's `ground`, source "estimated").
  ASSERT_TRUE(r.scene.ground_in_cam);
  EXPECT_TRUE(r.scene.ground_estimated);
  EXPECT_EQ(r.scene.ground_in_cam->normal, r.ground_in_cam->normal);
}

TEST(Patches, PlanesAreNotExtrapolatedAlongGrazingRays) {
  // The default room at 640x480: an image region that is mostly ceiling also holds pixels near
  // the ceiling's horizon, where its plane lies hundreds of metres away along the ray. They must
  // not take that depth (nor its footprint in the plane's area).
  synth::SynthOptions so;
  const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(so), 0);
  PatchesInput in{f.left, f.depth_m, f.scene.calibration, std::nullopt};
  const PatchesResult r = EstimatePatches(in, {});
  double far = 0;
  for (const float z : f.depth_m) {
    if (std::isfinite(z)) far = std::max(far, static_cast<double>(z));
  }
  for (int y = 0; y < f.depth_m.rows; ++y) {
    for (int x = 0; x < f.depth_m.cols; ++x) {
      if (r.filled_mask(y, x) != 0) {
        ASSERT_LE(r.filled_depth_m(y, x), 1.25 * far) << x << "," << y;
      }
    }
  }
  for (const ScenePlane& p : r.scene.planes) EXPECT_LT(p.area_m2, 60.0) << p.id;  // a 6x4 m room
}

TEST(Patches, Deterministic) {
  const auto f = Frame(synth::SceneFamily::kRoom, synth::TextureMode::kMixed);
  PatchesInput in{f.left, synth::SparsifyDepth(f.depth_m, 0.1, 0.05, 3), f.scene.calibration,
                  std::nullopt};
  const PatchesResult a = EstimatePatches(in, {}), b = EstimatePatches(in, {});
  ASSERT_EQ(a.scene.planes.size(), b.scene.planes.size());
  for (std::size_t k = 0; k < a.scene.planes.size(); ++k) {
    EXPECT_EQ(a.scene.planes[k].plane_in_cam.normal, b.scene.planes[k].plane_in_cam.normal);
  }
  EXPECT_EQ(cv::countNonZero(a.filled_depth_m != b.filled_depth_m), 0);
}

TEST(Patches, BadInput) {
  const auto f = Frame(synth::SceneFamily::kRoom, synth::TextureMode::kMixed);
  PatchesInput in{f.left, cv::Mat1f(10, 10, 1.0f), f.scene.calibration, std::nullopt};
  try {
    EstimatePatches(in, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("10x10"), std::string::npos);
  }
  in.depth_m = f.depth_m;
  PatchesOptions o;
  o.min_inlier_fraction = 0;
  try {
    EstimatePatches(in, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidArgument);
  }
}

}  // namespace
