#include "stereoplanes/range/objects.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::range {

void ObjectSegmentOptions::Check() const {
  CheckOption(std::isfinite(merge_colour_tolerance) && merge_colour_tolerance >= 0,
              "ObjectSegmentOptions.merge_colour_tolerance", merge_colour_tolerance,
              "must be >= 0");
  CheckOption(std::isfinite(merge_brightness_tolerance) && merge_brightness_tolerance >= 0,
              "ObjectSegmentOptions.merge_brightness_tolerance", merge_brightness_tolerance,
              "must be >= 0");
  CheckOption(std::isfinite(canny_low) && canny_low > 0, "ObjectSegmentOptions.canny_low",
              canny_low, "must be > 0");
  CheckOption(std::isfinite(canny_high) && canny_high >= canny_low,
              "ObjectSegmentOptions.canny_high", canny_high, "must be >= canny_low");
  CheckOption(dilate_px >= 0 && dilate_px <= 15, "ObjectSegmentOptions.dilate_px", dilate_px,
              "must be in [0, 15]");
  CheckOption(std::isfinite(smooth_sigma_px) && smooth_sigma_px >= 0 && smooth_sigma_px <= 10,
              "ObjectSegmentOptions.smooth_sigma_px", smooth_sigma_px, "must be in [0, 10]");
  CheckOption(downsample == 1 || downsample == 2 || downsample == 4,
              "ObjectSegmentOptions.downsample", downsample, "must be 1, 2 or 4");
  CheckOption(min_area_px >= 1, "ObjectSegmentOptions.min_area_px", min_area_px, "must be >= 1");
  CheckOption(std::isfinite(max_area_fraction) && max_area_fraction > 0 && max_area_fraction <= 1,
              "ObjectSegmentOptions.max_area_fraction", max_area_fraction, "must be in (0, 1]");
}

namespace {

cv::Mat Square(int radius) {
  return cv::getStructuringElement(cv::MORPH_RECT, {2 * radius + 1, 2 * radius + 1});
}

// Sides of the image that each component of `labels` touches.
std::vector<unsigned> SidesTouched(const cv::Mat1i& labels, int count) {
  std::vector<unsigned> sides(count, 0);
  const int w = labels.cols, h = labels.rows;
  for (int x = 0; x < w; ++x) {
    sides[labels(0, x)] |= kBorderTop;
    sides[labels(h - 1, x)] |= kBorderBottom;
  }
  for (int y = 0; y < h; ++y) {
    sides[labels(y, 0)] |= kBorderLeft;
    sides[labels(y, w - 1)] |= kBorderRight;
  }
  return sides;
}

int PopCount(unsigned v) { return __builtin_popcount(v); }

// Steps 1-5 on `image`: each pixel's object as a region root id (0 = background). Object ids
// are arbitrary; DescribeObjects orders them.
cv::Mat1i RegionLabels(const cv::Mat& image, const ObjectSegmentOptions& o, int dilate_px,
                       int& regions_out) {
  const int w = image.cols, h = image.rows;
  const long max_area = static_cast<long>(o.max_area_fraction * w * h);

  // Steps 1-3: grey (or colour gradient), Canny, dilation.
  cv::Mat1b grey;  // needed for grey input or grey edges only
  if (image.channels() == 1) {
    grey = image;
  } else if (!o.colour_edges) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  }
  cv::Mat1b edges;
  if (o.colour_edges && image.channels() == 3) {
    // Canny on the colour gradient: per pixel, the Sobel gradient of the channel where it is
    // strongest, so that two objects of equal brightness but different colour stay apart.
    cv::Mat1s dx(h, w), dy(h, w);
    cv::Mat sx, sy;  // 16-bit, three channels
    cv::Sobel(image, sx, CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
    cv::Sobel(image, sy, CV_16S, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
    for (int y = 0; y < h; ++y) {
      const short* ax = sx.ptr<short>(y);
      const short* ay = sy.ptr<short>(y);
      short *bx = dx[y], *by = dy[y];
      for (int x = 0; x < w; ++x) {
        int best = 0, strongest = -1;
        for (int c = 0; c < 3; ++c) {
          const int m = std::abs(ax[3 * x + c]) + std::abs(ay[3 * x + c]);
          if (m > strongest) {
            strongest = m;
            best = c;
          }
        }
        bx[x] = ax[3 * x + best];
        by[x] = ay[3 * x + best];
      }
    }
    cv::Canny(dx, dy, edges, o.canny_low, o.canny_high, true);
  } else {
    cv::Canny(grey, edges, o.canny_low, o.canny_high, 3, true);
  }
  if (dilate_px > 0) cv::dilate(edges, edges, Square(dilate_px));

  // Step 4: gap and hole filling. The regions between the dilated edges that touch no image
  // side are holes; those touching one side (and not too large) are objects cut by the border;
  // the rest is background.
  cv::Mat1b open_space = edges == 0;
  cv::Mat1i region;
  const int regions = cv::connectedComponents(open_space, region, 4, CV_32S);
  const std::vector<unsigned> sides = SidesTouched(region, regions);
  // Region areas, and the edge pixels (label 0) that the growth below may hand out.
  std::vector<long> region_area(regions, 0);
  std::vector<int> band;
  for (int y = 0; y < h; ++y) {
    const int* r = region[y];
    for (int x = 0; x < w; ++x) {
      ++region_area[r[x]];
      if (r[x] == 0) band.push_back(y * w + x);
    }
  }
  std::vector<unsigned char> hole(regions, 0);
  for (int k = 1; k < regions; ++k) {  // 0 is the edge pixels
    const int touched = PopCount(sides[k]);
    hole[k] = touched == 0 || (o.keep_border_objects && touched == 1 && region_area[k] <= max_area);
  }
  // Each edge pixel within dilate_px + 1 of a region joins its nearest region (8-connected
  // growth, ties to the first neighbour in a fixed order): an object gets back the band the
  // dilation took from it, edge lines between background regions stay background, and two
  // objects that touch stay two.
  int* grown_label = region.ptr<int>();
  std::vector<int> grown;
  for (int step = 0; step <= dilate_px && !band.empty(); ++step) {
    grown.clear();
    std::vector<int> rest;
    rest.reserve(band.size());
    for (int p : band) {
      const int x = p % w, y = p / w;
      int found = 0;
      for (int dy = -1; dy <= 1 && !found; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= h) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx;
          if (xx < 0 || xx >= w || (dx == 0 && dy == 0)) continue;
          const int v = grown_label[yy * w + xx];
          if (v > 0) {
            found = v;
            break;
          }
        }
      }
      if (found) {
        grown.push_back(p);
        grown.push_back(found);
      } else {
        rest.push_back(p);
      }
    }
    // Labels are written after the pass so that one step grows by exactly one pixel.
    for (std::size_t i = 0; i < grown.size(); i += 2) grown_label[grown[i]] = grown[i + 1];
    band.swap(rest);
  }

  // Region colours and adjacencies, for merging the parts of one object.
  std::vector<Eigen::Vector3d> region_colour(regions, Eigen::Vector3d::Zero());
  std::vector<long> count(regions, 0);
  const cv::Mat3b bgr_in = image.channels() == 3 ? cv::Mat3b(image) : cv::Mat3b();
  std::vector<std::pair<int, int>> touching;
  for (int y = 0; y < h; ++y) {
    const int* r = region[y];
    const int* below = y + 1 < h ? region[y + 1] : nullptr;
    for (int x = 0; x < w; ++x) {
      const int v = r[x];
      if (v == 0) continue;
      if (hole[v]) {
        if (!bgr_in.empty()) {
          const cv::Vec3b& c = bgr_in(y, x);
          region_colour[v] += Eigen::Vector3d(c[0], c[1], c[2]);
        } else {
          region_colour[v] += Eigen::Vector3d::Constant(grey(y, x));
        }
        ++count[v];
      }
      if (x + 1 < w && r[x + 1] != 0 && r[x + 1] != v) touching.emplace_back(v, r[x + 1]);
      if (below && below[x] != 0 && below[x] != v) touching.emplace_back(v, below[x]);
    }
  }
  std::sort(touching.begin(), touching.end());
  touching.erase(std::unique(touching.begin(), touching.end()), touching.end());
  std::vector<int> parent(regions);
  for (int k = 0; k < regions; ++k) parent[k] = k;
  auto find = [&](int k) {
    while (parent[k] != k) k = parent[k] = parent[parent[k]];
    return k;
  };
  auto unite = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  std::vector<unsigned char> near_background(regions, 0);
  std::vector<int> largest_hole_neighbour(regions, 0);
  for (auto [a, b] : touching) {
    for (int k = 0; k < 2; ++k, std::swap(a, b)) {
      if (!hole[a]) continue;
      if (!hole[b]) {
        near_background[a] = 1;
        continue;
      }
      if (!largest_hole_neighbour[a] || count[b] > count[largest_hole_neighbour[a]]) {
        largest_hole_neighbour[a] = b;
      }
    }
    if (hole[a] && hole[b] && a < b) {
      // Parts of one surface: same chromaticity and similar brightness.
      const Eigen::Vector3d ca = region_colour[a] / std::max(count[a], 1L);
      const Eigen::Vector3d cb = region_colour[b] / std::max(count[b], 1L);
      const double sa = ca.sum(), sb = cb.sum();
      if (sa > 1 && sb > 1 && (ca / sa - cb / sb).lpNorm<1>() < o.merge_colour_tolerance &&
          std::abs(std::log(sa / sb)) < o.merge_brightness_tolerance) {
        unite(a, b);
      }
    }
  }
  // A hole no background touches lies inside other holes (a label on a box): it is part of the
  // largest one around it, as filling the box's outline would have made it.
  for (int k = 1; k < regions; ++k) {
    if (hole[k] && !near_background[k] && largest_hole_neighbour[k]) {
      unite(k, largest_hole_neighbour[k]);
    }
  }

  // Step 5: Gaussian smoothing of the object masks (spurs and one-pixel notches go), then the
  // objects as components of merged regions.
  cv::Mat1b filled(h, w);
  for (int i = 0; i < w * h; ++i)
    filled(i) = (grown_label[i] > 0 && hole[grown_label[i]]) ? 255 : 0;
  if (o.smooth_sigma_px > 0) {
    const int k = 2 * static_cast<int>(std::ceil(2.5 * o.smooth_sigma_px)) + 1;
    cv::GaussianBlur(filled, filled, {k, k}, o.smooth_sigma_px, o.smooth_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  cv::Mat1i comp(h, w, 0);
  for (int y = 0; y < h; ++y) {
    const int* r = region[y];
    const unsigned char* f = filled[y];
    int* c = comp[y];
    for (int x = 0; x < w; ++x) {
      const int v = r[x];
      if (v != 0 && hole[v] && f[x] >= 128) c[x] = find(v);
    }
  }
  regions_out = regions;
  return comp;
}

// Areas, boxes, moments, colours and border flags of the regions of `comp` (ids < regions) on
// the full-resolution image; objects too small or too large dropped, the rest numbered in raster
// order of their first pixel.
ObjectSegmentation DescribeObjects(const cv::Mat1i& comp, int regions, const cv::Mat& image,
                                   const cv::Mat1b& grey, const ObjectSegmentOptions& o) {
  const int w = image.cols, h = image.rows;
  const long max_area = static_cast<long>(o.max_area_fraction * w * h);
  std::vector<long> area(regions, 0);
  std::vector<cv::Rect> box(regions);
  std::vector<int> first_pixel(regions, -1);
  for (int y = 0; y < h; ++y) {
    const int* c = comp[y];
    for (int x = 0; x < w; ++x) {
      const int root = c[x];
      if (root == 0) continue;
      if (area[root]++ == 0) {
        box[root] = cv::Rect(x, y, 1, 1);
        first_pixel[root] = y * w + x;
      } else {
        box[root] |= cv::Rect(x, y, 1, 1);
      }
    }
  }
  ObjectSegmentation out;
  std::vector<int> root_of = {0};  // label -> region root
  // Raster order of each object's first pixel.
  std::vector<std::pair<int, int>> first;  // (first pixel index, root)
  for (int k = 1; k < regions; ++k) {
    if (area[k] < o.min_area_px || area[k] > max_area) continue;
    first.emplace_back(first_pixel[k], k);
  }
  std::sort(first.begin(), first.end());
  for (const auto& [pixel, k] : first) {
    ImageObject obj;
    obj.label = static_cast<int>(out.objects.size()) + 1;
    obj.area_px = area[k];
    obj.box = box[k];
    root_of.push_back(k);
    out.objects.push_back(obj);
  }
  out.labels = cv::Mat1i(h, w, 0);
  const cv::Mat3b bgr = image.channels() == 3 ? cv::Mat3b(image) : cv::Mat3b();
  for (ImageObject& obj : out.objects) {
    // Raw moments about the box corner (well conditioned), up to order 3: per row the exact
    // integer sums of 1, x, x^2, x^3 over the object's pixels, combined with the row's powers.
    double m[4][4] = {};
    long long colour_sum[3] = {0, 0, 0};
    const int k_comp = root_of[obj.label];
    for (int y = obj.box.y; y < obj.box.y + obj.box.height; ++y) {
      const int* c = comp[y];
      int* lab = out.labels[y];
      long long sx[4] = {0, 0, 0, 0};
      for (int x = obj.box.x; x < obj.box.x + obj.box.width; ++x) {
        if (c[x] != k_comp) continue;
        lab[x] = obj.label;
        const long long xx = x - obj.box.x;
        sx[0] += 1;
        sx[1] += xx;
        sx[2] += xx * xx;
        sx[3] += xx * xx * xx;
        if (!bgr.empty()) {
          const cv::Vec3b& v = bgr(y, x);
          colour_sum[0] += v[0];
          colour_sum[1] += v[1];
          colour_sum[2] += v[2];
        } else {
          colour_sum[0] += grey(y, x);
        }
      }
      if (sx[0] == 0) continue;
      const double yy = y - obj.box.y;
      const double py[4] = {1, yy, yy * yy, yy * yy * yy};
      for (int i = 0; i < 4; ++i) {
        for (int j = 0; i + j < 4; ++j) m[i][j] += static_cast<double>(sx[i]) * py[j];
      }
    }
    const Eigen::Vector3d colour =
        bgr.empty() ? Eigen::Vector3d::Constant(static_cast<double>(colour_sum[0]))
                    : Eigen::Vector3d(static_cast<double>(colour_sum[0]),
                                      static_cast<double>(colour_sum[1]),
                                      static_cast<double>(colour_sum[2]));
    const cv::Moments mo(m[0][0], m[1][0], m[0][1], m[2][0], m[1][1], m[0][2], m[3][0], m[2][1],
                         m[1][2], m[0][3]);
    obj.centroid = {obj.box.x + mo.m10 / mo.m00, obj.box.y + mo.m01 / mo.m00};
    double hu[7];
    cv::HuMoments(mo, hu);
    for (int i = 0; i < 7; ++i) obj.hu[i] = hu[i];
    obj.mean_bgr = colour / mo.m00;
    if (obj.box.x == 0) obj.border |= kBorderLeft;
    if (obj.box.y == 0) obj.border |= kBorderTop;
    if (obj.box.x + obj.box.width == w) obj.border |= kBorderRight;
    if (obj.box.y + obj.box.height == h) obj.border |= kBorderBottom;
  }
  // Boundary pixels (a 4-neighbour outside the object or the image side) for the spread.
  std::vector<double> spread(out.objects.size() + 1, 0.0);
  for (const ImageObject& obj : out.objects) {
    const int v = obj.label;
    for (int y = obj.box.y; y < obj.box.y + obj.box.height; ++y) {
      const int* l = out.labels[y];
      const int* up = y > 0 ? out.labels[y - 1] : nullptr;
      const int* down = y + 1 < h ? out.labels[y + 1] : nullptr;
      for (int x = obj.box.x; x < obj.box.x + obj.box.width; ++x) {
        if (l[x] != v) continue;
        const bool boundary = x == 0 || x + 1 == w || !up || !down || l[x - 1] != v ||
                              l[x + 1] != v || up[x] != v || down[x] != v;
        if (!boundary) continue;
        const double dx = x - obj.centroid.x();
        spread[v] += dx * dx;
      }
    }
  }
  for (ImageObject& obj : out.objects) {
    obj.centroid_x_spread = std::sqrt(spread[obj.label]) / static_cast<double>(obj.area_px);
  }
  return out;
}

}  // namespace

ObjectSegmentation SegmentObjects(const cv::Mat& image, const ObjectSegmentOptions& o) {
  o.Check();
  if (image.empty()) ThrowBadInput("object segmentation: the image is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    ThrowBadInput("object segmentation: the image must be 8-bit grey or BGR");
  }
  const cv::Mat1b grey = image.channels() == 1 ? cv::Mat1b(image) : cv::Mat1b();  // grey input
  const int f = o.downsample;
  if (f == 1 || image.cols < 32 * f || image.rows < 32 * f) {
    int regions = 0;
    const cv::Mat1i comp = RegionLabels(image, o, o.dilate_px, regions);
    return DescribeObjects(comp, regions, image, grey, o);
  }
  // Masks at 1/f resolution (the edges, filling and growth cost f^2 less), described on the
  // full-resolution image; the sub-pixel sides are measured at full resolution downstream.
  cv::Mat small;
  cv::resize(image, small, {image.cols / f, image.rows / f}, 0, 0, cv::INTER_AREA);
  // The dilation closes gaps of about its size: halved at half resolution, it closes the same
  // gaps and keeps objects as thin as at full resolution.
  const int dilate = std::max(1, o.dilate_px / f);
  int regions = 0;
  const cv::Mat1i comp_small = RegionLabels(small, o, dilate, regions);
  cv::Mat1i comp(image.rows, image.cols, 0);
  cv::resize(comp_small, comp(cv::Rect(0, 0, small.cols * f, small.rows * f)),
             {small.cols * f, small.rows * f}, 0, 0, cv::INTER_NEAREST);
  return DescribeObjects(comp, regions, image, grey, o);
}

}  // namespace stereoplanes::range
