#include "stereoplanes/match/match.h"

#include <gtest/gtest.h>

#include "stereoplanes/segment/segment.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::match {
namespace {

struct Fixture {
  synth::RenderedFrame frame;
  Segmentation seg;
  boundary::Boundaries bnd;
  MatchOptions options;
};

Fixture Make(synth::TextureMode texture) {
  synth::SynthOptions o;
  o.width = 320;
  o.height = 240;
  o.fx = 250;
  o.texture = texture;
  o.supersample = 2;
  Fixture s;
  s.frame = synth::RenderFrame(synth::MakeScene(o), 0);
  s.seg = segment::SegmentImage(s.frame.left, segment::SegmentOptions{});
  s.bnd = boundary::ExtractBoundaries(s.seg, boundary::BoundaryOptions{});
  s.options.max_disparity_px = 80;
  return s;
}

int FloorId(const PlanarScene& scene) {
  for (const auto& p : scene.planes) {
    if (p.name == "floor") return p.id;
  }
  return -1;
}

// The homography test marks the ground and nothing else.
TEST(Match, GroundCueMarksTheFloorAndNothingElse) {
  for (auto texture : {synth::TextureMode::kMixed, synth::TextureMode::kNone}) {
    Fixture s = Make(texture);
    const int floor = FloorId(s.frame.scene);
    const ScenePlane* fp = s.frame.scene.FindPlane(floor);
    const auto ground = ToDisparityPlane(fp->plane_in_cam, s.frame.scene.calibration);
    const GroundMatch g =
        MatchGround(s.frame.left, s.frame.right, s.seg, s.bnd, *ground, s.options);
    long marked = 0, marked_on_floor = 0, floor_px = 0;
    for (int i = 0; i < static_cast<int>(s.seg.labels.total()); ++i) {
      const bool on_floor = s.frame.scene.plane_labels(i) == floor;
      floor_px += on_floor;
      if (g.is_ground[s.seg.labels(i)]) {
        ++marked;
        marked_on_floor += on_floor;
      }
    }
    EXPECT_GT(static_cast<double>(marked_on_floor), 0.99 * static_cast<double>(marked))
        << synth::ToString(texture);
    EXPECT_GT(static_cast<double>(marked_on_floor), 0.7 * static_cast<double>(floor_px))
        << synth::ToString(texture);
  }
}

TEST(Match, ReliableMatchesAreRightAndOccludedPointsAreRejected) {
  Fixture s = Make(synth::TextureMode::kMixed);
  const auto matches = MatchPoints(s.frame.left, s.frame.right, s.seg, s.bnd, {}, s.options);
  int reliable = 0, good = 0, occluded = 0, occluded_reliable = 0;
  const cv::Mat1f& gl = s.frame.disparity_left;
  const cv::Mat1f& gr = s.frame.disparity_right;
  for (const PointMatch& m : matches) {
    if (m.point < 0) continue;
    const cv::Point p = s.bnd.points[m.point].px;
    const float d = gl(p.y, p.x);
    const int xr = static_cast<int>(std::lround(p.x - d));
    const bool occ = xr < 0 || std::abs(gr(p.y, xr) - d) > 1.0f;
    occluded += occ;
    if (!m.reliable) continue;
    occluded_reliable += occ;
    ++reliable;
    // Boundary points may sit on either side of a depth edge: take the nearer of the two
    // ground-truth disparities around the point.
    float best = 1e9f;
    for (int dx = -2; dx <= 2; ++dx) {
      for (int dy = -2; dy <= 2; ++dy) {
        const int x = std::clamp(p.x + dx, 0, gl.cols - 1),
                  y = std::clamp(p.y + dy, 0, gl.rows - 1);
        best = std::min(best, std::abs(static_cast<float>(m.disparity_px) - gl(y, x)));
      }
    }
    good += best <= 1.0f;
  }
  EXPECT_GT(reliable, 500);
  EXPECT_GT(good, 0.85 * reliable);
  ASSERT_GT(occluded, 20);
  EXPECT_LT(static_cast<double>(occluded_reliable) / occluded, 0.5);
}

}  // namespace
}  // namespace stereoplanes::match
