#include "stereoplanes/match/match.h"

#include <algorithm>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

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

namespace stereoplanes::match {
namespace {

// Regions of a corridor's receding walls: given each region's ground-truth plane shifted by
// 0.8 px, re-matching with the window slanted along it recovers the true disparity of the
// region's points (the plane's error is not copied), more closely than the fronto-parallel
// match (measured p90 0.20 px against 0.40); given planes 5 px off (beyond the searched radius) the
// points stay unmatched.
TEST(Match, RematchAlongASlantedPlaneFindsTheTrueDisparity) {
  synth::SynthOptions o;
  o.family = synth::SceneFamily::kCorridor;
  o.texture = synth::TextureMode::kMixed;
  o.width = 320;
  o.height = 240;
  o.fx = 250;
  o.supersample = 2;
  o.right_gain = 1.0;
  o.right_bias = 0.0;
  const auto f = synth::RenderFrame(synth::MakeScene(o), 0);
  const Segmentation seg = segment::SegmentImage(f.left, segment::SegmentOptions{});
  const boundary::Boundaries bnd = boundary::ExtractBoundaries(seg, boundary::BoundaryOptions{});
  MatchOptions mo;
  mo.max_disparity_px = 80;
  // Each large region's majority ground-truth plane.
  const int n = static_cast<int>(seg.regions.size());
  std::vector<std::map<int, int>> hist(n);
  for (int i = 0; i < static_cast<int>(seg.labels.total()); ++i) {
    ++hist[seg.labels(i)][f.scene.plane_labels(i)];
  }
  std::vector<std::optional<DisparityPlane>> truth(n), shifted(n), far(n);
  for (int r = 0; r < n; ++r) {
    if (seg.regions[r].area_px < 300) continue;
    int id = -1, best = 0;
    for (const auto& [l, c] : hist[r]) {
      if (c > best) best = c, id = l;
    }
    const ScenePlane* p = f.scene.FindPlane(id);
    if (!p || best < 0.98 * seg.regions[r].area_px || std::abs(p->disparity.a) < 0.05) continue;
    truth[r] = p->disparity;  // receding planes only: |dd/dx| >= 0.05
    shifted[r] = DisparityPlane{p->disparity.a, p->disparity.b, p->disparity.c + 0.8};
    far[r] = DisparityPlane{p->disparity.a, p->disparity.b, p->disparity.c + 5.0};
  }
  const auto again = RematchAlongPlanes(f.left, f.right, seg, bnd, shifted, mo);
  const auto plain = MatchPoints(f.left, f.right, seg, bnd, {}, mo);
  std::vector<double> err_again, err_plain;
  for (int r = 0; r < n; ++r) {
    if (!truth[r]) continue;
    for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) {
      const cv::Point p = bnd.points[i].px;
      const double gt = truth[r]->At(p.x, p.y);
      if (std::abs(static_cast<double>(f.disparity_left(p.y, p.x)) - gt) > 0.5)
        continue;  // not on the plane's edge
      if (!again[i].reliable || !plain[i].reliable) continue;
      err_again.push_back(std::abs(again[i].disparity_px - gt));
      err_plain.push_back(std::abs(plain[i].disparity_px - gt));
    }
  }
  ASSERT_GT(err_again.size(), 100u);
  auto p90 = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() * 9 / 10];
  };
  EXPECT_LT(p90(err_again), 0.3) << err_again.size() << " " << p90(err_plain);
  EXPECT_LT(p90(err_again), p90(err_plain));
  const auto none = RematchAlongPlanes(f.left, f.right, seg, bnd, far, mo);
  int tried = 0, matched = 0;
  for (int r = 0; r < n; ++r) {
    if (!far[r]) continue;
    for (int i = bnd.first_point[r]; i < bnd.first_point[r + 1]; ++i) {
      ++tried;
      matched += none[i].reliable;
    }
  }
  ASSERT_GT(tried, 100);
  EXPECT_LT(matched, 0.1 * tried);
}

}  // namespace
}  // namespace stereoplanes::match

namespace stereoplanes::match {
namespace {

// The right camera of the synthetic rig answers 1.03 x + (-2) (plus noise): estimated on the
// ground regions under the known ground plane, and undone by CompensateGainBias. A rig without
// a response difference gives the identity.
TEST(Match, GainAndBiasOfTheRightCameraAreEstimatedOnTheGround) {
  for (const double gain : {1.03, 1.0}) {
    synth::SynthOptions o;
    o.width = 320;
    o.height = 240;
    o.fx = 250;
    o.supersample = 2;
    o.right_gain = gain;
    o.right_bias = gain == 1.0 ? 0.0 : -2.0;
    const auto f = synth::RenderFrame(synth::MakeScene(o), 0);
    const Segmentation seg = segment::SegmentImage(f.left, segment::SegmentOptions{});
    const int floor = FloorId(f.scene);
    const DisparityPlane g = f.scene.FindPlane(floor)->disparity;
    std::vector<bool> is_ground(seg.regions.size(), false);
    std::vector<int> on_floor(seg.regions.size(), 0);
    for (int i = 0; i < static_cast<int>(seg.labels.total()); ++i) {
      on_floor[seg.labels(i)] += f.scene.plane_labels(i) == floor;
    }
    for (std::size_t r = 0; r < seg.regions.size(); ++r) {
      is_ground[r] = on_floor[r] > 0.99 * seg.regions[r].area_px;
    }
    const GainBias gb = EstimateGainBias(f.left, f.right, seg, is_ground, g, MatchOptions{});
    ASSERT_GT(gb.pixels, 500);
    // The response is right over the floor's grey levels (gain and bias trade off over a
    // narrow range; the mapping is what matters), and the gain itself is not flattened by the
    // left image's noise (a least-squares line of right on left gave 1.02 for 1.03).
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(gb.gain[c], gain, 0.004) << c;
      std::vector<int> v;
      for (int i = 0; i < static_cast<int>(f.left.total()); i += 7) {
        if (f.scene.plane_labels(i) == floor) v.push_back(f.left(i)[c]);
      }
      std::sort(v.begin(), v.end());
      for (const double q : {0.1, 0.5, 0.9}) {
        const double x = v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
        EXPECT_NEAR(gb.gain[c] * x + gb.bias[c], gain * x + o.right_bias, 0.6) << c << " " << x;
      }
    }
    // Compensated, the right image's floor matches the left one's without an offset.
    const cv::Mat3b comp = CompensateGainBias(f.right, gb);
    double before = 0, after = 0;
    long n = 0;
    for (int y = 120; y < 240; y += 3) {
      for (int x = 100; x < 320; x += 3) {
        if (f.scene.plane_labels(y, x) != floor) continue;
        const int xr = static_cast<int>(std::lround(x - g.At(x, y)));
        if (xr < 0) continue;
        for (int c = 0; c < 3; ++c) {
          before += f.right(y, xr)[c] - f.left(y, x)[c];
          after += comp(y, xr)[c] - f.left(y, x)[c];
        }
        n += 3;
      }
    }
    ASSERT_GT(n, 1000);
    EXPECT_LT(std::abs(after / n), 0.3) << "mean offset after compensation";
    if (gain != 1.0) {
      // 1.03 x - 2 on a floor of grey levels near 100: about +1 before.
      EXPECT_GT(std::abs(before / n), 0.8) << "the rig offset before it";
      EXPECT_LT(std::abs(after), 0.3 * std::abs(before));
    }
  }
}

}  // namespace
}  // namespace stereoplanes::match

namespace stereoplanes::match {
namespace {

// The spec of the local match, written out pixel by pixel: the natural window (the region's
// pixels in a square of a third of its smaller side, dilated by a square kernel inside that
// square), the mean colour SAD per compared pixel over the search range (+inf when fewer than
// half the window compares), best and second best, sub-pixel vertex, the cross-check from the
// right image.
std::vector<cv::Point> ReferenceWindow(const Segmentation& seg, const boundary::InterestPoint& ip,
                                       const MatchOptions& o) {
  const cv::Rect box = seg.regions[ip.region].bbox;
  const int m =
      std::clamp((std::min(box.width, box.height) / 3) | 1, o.window_min_px, o.window_max_px);
  const cv::Rect sq = cv::Rect(ip.px.x - m / 2, ip.px.y - m / 2, m, m) &
                      cv::Rect(0, 0, seg.labels.cols, seg.labels.rows);
  std::vector<cv::Point> win;
  for (int y = sq.y; y < sq.br().y; ++y) {
    for (int x = sq.x; x < sq.br().x; ++x) {
      bool in = false;
      for (int dy = -o.mask_dilation_px; dy <= o.mask_dilation_px; ++dy) {
        for (int dx = -o.mask_dilation_px; dx <= o.mask_dilation_px; ++dx) {
          in |= sq.contains({x + dx, y + dy}) && seg.labels(y + dy, x + dx) == ip.region;
        }
      }
      if (in) win.emplace_back(x, y);
    }
  }
  return win;
}

// The regions of the reference tests (120x70): background 0, a disc 1 in the middle, bars 2
// and 3 along the left and right image edges.
cv::Mat1i DiscAndEdgeBars(cv::Size size) {
  cv::Mat1i labels(size, 0);
  cv::circle(labels, {60, 35}, 22, cv::Scalar(1), cv::FILLED);
  cv::rectangle(labels, cv::Rect(0, 5, 9, 60), cv::Scalar(2), cv::FILLED);
  cv::rectangle(labels, cv::Rect(112, 5, 8, 60), cv::Scalar(3), cv::FILLED);
  return labels;
}

PointMatch ReferenceMatch(const cv::Mat3b& l, const cv::Mat3b& r, const Segmentation& seg,
                          const boundary::InterestPoint& ip, const MatchOptions& o) {
  const std::vector<cv::Point> win = ReferenceWindow(seg, ip, o);
  auto curve = [&](const cv::Mat3b& from, const cv::Mat3b& to, int shift, int sign) {
    std::vector<double> c;
    for (int d = o.min_disparity_px; d <= o.max_disparity_px; ++d) {
      long sum = 0, n = 0;
      for (const cv::Point& q : win) {
        const int x = q.x - shift, xt = x - sign * d;
        if (x < 0 || x >= l.cols || xt < 0 || xt >= l.cols) continue;
        for (int ch = 0; ch < 3; ++ch) sum += std::abs(from(q.y, x)[ch] - to(q.y, xt)[ch]);
        ++n;
      }
      c.push_back(n > 0 && 2 * n >= static_cast<long>(win.size())
                      ? static_cast<double>(sum) / (3.0 * static_cast<double>(n))
                      : std::numeric_limits<double>::infinity());
    }
    return c;
  };
  auto best = [](const std::vector<double>& c) {
    int b = 0;
    for (int i = 1; i < static_cast<int>(c.size()); ++i) b = c[i] < c[b] ? i : b;
    double second = std::numeric_limits<double>::infinity();
    for (int i = 0; i < static_cast<int>(c.size()); ++i) {
      if (std::abs(i - b) >= 2) second = std::min(second, c[i]);
    }
    return std::make_pair(b, second);
  };
  PointMatch pm;
  if (win.size() < 5) return pm;
  const std::vector<double> c = curve(l, r, 0, +1);
  const auto [b, second] = best(c);
  if (!std::isfinite(c[b])) return pm;
  double sub = 0;
  if (b > 0 && b + 1 < static_cast<int>(c.size()) && std::isfinite(c[b - 1]) &&
      std::isfinite(c[b + 1])) {
    const double den = c[b - 1] - 2 * c[b] + c[b + 1];
    sub = den > 1e-9 ? std::clamp(0.5 * (c[b - 1] - c[b + 1]) / den, -0.5, 0.5) : 0.0;
  }
  pm.disparity_px = o.min_disparity_px + b + sub;
  pm.confidence = std::isfinite(second) && second > 0 ? c[b] / second : 1.0;
  const std::vector<double> back = curve(r, l, o.min_disparity_px + b, -1);
  const int bb = best(back).first;
  pm.reliable = std::isfinite(back[bb]) && std::abs(bb - b) <= o.cross_check_tolerance_px &&
                pm.confidence <= o.max_confidence_ratio && !ip.on_border;
  return pm;
}

// Random colours, the right image the left shifted by 6 px; a disc and a bar as regions, points
// on them near the left and right image edges too (part of the range leaves the image) and a
// negative start of the search range. The cached cost rows (any cache size, any thread count)
// give exactly the reference's costs.
// The wall scene's ceiling, partly hidden in the right image by the cabinet in front of it: under
// its true plane the pixels the cabinet hides match the cabinet, not the ceiling. The cost
// without them is the noise floor's; with them it is higher.
TEST(Match, RegionCostLeavesOutWhatAnOccluderHidesInTheRightImage) {
  synth::SynthOptions o;
  o.family = synth::SceneFamily::kWall;
  o.seed = 2;
  o.supersample = 2;
  const synth::RenderedFrame f = synth::RenderFrame(synth::MakeScene(o), 0);
  int ceiling = -1, cabinet = -1;
  for (const auto& p : f.scene.planes) {
    if (p.name == "ceiling") ceiling = p.id;
    if (p.name == "cabinet.front") cabinet = p.id;
  }
  ASSERT_GE(ceiling, 0);
  ASSERT_GE(cabinet, 0);
  cv::Mat1i labels(f.left.size(), 2);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const int id = f.scene.plane_labels(y, x);
      if (id == ceiling) labels(y, x) = 0;
      if (id == cabinet) labels(y, x) = 1;
    }
  }
  const Segmentation seg = BuildSegmentation(labels, f.left);
  const DisparityPlane truth = f.scene.FindPlane(ceiling)->disparity;
  const DisparityPlane front = f.scene.FindPlane(cabinet)->disparity;
  const double all = RegionPlaneCost(f.left, f.right, seg, 0, truth, 1);
  const double seen = RegionPlaneCostNotOccluded(f.left, f.right, seg, 0, truth,
                                                 RightImageSpan(seg, {1}, front), 1);
  EXPECT_LT(seen, 0.8 * all);
  EXPECT_LT(seen, 4.0);  // image noise 1 grey level, the right camera's gain and bias
  // An occluder behind the region hides nothing.
  const DisparityPlane behind{front.a, front.b, front.c - 20};
  EXPECT_EQ(RegionPlaneCostNotOccluded(f.left, f.right, seg, 0, truth,
                                       RightImageSpan(seg, {1}, behind), 1),
            all);
}

TEST(Match, HorizontalTextureIsTheRegionsMeanDifferenceAcrossEachPixel) {
  // Region 0: uniform (0 however bright); region 1: a ramp of 2 grey levels a column in each
  // channel (|I(x+1) - I(x-1)| / 2 = 2 per channel, 6 summed); region 2: one column wide, no
  // pixel with both neighbours inside (0). The step between regions counts for neither.
  cv::Mat3b img(20, 61, cv::Vec3b(200, 10, 90));
  cv::Mat1i labels(img.size(), 0);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 30; x < 60; ++x) {
      labels(y, x) = 1;
      const auto v = static_cast<unsigned char>(2 * (x - 30));
      img(y, x) = cv::Vec3b(v, v, v);
    }
    labels(y, 60) = 2;
  }
  const Segmentation seg = BuildSegmentation(labels, img);
  const std::vector<double> t = HorizontalTexture(img, seg);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_DOUBLE_EQ(t[0], 0.0);
  EXPECT_DOUBLE_EQ(t[1], 6.0);
  EXPECT_DOUBLE_EQ(t[2], 0.0);
  // Noise of 1 grey level on a uniform region: near the noise level, far below a texture.
  cv::Mat3b noisy = img.clone();
  cv::Mat noise(img.size(), CV_16SC3);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::Mat3s wide;
  img.convertTo(wide, CV_16SC3);
  cv::Mat(wide + noise).convertTo(noisy, CV_8UC3);
  const double n = HorizontalTexture(noisy, seg)[0];
  EXPECT_GT(n, 1.0);
  EXPECT_LT(n, 3.0);
}

TEST(Match, LocalMatchEqualsThePixelByPixelReference) {
  cv::RNG rng(7);
  cv::Mat3b l(70, 120), r(70, 120);
  rng.fill(l, cv::RNG::UNIFORM, 0, 256);
  for (int y = 0; y < r.rows; ++y) {
    for (int x = 0; x < r.cols; ++x) r(y, x) = l(y, std::min(x + 6, l.cols - 1));
  }
  const cv::Mat1i labels = DiscAndEdgeBars(l.size());
  const Segmentation seg = BuildSegmentation(labels, l);
  boundary::Boundaries bnd;
  bnd.first_point.push_back(0);
  for (int reg = 0; reg < 4; ++reg) {
    for (const cv::Point p : {cv::Point(60, 13), cv::Point(82, 35), cv::Point(44, 50),
                              cv::Point(4, 20), cv::Point(0, 40), cv::Point(8, 60),
                              cv::Point(115, 30), cv::Point(119, 8), cv::Point(3, 2)}) {
      if (labels(p) != reg) continue;
      boundary::InterestPoint ip;
      ip.px = p;
      ip.region = reg;
      ip.on_border = p.x == 0 || p.x == 119;
      bnd.points.push_back(ip);
    }
    bnd.first_point.push_back(static_cast<int>(bnd.points.size()));
  }
  ASSERT_GE(bnd.points.size(), 7u);
  MatchOptions o;
  o.min_disparity_px = -3;
  o.max_disparity_px = 20;
  o.window_max_px = 15;
  const int threads = cv::getNumThreads();
  for (int mib : {128, 0}) {
    for (int t : {1, 2}) {
      o.cost_cache_mib = mib;
      o.cross_check_tolerance_px = t == 1 ? 1.0 : 0.0;
      cv::setNumThreads(t);
      const std::vector<PointMatch> got = MatchPoints(l, r, seg, bnd, {}, o);
      ASSERT_EQ(got.size(), bnd.points.size());
      int found = 0;
      for (std::size_t i = 0; i < got.size(); ++i) {
        const PointMatch ref = ReferenceMatch(l, r, seg, bnd.points[i], o);
        EXPECT_EQ(got[i].disparity_px, ref.disparity_px) << "point " << i << " mib " << mib;
        EXPECT_EQ(got[i].confidence, ref.confidence) << "point " << i << " mib " << mib;
        EXPECT_EQ(got[i].reliable, ref.reliable) << "point " << i << " mib " << mib;
        found += std::abs(got[i].disparity_px - 6) < 0.5;
      }
      EXPECT_GE(found, 5);
    }
  }
  cv::setNumThreads(threads);
}

// The spec of the re-match along a plane, pixel by pixel in double: candidates d_k = plane(p) +
// (k - steps) step, each window pixel compared with the right image bilinearly at x - (d_k +
// a (x - px) + b (y - py)) when that lies in [0, w - 1); a minimum at either end of the interval
// is no match; the equiangular line's vertex (or the parabola's); confidence against the larger
// end.
PointMatch ReferenceRematch(const cv::Mat3b& l, const cv::Mat3b& r, const Segmentation& seg,
                            const boundary::InterestPoint& ip, const DisparityPlane& pl,
                            const MatchOptions& o) {
  PointMatch pm;
  const std::vector<cv::Point> win = ReferenceWindow(seg, ip, o);
  if (ip.on_border || win.size() < 5) return pm;
  const int steps = static_cast<int>(std::ceil(o.rematch_radius_px / o.rematch_step_px));
  const double dp = pl.At(ip.px.x, ip.px.y);
  std::vector<double> c;
  for (int k = 0; k <= 2 * steps; ++k) {
    const double dk = dp + (k - steps) * o.rematch_step_px;
    double sum = 0;
    long n = 0;
    for (const cv::Point& q : win) {
      const double xr = q.x - (dk + pl.a * (q.x - ip.px.x) + pl.b * (q.y - ip.px.y));
      if (!(xr >= 0 && xr < l.cols - 1)) continue;
      const int x0 = static_cast<int>(xr);
      const double t = xr - x0;
      for (int ch = 0; ch < 3; ++ch) {
        sum +=
            std::abs(r(q.y, x0)[ch] + t * (r(q.y, x0 + 1)[ch] - r(q.y, x0)[ch]) - l(q.y, q.x)[ch]);
      }
      ++n;
    }
    c.push_back(n > 0 && 2 * n >= static_cast<long>(win.size())
                    ? sum / (3.0 * static_cast<double>(n))
                    : std::numeric_limits<double>::infinity());
  }
  int b = -1;
  for (int k = 0; k <= 2 * steps; ++k) {
    if (std::isfinite(c[k]) && (b < 0 || c[k] < c[b])) b = k;
  }
  if (b <= 0 || b >= 2 * steps || !std::isfinite(c[b - 1]) || !std::isfinite(c[b + 1])) return pm;
  double sub = 0;
  if (o.rematch_equiangular) {
    const double den = 2 * (std::max(c[b - 1], c[b + 1]) - c[b]);
    sub = den > 1e-9 ? std::clamp((c[b - 1] - c[b + 1]) / den, -0.5, 0.5) : 0.0;
  } else {
    const double den = c[b - 1] - 2 * c[b] + c[b + 1];
    sub = den > 1e-9 ? std::clamp(0.5 * (c[b - 1] - c[b + 1]) / den, -0.5, 0.5) : 0.0;
  }
  pm.disparity_px = dp + (b - steps + sub) * o.rematch_step_px;
  const double far = std::max(c.front(), c.back());
  pm.confidence = far > 0 && std::isfinite(far) ? c[b] / far : 1.0;
  pm.reliable = pm.confidence <= o.max_confidence_ratio;
  return pm;
}

// A smooth random texture, the right image the left warped by a slanted disparity (6.07 + 0.0413 x
// - 0.0217 y px); regions at the image edges too, so that part of a window's candidates leave the
// image. The re-match (its vectorised curve for steps of 1/2 and 1/4 px, also with fewer
// candidates than phases, the general one for 0.4 px) gives the reference's disparities to
// within float rounding and the same decisions.
TEST(Match, RematchEqualsThePixelByPixelReference) {
  cv::RNG rng(11);
  cv::Mat3b noise(70, 120), l;
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, l, cv::Size(0, 0), 1.2);
  const DisparityPlane truth{0.0413, -0.0217, 6.07};
  cv::Mat1f mapx(l.size()), mapy(l.size());
  for (int y = 0; y < l.rows; ++y) {
    for (int x = 0; x < l.cols; ++x) {
      // right(xr) = left(x) with xr = x - d(x, y): invert d along the row (d is linear in x).
      mapx(y, x) = static_cast<float>((x + truth.c + truth.b * y) / (1 - truth.a));
      mapy(y, x) = static_cast<float>(y);
    }
  }
  cv::Mat3b r;
  cv::remap(l, r, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const cv::Mat1i labels = DiscAndEdgeBars(l.size());
  const Segmentation seg = BuildSegmentation(labels, l);
  boundary::Boundaries bnd;
  bnd.first_point.push_back(0);
  for (int reg = 0; reg < 4; ++reg) {
    for (int y = 3; y < 68; y += 5) {
      for (int x : {1, 4, 7, 20, 45, 60, 75, 100, 113, 116, 118}) {
        if (labels(y, x) != reg) continue;
        boundary::InterestPoint ip;
        ip.px = {x, y};
        ip.region = reg;
        bnd.points.push_back(ip);
      }
    }
    bnd.first_point.push_back(static_cast<int>(bnd.points.size()));
  }
  // The plane the first fit gave: 0.31 px off the truth.
  const std::vector<std::optional<DisparityPlane>> plane(
      4, DisparityPlane{truth.a, truth.b, truth.c + 0.31});
  // (step, radius): 1/4 px within 1/4 px has fewer candidates (3) than phases (4).
  double error_sum[2] = {0, 0};
  int error_n[2] = {0, 0};
  for (const bool v : {true, false}) {
    for (const auto& [step, radius] :
         {std::pair{0.5, 2.0}, {0.25, 2.0}, {0.4, 2.0}, {0.25, 0.25}}) {
      MatchOptions o;
      o.rematch_equiangular = v;
      o.window_max_px = 15;
      o.rematch_step_px = step;
      o.rematch_radius_px = radius;
      const std::vector<PointMatch> got = RematchAlongPlanes(l, r, seg, bnd, plane, o);
      ASSERT_EQ(got.size(), bnd.points.size());
      int matched = 0, near = 0;
      for (std::size_t i = 0; i < got.size(); ++i) {
        const PointMatch ref = ReferenceRematch(l, r, seg, bnd.points[i], *plane[0], o);
        const cv::Point p = bnd.points[i].px;
        EXPECT_EQ(got[i].reliable, ref.reliable) << "step " << step << " point " << p;
        EXPECT_NEAR(got[i].disparity_px, ref.disparity_px, 1e-3) << "step " << step << " " << p;
        EXPECT_NEAR(got[i].confidence, ref.confidence, 1e-4) << "step " << step << " " << p;
        matched += ref.reliable;
        near += ref.reliable && std::abs(ref.disparity_px - truth.At(p.x, p.y)) < 0.1;
        if (ref.reliable && step == 0.5 && radius > 1) {
          error_sum[v] += std::abs(ref.disparity_px - truth.At(p.x, p.y));
          ++error_n[v];
        }
      }
      if (radius < 1) continue;  // the truth, 0.31 px off the plane, is outside the interval
      EXPECT_GT(matched, 60) << "step " << step;
      EXPECT_GT(near, 0.9 * matched) << "step " << step;
    }
  }
  // At half-pixel steps the parabola pulls the vertex towards the nearest candidate; the
  // equiangular line, the model of a SAD minimum, less so.
  ASSERT_GT(error_n[0], 0);
  ASSERT_GT(error_n[1], 0);
  const double parabola = error_sum[0] / error_n[0], equiangular = error_sum[1] / error_n[1];
  std::printf("re-match mean error at 0.5 px steps: parabola %.4f px, equiangular %.4f px\n",
              parabola, equiangular);
  EXPECT_LT(equiangular, 0.8 * parabola);
}

// Without a ground plane the response comes from every region with a plane, each under its own
// (here the truth), over the grey levels of the whole scene; planes 3 px off on a third of the
// regions (wrong first fits) pair textured pixels at random, and the Huber weights discount them.
TEST(Match, GainAndBiasOfTheRightCameraAreEstimatedUnderTheRegionsPlanes) {
  const Fixture s = Make(synth::TextureMode::kMixed);
  const synth::RenderedFrame& f = s.frame;
  const Segmentation& seg = s.seg;
  const synth::SynthOptions o;  // the rig's response: right_gain, right_bias
  const int n = static_cast<int>(seg.regions.size());
  // Each region's plane: that of the ground-truth surface under 99 % of its pixels.
  std::vector<std::map<int, int>> count(n);
  for (int i = 0; i < static_cast<int>(seg.labels.total()); ++i) {
    ++count[seg.labels(i)][f.scene.plane_labels(i)];
  }
  std::vector<std::optional<DisparityPlane>> plane(n);
  for (int r = 0; r < n; ++r) {
    for (const auto& [id, c] : count[r]) {
      const ScenePlane* p = f.scene.FindPlane(id);
      if (p && c > 0.99 * seg.regions[r].area_px) plane[r] = p->disparity;
    }
  }
  for (const bool some_wrong : {false, true}) {
    std::vector<std::optional<DisparityPlane>> used = plane;
    if (some_wrong) {
      for (int r = 0; r < n; r += 3) {
        if (used[r]) used[r]->c += 3.0;
      }
    }
    const GainBias gb = EstimateGainBiasUnderPlanes(f.left, f.right, seg, used, 2, MatchOptions{});
    ASSERT_GT(gb.pixels, 5000) << some_wrong;
    for (int c = 0; c < 3; ++c) {
      // Over grey levels 50-200 the estimated response is the rig's to within half a level
      // (a level with the wrong planes: 0.7 measured at 200, against 4 uncompensated).
      for (const double x : {50.0, 120.0, 200.0}) {
        EXPECT_NEAR(gb.gain[c] * x + gb.bias[c], o.right_gain * x + o.right_bias,
                    some_wrong ? 1.0 : 0.5)
            << c << " " << x << " " << some_wrong;
      }
    }
  }
  // No region with a plane: the identity.
  const std::vector<std::optional<DisparityPlane>> none(n);
  EXPECT_EQ(EstimateGainBiasUnderPlanes(f.left, f.right, seg, none, 2, MatchOptions{}).pixels, 0);
}

}  // namespace
}  // namespace stereoplanes::match
