// The ranging pipeline on the synthetic ranging layout (seed 002's set-up), against the rendered
// ground truth.
#include <string>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "stereoplanes/range/range.h"
#include "stereoplanes/synth/synth.h"

namespace {

using namespace stereoplanes;
using namespace stereoplanes::range;

synth::RenderedFrame View(double distance_m) {
  synth::SynthOptions o;
  o.family = synth::SceneFamily::kArm;
  o.object_distance_m = distance_m;
  o.supersample = 2;
  return synth::RenderFrame(synth::MakeScene(o), 0);
}

// The ranged object whose left centroid lies on the named ground-truth object's surfaces.
const RangedObject* Object(const RangeResult& r, const synth::RenderedFrame& f,
                           const std::string& name) {
  for (const RangedObject& o : r.objects) {
    const Eigen::Vector2d c = o.visible_centroid_left;
    const int id = f.scene.plane_labels(static_cast<int>(c.y()), static_cast<int>(c.x()));
    for (const ScenePlane& p : f.scene.planes) {
      if (p.id == id && p.name.rfind(name + ".", 0) == 0) return &o;
    }
  }
  return nullptr;
}

double FrontDepth(const synth::RenderedFrame& f, const std::string& name) {
  for (const ScenePlane& p : f.scene.planes) {
    if (p.name == name + ".front") return p.centroid_in_cam.z();
  }
  return 0;
}

TEST(Range, RangesTheObjectsOfTheSyntheticSetUp) {
  const synth::RenderedFrame f = View(0.45);
  RangeInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  const RangeResult r = MeasureRanges(in, {});
  const RangedObject* target = Object(r, f, "object1");
  ASSERT_NE(target, nullptr);
  ASSERT_TRUE(target->range_geometry_m);
  EXPECT_NEAR(*target->range_geometry_m, 0.45, 0.45 * 0.01);
  EXPECT_NEAR(*target->range_m, *target->range_geometry_m, 1e-12);
  EXPECT_FALSE(target->touches_border);
  EXPECT_NEAR(target->row_offset_px, 0, 0.5);
  EXPECT_NEAR(target->disparity_euclidean_px, std::abs(target->disparity_centroid_px), 0.05);
  ASSERT_TRUE(target->position_in_cam);
  EXPECT_NEAR(target->position_in_cam->x(), 0.0325, 0.005);  // centred between the cameras
  EXPECT_GT(*target->range_sigma_m, 0);
  EXPECT_LT(*target->range_sigma_m, 0.005);

  const RangedObject* cut = Object(r, f, "object3");
  ASSERT_NE(cut, nullptr);
  EXPECT_TRUE(cut->touches_border);
  // The plain centroids are biased by the cut; the mutually visible ones are not.
  const double truth = f.scene.calibration.DisparityFromDepth(FrontDepth(f, "object3"));
  EXPECT_GT(std::abs(cut->disparity_centroid_px - truth), 5);
  EXPECT_NEAR(cut->disparity_px, truth, 0.5);
  EXPECT_LT(cut->visible_fraction_left, 0.8);
}

TEST(Range, ThePapersPlainCentroidDifference) {
  const synth::RenderedFrame f = View(0.45);
  RangeInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  RangeOptions o;
  o.visibility_iterations = 0;
  o.subpixel_edges = false;
  const RangeResult r = MeasureRanges(in, o);
  ASSERT_FALSE(r.objects.empty());
  bool warned_cut = false;
  for (const RangedObject& obj : r.objects) {
    EXPECT_DOUBLE_EQ(obj.disparity_px, obj.disparity_centroid_px);
    EXPECT_EQ(obj.edge_rows, 0);
    if (obj.touches_border) {
      // Its plain centroids are off by tens of pixels, and the uncertainty says so.
      const double truth = f.scene.calibration.DisparityFromDepth(FrontDepth(f, "object3"));
      EXPECT_GE(obj.disparity_sigma_px, 0.5 * std::abs(obj.disparity_px - truth));
    }
  }
  for (const std::string& w : r.warnings) warned_cut |= w.find("plain centroids") != w.npos;
  EXPECT_TRUE(warned_cut);
}

TEST(Range, CurveRangesWarnWhenExtrapolated) {
  const synth::RenderedFrame f = View(0.45);
  // A curve calibrated on 10-20 px only (the objects here are at 45-80 px).
  std::vector<RangeSample> s;
  for (double d = 10; d <= 20; d += 2) s.push_back({d, 32.5 / d});
  RangeInput in{f.left, f.right, std::nullopt, FitRangeCurve(s, {})};
  const RangeResult r = MeasureRanges(in, {});
  ASSERT_FALSE(r.objects.empty());
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("outside the curve's calibrated range [10.00, 20.00] px"),
            std::string::npos)
      << r.warnings[0];
  for (const RangedObject& obj : r.objects) {
    EXPECT_TRUE(obj.extrapolated);
    ASSERT_TRUE(obj.range_curve_m);  // answered, with the warning
    EXPECT_FALSE(obj.range_geometry_m);
    EXPECT_FALSE(obj.position_in_cam);  // no intrinsics
  }
}

TEST(Range, Deterministic) {
  const synth::RenderedFrame f = View(0.3);
  RangeInput in{f.left, f.right, f.scene.calibration, std::nullopt};
  const RangeResult a = MeasureRanges(in, {}), b = MeasureRanges(in, {});
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (std::size_t k = 0; k < a.objects.size(); ++k) {
    EXPECT_EQ(a.objects[k].disparity_px, b.objects[k].disparity_px);
  }
}

TEST(Range, BadInput) {
  const cv::Mat3b a(100, 100), b(100, 120);
  try {
    MeasureRanges({a, b, std::nullopt, std::nullopt}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
  RangeOptions o;
  o.edge_sigma_px = 0;
  EXPECT_THROW(MeasureRanges({a, a, std::nullopt, std::nullopt}, o), Error);
  RangeCurve broken;  // an inverse curve needs three parameters
  broken.parameters = {1.0};
  try {
    MeasureRanges({a, a, std::nullopt, broken}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
}

}  // namespace
