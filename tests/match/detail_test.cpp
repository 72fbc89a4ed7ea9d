#include "stereoplanes/match/detail.h"

#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::match {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// A band-limited random colour texture (blurred noise), and the pair it gives under a true
// disparity field: left(x, y) = texture(x, y), right(x, y) = texture(x + d_r, y) with d_r the
// disparity of the surface point seen at right pixel x (solved by fixed-point iteration).
struct Pair {
  cv::Mat3b left, right;
  cv::Mat1f truth;
};
Pair MakePair(int w, int h, const std::function<float(float, float)>& disparity, double contrast,
              std::uint32_t seed) {
  cv::Mat3f tex(h, w);
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) tex(y, x) = cv::Vec3f(noise(rng), noise(rng), noise(rng));
  }
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.2);
  tex = tex * (contrast / 0.25) + cv::Scalar::all(128);
  Pair p;
  tex.convertTo(p.left, CV_8UC3);
  cv::Mat1f mx(h, w), my(h, w);
  p.truth = cv::Mat1f(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float dr = disparity(static_cast<float>(x), static_cast<float>(y));
      for (int it = 0; it < 5; ++it)
        dr = disparity(static_cast<float>(x) + dr, static_cast<float>(y));
      mx(y, x) = static_cast<float>(x) + dr;
      my(y, x) = static_cast<float>(y);
      p.truth(y, x) = disparity(static_cast<float>(x), static_cast<float>(y));
    }
  }
  cv::Mat3f right;
  cv::remap(tex, right, mx, my, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  right.convertTo(p.right, CV_8UC3);
  return p;
}

// Share of the pixels in [x0, x1) x [y0, y1) whose disparity is within `tol` of the truth.
double WithinShare(const cv::Mat1f& d, const cv::Mat1f& truth, double tol, int x0, int x1, int y0,
                   int y1) {
  long in = 0, all = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      ++all;
      in += std::abs(static_cast<double>(d(y, x) - truth(y, x))) <= tol;
    }
  }
  return static_cast<double>(in) / static_cast<double>(all);
}

// A plane disparity field d = a x + b y + c.
cv::Mat1f PlaneField(int w, int h, float a, float b, float c) {
  cv::Mat1f d(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) d(y, x) = a * static_cast<float>(x) + b * static_cast<float>(y) + c;
  }
  return d;
}

TEST(Detail, FollowsABumpOnATexturedPlane) {
  // A slanted plane with a smooth bump of up to 3 px in the middle: the plane alone is off by
  // up to 3 px there; the detail follows the bump.
  const int w = 200, h = 120;
  auto truth = [](float x, float y) {
    const float dx = (x - 110) / 35, dy = (y - 60) / 30;
    return 20 + 0.02f * x + 3.0f * std::exp(-(dx * dx + dy * dy));
  };
  const Pair p = MakePair(w, h, truth, 20, 1);
  const cv::Mat1f plane = PlaneField(w, h, 0.02f, 0, 20);
  const cv::Mat1i labels(h, w, 0);
  const DetailResult r = RefineAlongPlanes(p.left, p.right, plane, labels, DetailOptions{});
  // Inside the bump (away from the image border the band cannot see past).
  const double before = WithinShare(plane, p.truth, 0.5, 70, 150, 30, 90);
  const double after = WithinShare(r.disparity_px, p.truth, 0.5, 70, 150, 30, 90);
  EXPECT_LT(before, 0.45);
  EXPECT_GT(after, 0.95) << "before " << before;
  // The flat part of the plane, where it is exact, stays within 0.5 px.
  EXPECT_GT(WithinShare(r.disparity_px, p.truth, 0.5, 30, 50, 10, 110), 0.99);
  EXPECT_GT(r.moved_pixels, 0);
  EXPECT_EQ(r.moved_pixels, cv::countNonZero(r.moved));
  // The texture gate: where no window is that textured, nothing takes part.
  DetailOptions gated;
  gated.min_texture = 1000;
  EXPECT_EQ(RefineAlongPlanes(p.left, p.right, plane, labels, gated).moved_pixels, 0);
}

TEST(Detail, LeavesATexturelessPlaneAlone) {
  // Image noise alone (sigma 1): the costs are flat, and no pixel leaves its (exact) plane.
  const int w = 160, h = 100;
  auto truth = [](float x, float) { return 15 + 0.03f * x; };
  Pair p = MakePair(w, h, truth, 0, 2);
  cv::Mat noise_l(h, w, CV_16SC3), noise_r(h, w, CV_16SC3);
  cv::setRNGSeed(3);
  cv::randn(noise_l, 0, 1);
  cv::randn(noise_r, 0, 1);
  cv::Mat3s l, rr;
  p.left.convertTo(l, CV_16SC3);
  p.right.convertTo(rr, CV_16SC3);
  cv::Mat3s(l + noise_l).convertTo(p.left, CV_8UC3);
  cv::Mat3s(rr + noise_r).convertTo(p.right, CV_8UC3);
  const cv::Mat1f plane = PlaneField(w, h, 0.03f, 0, 15);
  // With every pixel taking part (the costs decide), and with the texture gate (the default:
  // no pixel of noise alone takes part).
  for (double min_texture : {0.0, DetailOptions{}.min_texture}) {
    DetailOptions o;
    o.min_texture = min_texture;
    const DetailResult r = RefineAlongPlanes(p.left, p.right, plane, cv::Mat1i(h, w, 0), o);
    EXPECT_EQ(r.moved_pixels, 0) << min_texture;
    EXPECT_EQ(cv::norm(r.disparity_px, plane, cv::NORM_INF), 0) << min_texture;
  }
}

TEST(Detail, KeepsTwoExactPlanesApartAtTheirStep) {
  // Two textured planes side by side, 8 px of disparity apart, both given exactly: pixels beside
  // the step do not take the other side's disparity (the window and the paths stay within a
  // plane).
  const int w = 200, h = 100;
  auto truth = [](float x, float) { return x < 100 ? 30.0f : 22.0f; };
  const Pair p = MakePair(w, h, truth, 20, 4);
  cv::Mat1f plane(h, w);
  cv::Mat1i labels(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      plane(y, x) = x < 100 ? 30.0f : 22.0f;
      labels(y, x) = x < 100 ? 0 : 1;
    }
  }
  const DetailResult r = RefineAlongPlanes(p.left, p.right, plane, labels, DetailOptions{});
  // The right plane's pixels just past the step are occluded in the right image (8 px): left
  // out; everything else visible stays within 1 px.
  long off = 0, all = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 40; x < w; ++x) {
      if (x >= 100 && x < 100 + 8) continue;
      ++all;
      off += std::abs(r.disparity_px(y, x) - p.truth(y, x)) > 1;
    }
  }
  EXPECT_LT(static_cast<double>(off) / static_cast<double>(all), 0.005) << off << " of " << all;
}

TEST(Detail, PixelsWithoutAPlaneAndMovesStayInTheBand) {
  const int w = 120, h = 80;
  auto truth = [](float x, float y) { return 18 + 0.05f * x + 2.0f * std::sin(y / 9); };
  const Pair p = MakePair(w, h, truth, 20, 5);
  cv::Mat1f plane = PlaneField(w, h, 0.05f, 0, 18);
  cv::Mat1i labels(h, w, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < 20; ++x) labels(y, x) = -1;    // no plane
    for (int x = 20; x < 30; ++x) plane(y, x) = kInf;  // a plane without depth here
  }
  DetailOptions o;
  o.radius_px = 3;
  const DetailResult r = RefineAlongPlanes(p.left, p.right, plane, labels, o);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (x < 30) {
        ASSERT_EQ(r.moved(y, x), 0);
        ASSERT_TRUE(x < 20 ? r.disparity_px(y, x) == plane(y, x)
                           : std::isinf(r.disparity_px(y, x)));
      } else {
        ASSERT_LE(std::abs(r.disparity_px(y, x) - plane(y, x)), o.radius_px);
      }
    }
  }
  EXPECT_GT(r.moved_pixels, 0);
  // The same input gives the same output.
  const DetailResult again = RefineAlongPlanes(p.left, p.right, plane, labels, o);
  EXPECT_EQ(cv::norm(r.moved, again.moved, cv::NORM_INF), 0);
  cv::Mat1f a = r.disparity_px.clone(), b = again.disparity_px.clone();
  a.setTo(0, ~cv::Mat1b(a == a) | (a == kInf));
  b.setTo(0, ~cv::Mat1b(b == b) | (b == kInf));
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  // Off: the input unchanged.
  o.enabled = false;
  const DetailResult off = RefineAlongPlanes(p.left, p.right, plane, labels, o);
  EXPECT_EQ(off.moved_pixels, 0);
}

// Two textured planes side by side; a strip of the right one's pixels is labelled with the left
// one's plane (a region across the edge). Its pixels take the right plane back, as long as their
// window is on it; the left plane's own pixels keep theirs.
TEST(PlaneChoice, PixelsOfAPoorPlaneTakeTheAdjacentPlaneTheyAreOn) {
  const int w = 200, h = 100;
  auto truth = [](float x, float) { return x < 100 ? 30.0f : 22.0f; };
  const Pair p = MakePair(w, h, truth, 20, 7);
  cv::Mat1i labels(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) labels(y, x) = x < 130 ? 0 : 1;
  }
  const std::vector<DisparityPlane> planes = {{0, 0, 30}, {0, 0, 22}};
  const cv::Mat1i chosen =
      ChoosePlanePerPixel(p.left, p.right, labels, labels, planes, {0.0, 0.8}, {});
  long strip = 0, strip_back = 0, kept = 0, own = 0;
  for (int y = 5; y < h - 5; ++y) {
    for (int x = 0; x < w; ++x) {
      if (x >= 103 && x < 128) {
        ++strip;
        strip_back += chosen(y, x) == 1;
      } else if (x >= 40 && x < 97) {  // visible in the right image, away from the edge
        ++own;
        kept += chosen(y, x) == 0;
      } else if (x >= 130) {
        ASSERT_EQ(chosen(y, x), 1);  // a confident plane's pixels do not choose
      }
    }
  }
  EXPECT_GT(static_cast<double>(strip_back), 0.95 * static_cast<double>(strip));
  EXPECT_GT(static_cast<double>(kept), 0.99 * static_cast<double>(own));
  // A confident plane's pixels keep it, and so does everything when the choice is off.
  EXPECT_EQ(cv::countNonZero(ChoosePlanePerPixel(p.left, p.right, labels, labels, planes,
                                                 {0.9, 0.8}, {}) != labels),
            0);
  PlaneChoiceOptions off;
  off.enabled = false;
  EXPECT_EQ(cv::countNonZero(ChoosePlanePerPixel(p.left, p.right, labels, labels, planes,
                                                 {0.0, 0.8}, off) != labels),
            0);
}

TEST(PlaneChoice, ATexturelessStripKeepsItsPlane) {
  const int w = 160, h = 80;
  auto truth = [](float x, float) { return x < 80 ? 20.0f : 14.0f; };
  Pair p = MakePair(w, h, truth, 0, 8);  // uniform grey: nothing tells the planes apart
  cv::Mat1i labels(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) labels(y, x) = x < 100 ? 0 : 1;
  }
  const cv::Mat1i chosen = ChoosePlanePerPixel(p.left, p.right, labels, labels,
                                               {{0, 0, 20}, {0, 0, 14}}, {0.0, 0.0}, {});
  EXPECT_EQ(cv::countNonZero(chosen != labels), 0);
}

TEST(PlaneChoice, OptionsAndInputsAreChecked) {
  PlaneChoiceOptions o;
  EXPECT_NO_THROW(o.Check());
  o.max_confidence = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.window_px = 6;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_improvement = 0;
  EXPECT_THROW(o.Check(), Error);
  const cv::Mat3b img(10, 10, cv::Vec3b(1, 2, 3));
  EXPECT_THROW(ChoosePlanePerPixel(img, img, cv::Mat1i(10, 10, 0), cv::Mat1i(10, 10, 2),
                                   {{0, 0, 1}}, {0.0}, {}),
               Error);
  EXPECT_THROW(ChoosePlanePerPixel(img, img, cv::Mat1i(10, 10, 0), cv::Mat1i(10, 10, 0),
                                   {{0, 0, 1}}, {}, {}),
               Error);
}

TEST(Detail, OptionsAndInputsAreChecked) {
  DetailOptions o;
  EXPECT_NO_THROW(o.Check());
  o.radius_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.radius_px = 8;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.window_px = 4;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.p2 = o.p1 - 1;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_improvement = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.cost.gradient_weight = 1.5;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.min_texture = -1;
  EXPECT_THROW(o.Check(), Error);
  const cv::Mat3b img(10, 10, cv::Vec3b(1, 2, 3));
  EXPECT_THROW(RefineAlongPlanes(img, img, cv::Mat1f(9, 10, 0.0f), cv::Mat1i(10, 10, 0), {}),
               Error);
}

}  // namespace
}  // namespace stereoplanes::match
