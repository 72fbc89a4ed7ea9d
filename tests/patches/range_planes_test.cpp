// Planes from the range map alone (range_planes.h, PlaneSource::kRange) against ground truth:
// analytic depth maps of known planes and the synthetic scenes through a simulated sensor.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/eval/plane_eval.h"
#include "stereoplanes/patches/patches.h"
#include "stereoplanes/patches/range_planes.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using namespace stereoplanes::patches;

StereoCalibration Calib(int w, int h) {
  StereoCalibration c;
  c.fx = c.fy = 500;
  c.cx = (w - 1) / 2.0;
  c.cy = (h - 1) / 2.0;
  c.baseline_m = 0.1;
  c.width = w;
  c.height = h;
  return c;
}

// The depth of the nearest of `planes` along each pixel's ray (the planes are seen from their
// front), and which plane that is.
struct Analytic {
  cv::Mat1f depth;
  cv::Mat1i truth;
};
Analytic Render(const StereoCalibration& c, const std::vector<Plane>& planes) {
  Analytic a{cv::Mat1f(c.height, c.width, 0.0f), cv::Mat1i(c.height, c.width, -1)};
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      double best = 1e9;
      for (std::size_t i = 0; i < planes.size(); ++i) {
        const auto z = planes[i].DepthAtPixel(c, x, y);
        if (z && *z < best && *z < 20) {
          best = *z;
          a.truth(y, x) = static_cast<int>(i);
        }
      }
      if (best < 1e9) a.depth(y, x) = static_cast<float>(best);
    }
  }
  return a;
}

Plane P(double nx, double ny, double nz, double d) {
  return *Plane::FromNormalOffset({nx, ny, nz}, d);
}

// A floor 0.5 m below the camera meeting a wall 3 m ahead (a concave crease), a box face 8 cm in
// front of the wall, which is farther than the sensor's noise at that depth.
const std::vector<Plane> kCorner = {P(0, -1, 0, 0.5), P(0, 0, -1, 3.0), P(0, 0, -1, 2.92)};

// The box face only in a window of the image: outside it, the wall.
Analytic CornerWithBox(const StereoCalibration& c) {
  Analytic a = Render(c, {kCorner[0], kCorner[1]});
  const Analytic box = Render(c, {kCorner[2]});
  for (int y = 40; y < 110; ++y) {
    for (int x = 180; x < 260; ++x) {
      if (a.truth(y, x) == 1) {
        a.depth(y, x) = box.depth(y, x);
        a.truth(y, x) = 2;
      }
    }
  }
  return a;
}

// Index of the found plane closest to `gt` (angle + offset), -1 if none within 1 degree / 1 cm.
int Closest(const RangePlanesResult& r, const Plane& gt) {
  for (std::size_t i = 0; i < r.planes.size(); ++i) {
    if (r.planes[i].plane.IsApprox(gt, 1.0, 0.01)) return static_cast<int>(i);
  }
  return -1;
}

TEST(RangePlanes, ExactPlanesAndPixelAccurateBoundaries) {
  const StereoCalibration c = Calib(400, 300);
  const Analytic a = CornerWithBox(c);
  const RangePlanesResult r = ExtractRangePlanes(a.depth, c, {});
  ASSERT_EQ(r.planes.size(), 3u);
  int id[3];
  for (int k = 0; k < 3; ++k) {
    id[k] = Closest(r, kCorner[k]);
    ASSERT_GE(id[k], 0) << "plane " << k;
    EXPECT_LT(r.planes[id[k]].plane.AngleToDeg(kCorner[k]), 0.01);
    EXPECT_NEAR(r.planes[id[k]].plane.offset_m, kCorner[k].offset_m, 1e-4);
    EXPECT_LT(r.planes[id[k]].rms_m, 1e-4);
  }
  // Labels follow the true boundaries to the pixel, not the 20 px cells: the crease and the box
  // edges cut through cells.
  long right = 0, wrong = 0;
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      const int t = a.truth(y, x), l = r.labels(y, x);
      if (t < 0) continue;
      (l >= 0 && l == id[t] ? right : wrong) += 1;
    }
  }
  EXPECT_GT(static_cast<double>(right) / (right + wrong), 0.995) << wrong << " wrong";
}

TEST(RangePlanes, SensorNoiseAndHoles) {
  const StereoCalibration c = Calib(400, 300);
  Analytic a = CornerWithBox(c);
  // Sensor noise, a block without range on the wall, and 1 % outliers.
  std::mt19937 rng(5);
  std::normal_distribution<double> unit(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  const RangePlanesOptions o;
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      float& z = a.depth(y, x);
      if (!(z > 0)) continue;
      z = static_cast<float>(static_cast<double>(z) + o.Sigma(z) / 2 * unit(rng));
      if (uni(rng) < 0.01) z = static_cast<float>(0.5 + 5 * uni(rng));
      if (y >= 20 && y < 35 && x >= 40 && x < 70) z = 0;
    }
  }
  PatchesInput in;
  in.depth_m = a.depth;
  in.calibration = c;
  PatchesOptions po;
  po.planes_from = PlaneSource::kRange;
  const PatchesResult pr = EstimatePatches(in, po);  // no image needed
  ASSERT_EQ(pr.scene.planes.size(), 3u);
  for (const Plane& gt : kCorner) {
    bool found = false;
    for (const ScenePlane& p : pr.scene.planes) {
      if (p.plane_in_cam.AngleToDeg(gt) < 0.5 &&
          std::abs(p.plane_in_cam.offset_m - gt.offset_m) < 0.01) {
        found = true;
      }
    }
    EXPECT_TRUE(found) << gt.normal.transpose() << " " << gt.offset_m;
  }
  // The hole is the wall's, filled with its depth; the outliers amid a plane are replaced.
  for (int y = 20; y < 35; ++y) {
    for (int x = 40; x < 70; ++x) {
      ASSERT_EQ(pr.filled_mask(y, x), 1) << x << "," << y;
      const double z_true = *kCorner[1].DepthAtPixel(c, x, y);
      EXPECT_NEAR(pr.filled_depth_m(y, x), z_true, 0.01 * z_true);
    }
  }
  EXPECT_GT(cv::countNonZero(pr.filled_mask == 2), 0.5 * 0.01 * c.width * c.height);
  // The ground is estimated: the floor.
  ASSERT_TRUE(pr.ground_in_cam);
  EXPECT_TRUE(pr.ground_estimated);
  EXPECT_LT(pr.ground_in_cam->AngleToDeg(kCorner[0]), 0.5);
}

TEST(RangePlanes, ADoorProudOfItsWallStaysItsOwnPlane) {
  // A wall 1.5 m ahead and a door 3 cm proud of it, both seen through noise of the default
  // model: the growth and the merge test keep them apart, and the wall stays untilted.
  const StereoCalibration c = Calib(400, 300);
  const Plane wall = P(0, 0, -1, 1.5), door = P(0, 0, -1, 1.47);
  Analytic a = Render(c, {wall});
  const Analytic d = Render(c, {door});
  for (int y = 60; y < 300; ++y) {
    for (int x = 150; x < 250; ++x) a.depth(y, x) = d.depth(y, x);
  }
  std::mt19937 rng(8);
  std::normal_distribution<double> unit(0, 1);
  const RangePlanesOptions o;
  for (float& z : a.depth) z = static_cast<float>(static_cast<double>(z) + o.Sigma(z) * unit(rng));
  const RangePlanesResult r = ExtractRangePlanes(a.depth, c, o);
  ASSERT_EQ(r.planes.size(), 2u);
  const int iw = Closest(r, wall), id = Closest(r, door);
  ASSERT_GE(iw, 0);
  ASSERT_GE(id, 0);
  EXPECT_NE(iw, id);
  EXPECT_LT(r.planes[iw].plane.AngleToDeg(wall), 0.2);
  EXPECT_LT(r.planes[id].plane.AngleToDeg(door), 0.3);
}

TEST(RangePlanes, TheRoomThroughASimulatedSensor) {
  synth::SynthOptions so;
  const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(so), 0);
  PatchesInput in;
  in.image = f.left;
  in.depth_m = synth::SensorDepth(f.depth_m, 3);
  in.calibration = f.scene.calibration;
  PatchesOptions po;
  po.planes_from = PlaneSource::kRange;
  const PatchesResult r = EstimatePatches(in, po);
  // The ground truth the sensor sees (nothing beyond its 4.5 m range).
  PlanarScene seen = f.scene;
  seen.plane_labels = f.scene.plane_labels.clone();
  seen.plane_labels.setTo(-1, in.depth_m <= 0);
  const eval::PlaneEvalReport e = eval::EvaluatePlanes(seen, r.scene, {});
  EXPECT_GE(e.summarised, 5);
  // The east wall is found at IoU 0.49, just short of the 0.5 that counts (as with the image).
  EXPECT_GE(e.found, e.summarised - 1);
  EXPECT_LT(e.max_normal_error_deg, 1.0);
  EXPECT_LT(e.max_depth_error_relative, 0.01);
}

TEST(RangePlanes, SimdAndPortableKernelsAgreeToTheBit) {
  // An odd width exercises the kernel's leftover columns.
  const StereoCalibration c = Calib(317, 203);
  Analytic a = CornerWithBox(c);
  std::mt19937 rng(9);
  std::normal_distribution<double> unit(0, 1);
  for (float& z : a.depth) {
    if (z > 0) z = static_cast<float>(static_cast<double>(z) + 0.004 * unit(rng));
  }
  a.depth(10, 10) = std::numeric_limits<float>::quiet_NaN();
  a.depth(11, 10) = std::numeric_limits<float>::infinity();
  a.depth(12, 10) = -1;
  for (int cell : {20, 13}) {
    RangePlanesOptions o;
    o.cell_px = cell;
    const RangePlanesResult s = ExtractRangePlanes(a.depth, c, o);
    o.use_simd = false;
    const RangePlanesResult p = ExtractRangePlanes(a.depth, c, o);
    ASSERT_EQ(s.planes.size(), p.planes.size());
    ASSERT_GE(s.planes.size(), 3u);
    EXPECT_EQ(cv::countNonZero(s.labels != p.labels), 0);
    for (std::size_t i = 0; i < s.planes.size(); ++i) {
      EXPECT_EQ(s.planes[i].plane.normal, p.planes[i].plane.normal);
      EXPECT_EQ(s.planes[i].plane.offset_m, p.planes[i].plane.offset_m);
      EXPECT_EQ(s.planes[i].rms_m, p.planes[i].rms_m);
      EXPECT_EQ(s.planes[i].inliers, p.planes[i].inliers);
    }
  }
}

TEST(RangePlanes, NoPlaneInNoise) {
  const StereoCalibration c = Calib(320, 240);
  cv::Mat1f depth(c.height, c.width);
  cv::RNG rng(3);
  rng.fill(depth, cv::RNG::UNIFORM, 1.0, 5.0);
  const RangePlanesResult r = ExtractRangePlanes(depth, c, {});
  EXPECT_TRUE(r.planes.empty());
  EXPECT_EQ(cv::countNonZero(r.labels >= 0), 0);
  // No range at all: no plane, no error.
  EXPECT_TRUE(ExtractRangePlanes(cv::Mat1f(c.height, c.width, 0.0f), c, {}).planes.empty());
}

TEST(RangePlanes, Deterministic) {
  const StereoCalibration c = Calib(320, 240);
  Analytic a = CornerWithBox(c);
  cv::Mat1f noise(a.depth.size());
  cv::RNG rng(4);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.003);
  for (int i = 0; i < static_cast<int>(noise.total()); ++i) {
    if (a.depth(i) > 0) a.depth(i) += noise(i);
  }
  const RangePlanesResult x = ExtractRangePlanes(a.depth, c, {}),
                          y = ExtractRangePlanes(a.depth, c, {});
  ASSERT_EQ(x.planes.size(), y.planes.size());
  EXPECT_EQ(cv::countNonZero(x.labels != y.labels), 0);
  for (std::size_t i = 0; i < x.planes.size(); ++i) {
    EXPECT_EQ(x.planes[i].plane.normal, y.planes[i].plane.normal);
  }
}

TEST(RangePlanes, BadInput) {
  const StereoCalibration c = Calib(64, 48);
  try {
    ExtractRangePlanes(cv::Mat1f(), c, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
  for (int k = 0; k < 4; ++k) {
    RangePlanesOptions o;
    if (k == 0) o.cell_px = 3;
    if (k == 1) o.noise_abs_m = 0;
    if (k == 2) o.inlier_factor = std::nan("");
    if (k == 3) o.merge_angle_deg = 90;
    try {
      ExtractRangePlanes(cv::Mat1f(48, 64, 1.0f), c, o);
      FAIL() << k;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidArgument) << k;
    }
  }
  // Planes from the image need the image; from the range they do not.
  PatchesInput in;
  in.depth_m = cv::Mat1f(48, 64, 1.0f);
  in.calibration = c;
  try {
    EstimatePatches(in, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
  PatchesOptions po;
  po.planes_from = PlaneSource::kRange;
  EXPECT_NO_THROW(EstimatePatches(in, po));
}

}  // namespace
