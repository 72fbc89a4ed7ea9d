#include "stereoplanes/segment/segment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"

namespace stereoplanes::segment {
namespace {

// Union-find over the pixels with Felzenszwalb-Huttenlocher's per-component state: size and
// internal difference (the largest edge weight of its minimum spanning tree; weights are
// integers), and the merge limit derived from them: an edge of integer weight w may join a
// component when w <= internal + k / size, i.e. when w <= internal + floor(k / size). That integer
// is kept beside each node's parent, so that the test of an edge reads one 8-byte node per side
// (the pixel's, then its root's); floor(k / size) comes from a table (no division per join). The
// arrays live in the caller's scratch: no allocation per image once warm.
struct Node {
  int parent;
  int limit;  // roots: internal + floor(k / size)
};
struct SetState {
  int size;
  int internal;
};
// Limits beyond any weight (tiny components, huge k) saturate: the test is the same.
constexpr int kLimitCap = 1000000000;
class DisjointSet {
 public:
  DisjointSet(int n, double k, std::vector<Node>& node, std::vector<SetState>& state,
              std::vector<int>& k_over_size)
      : node_(node), state_(state), k_over_size_(k_over_size) {
    // floor(k / s) for the sizes s <= k (0 beyond), capped.
    const int sizes = static_cast<int>(std::min(std::floor(k), static_cast<double>(n)));
    k_over_size_.resize(static_cast<std::size_t>(sizes) + 1);
    k_over_size_[0] = kLimitCap;
    for (int sz = 1; sz <= sizes; ++sz) {
      k_over_size_[sz] = static_cast<int>(std::min(std::floor(k / sz), double{kLimitCap}));
    }
    node_.resize(n);
    const int limit = KOverSize(1);
    for (int i = 0; i < n; ++i) node_[i] = Node{i, limit};
    state_.assign(n, SetState{1, 0});
  }
  int Find(int x) {
    while (node_[x].parent != x) {
      node_[x].parent = node_[node_[x].parent].parent;
      x = node_[x].parent;
    }
    return x;
  }
  // Joins the sets of roots a and b; returns the new root.
  int Join(int a, int b, int weight) {
    if (state_[a].size < state_[b].size) std::swap(a, b);
    node_[b].parent = a;
    SetState& s = state_[a];
    s.size += state_[b].size;
    s.internal = std::max({s.internal, state_[b].internal, weight});
    node_[a].limit = std::min(s.internal + KOverSize(s.size), kLimitCap);
    return a;
  }
  int Size(int root) const { return state_[root].size; }
  int Limit(int root) const { return node_[root].limit; }

 private:
  int KOverSize(int size) const {
    return size < static_cast<int>(k_over_size_.size()) ? k_over_size_[size] : 0;
  }

  std::vector<Node>& node_;
  std::vector<SetState>& state_;
  std::vector<int>& k_over_size_;
};

// Per-thread scratch of the graph segmentation, kept between calls: the edge list and the
// union-find arrays of a 640x480 image are ~9 MB, and fresh pages each call cost more than the
// segmentation itself on a virtual machine (page faults).
struct GraphScratch {
  std::vector<std::uint32_t> edges;  // pixel index << 2 | direction, sorted by weight
  std::vector<int> count;
  std::vector<Node> node;
  std::vector<SetState> state;
  std::vector<std::uint8_t> large;    // per pixel: its component is already >= min_region_px
  std::vector<std::uint16_t> weight;  // per edge code 4 p + k: its weight, or none
  std::vector<int> k_over_size;
  std::vector<int> dense;  // root -> dense label
};

// Felzenszwalb-Huttenlocher on an 8-connected grid; weights are L1 colour differences (integers
// in [0, 765]), sorted by counting sort into buckets (the weight of an edge is its bucket's).
// Writes dense labels (0..n-1 in raster order of each region's first pixel) into `labels` and
// returns n.
int GraphSegment(const cv::Mat3b& img, const SegmentOptions& o, cv::Mat1i& labels) {
  const int w = img.cols, h = img.rows, n = w * h;
  constexpr int kMaxWeight = 3 * 255;
  constexpr std::uint16_t kNoEdge = 0xFFFF;
  thread_local GraphScratch scratch;
  std::vector<int>& count = scratch.count;
  count.assign(kMaxWeight + 2, 0);
  // Edge e = 4 p + k joins pixel p to its neighbour in direction k: right, down, down-right,
  // up-right. Edges sort by weight, then by e (the order of equal weights decides the result).
  std::vector<std::uint16_t>& weight = scratch.weight;
  weight.resize(static_cast<std::size_t>(n) * 4);
  const int dx[4] = {1, 0, 1, 1};
  for (int y = 0; y < h; ++y) {
    const uchar* p = img.ptr<uchar>(y);
    const uchar* rows[4] = {p, y + 1 < h ? img.ptr<uchar>(y + 1) : nullptr,
                            y + 1 < h ? img.ptr<uchar>(y + 1) : nullptr,
                            y > 0 ? img.ptr<uchar>(y - 1) : nullptr};
    for (int k = 0; k < 4; ++k) {
      std::uint16_t* out = weight.data() + static_cast<std::size_t>(y) * w * 4 + k;
      const int xend = rows[k] ? w - dx[k] : 0;
      const uchar* q = rows[k] ? rows[k] + 3 * dx[k] : nullptr;
      for (int x = 0; x < xend; ++x) {
        out[4 * x] = static_cast<std::uint16_t>(std::abs(p[3 * x] - q[3 * x]) +
                                                std::abs(p[3 * x + 1] - q[3 * x + 1]) +
                                                std::abs(p[3 * x + 2] - q[3 * x + 2]));
      }
      for (int x = std::max(xend, 0); x < w; ++x) out[4 * x] = kNoEdge;
    }
  }
  for (const std::uint16_t wt : weight) {
    if (wt != kNoEdge) ++count[wt + 1];
  }
  for (int i = 1; i < static_cast<int>(count.size()); ++i) count[i] += count[i - 1];
  std::vector<std::uint32_t>& edges = scratch.edges;
  edges.resize(static_cast<std::size_t>(count.back()));
  {
    std::vector<int> pos(count.begin(), count.end() - 1);
    for (std::size_t e = 0; e < weight.size(); ++e) {
      if (weight[e] != kNoEdge) edges[pos[weight[e]]++] = static_cast<std::uint32_t>(e);
    }
  }
  // Edge endpoints: the pixel and its neighbour in the edge's direction.
  const int step[4] = {1, w, w + 1, 1 - w};
  DisjointSet sets(n, o.graph_k, scratch.node, scratch.state, scratch.k_over_size);
  // Consecutive edges often leave the same pixel (its directions share a weight): its root is
  // carried over, updated by the edge's join. Roots do not depend on which Finds ran, so this
  // only saves work.
  int last_pa = -1, root_a = -1;
  for (int wt = 0; wt <= kMaxWeight; ++wt) {
    for (int i = count[wt]; i < count[wt + 1]; ++i) {
      const int pa = static_cast<int>(edges[i] >> 2);
      const int a = pa == last_pa ? root_a : sets.Find(pa);
      const int b = sets.Find(pa + step[edges[i] & 3]);
      last_pa = pa;
      root_a = a;
      if (a == b) continue;
      if (wt <= sets.Limit(a) && wt <= sets.Limit(b)) root_a = sets.Join(a, b, wt);
    }
  }
  // Small components join the neighbour across their weakest edge (edges in weight order). An
  // edge between two pixels whose components are already large cannot join anything (sizes
  // only grow): those edges, nearly all of them, are skipped without a Find.
  std::vector<std::uint8_t>& large = scratch.large;
  large.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) large[i] = sets.Size(sets.Find(i)) >= o.min_region_px;
  last_pa = -1;
  for (int wt = 0; wt <= kMaxWeight; ++wt) {
    for (int i = count[wt]; i < count[wt + 1]; ++i) {
      const int pa = static_cast<int>(edges[i] >> 2), pb = pa + step[edges[i] & 3];
      if (large[pa] & large[pb]) continue;
      const int a = pa == last_pa ? root_a : sets.Find(pa);
      const int b = sets.Find(pb);
      last_pa = pa;
      root_a = a;
      if (a != b && (sets.Size(a) < o.min_region_px || sets.Size(b) < o.min_region_px)) {
        root_a = sets.Join(a, b, wt);
      }
    }
  }
  // Dense ids in raster order of each root's first pixel.
  std::vector<int>& dense = scratch.dense;
  dense.assign(static_cast<std::size_t>(n), -1);
  int next = 0;
  labels.create(h, w);
  for (int y = 0; y < h; ++y) {
    int* l = labels[y];
    for (int x = 0; x < w; ++x) {
      int& d = dense[sets.Find(y * w + x)];
      if (d < 0) d = next++;
      l[x] = d;
    }
  }
  return next;
}

// Mean-shift filtering, then 4-connected components of identical filtered colour, then small
// components merged into the neighbour of closest mean colour.
cv::Mat1i MeanShiftSegment(const cv::Mat3b& img, const SegmentOptions& o) {
  cv::Mat3b filtered;
  cv::pyrMeanShiftFiltering(img, filtered, o.meanshift_spatial_radius, o.meanshift_color_radius);
  const int w = img.cols, h = img.rows;
  std::vector<Node> node;
  std::vector<SetState> state;
  std::vector<int> k_over_size;
  DisjointSet sets(w * h, 1.0, node, state, k_over_size);  // k unused: no merge thresholds here
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec3b p = filtered(y, x);
      if (x + 1 < w && filtered(y, x + 1) == p) {
        const int a = sets.Find(y * w + x), b = sets.Find(y * w + x + 1);
        if (a != b) sets.Join(a, b, 0);
      }
      if (y + 1 < h && filtered(y + 1, x) == p) {
        const int a = sets.Find(y * w + x), b = sets.Find((y + 1) * w + x);
        if (a != b) sets.Join(a, b, 0);
      }
    }
  }
  // Merge small components into the 4-neighbour with the closest filtered colour, repeatedly.
  for (int pass = 0; pass < 4; ++pass) {
    bool changed = false;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int a = sets.Find(y * w + x);
        if (sets.Size(a) >= o.min_region_px) continue;
        int best = -1, best_d = 1 << 30;
        const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
        for (int k = 0; k < 4; ++k) {
          if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
          const int b = sets.Find(ny[k] * w + nx[k]);
          if (b == a) continue;
          const cv::Vec3b p = filtered(y, x), q = filtered(ny[k], nx[k]);
          const int d = std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]);
          if (d < best_d) {
            best_d = d;
            best = b;
          }
        }
        if (best >= 0) {
          sets.Join(a, best, 0);
          changed = true;
        }
      }
    }
    if (!changed) break;
  }
  cv::Mat1i labels(h, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) labels(y, x) = sets.Find(y * w + x);
  }
  return labels;
}

// Edge strips: a blurred or anti-aliased colour edge leaves a band one or two pixels wide whose
// colours lie between the two sides, and a segmenter makes it a region of its own (or a sliver of
// one side). Such a strip separates the two surfaces that actually meet there, and puts their
// boundaries a pixel or two away from the edge that the matcher needs inside its windows. Every
// region thinner than `max_thickness` (2 area / perimeter, about its width) is dissolved: its
// pixels go, grown inwards from its border, to the adjacent wide region whose mean colour is
// nearest to each pixel's own colour. `labels` holds dense ids in [0, n), changed in place to a
// subset of them.
void AbsorbEdgeStrips(cv::Mat1i& labels, int n, const cv::Mat3b& img, double max_thickness) {
  const cv::Mat1i& raw = labels;
  const int w = raw.cols, h = raw.rows;
  std::vector<int> area(n, 0), perimeter(n, 0);
  std::vector<std::array<std::int64_t, 3>> sum(n, {0, 0, 0});
  for (int y = 0; y < h; ++y) {
    const int* up = raw[std::max(y - 1, 0)];
    const int* row = raw[y];
    const int* down = raw[std::min(y + 1, h - 1)];
    const cv::Vec3b* p = img[y];
    for (int x = 0; x < w; ++x) {
      const int l = row[x];
      ++area[l];
      sum[l][0] += p[x][0];
      sum[l][1] += p[x][1];
      sum[l][2] += p[x][2];
      // Out-of-image neighbours are clamped to the pixel itself: never a different label.
      perimeter[l] += (row[std::max(x - 1, 0)] != l) | (row[std::min(x + 1, w - 1)] != l) |
                      (up[x] != l) | (down[x] != l);
    }
  }
  std::vector<char> strip(n, 0);
  bool any = false;
  for (int l = 0; l < n; ++l) {
    if (area[l] == 0) continue;
    strip[l] = perimeter[l] > 0 && 2.0 * area[l] < max_thickness * perimeter[l];
    any |= strip[l] != 0;
  }
  if (!any) return;
  cv::Mat1i& out = labels;  // written only after each pass has read it
  std::vector<int> frontier, next;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (strip[raw(y, x)]) frontier.push_back(y * w + x);
    }
  }
  // Grow the wide regions into the strips one pixel layer per pass (in raster order within a
  // pass, reading only the previous pass's labels: deterministic and order-free).
  std::vector<int> assign;
  while (!frontier.empty()) {
    assign.assign(frontier.size(), -1);
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      const int x = frontier[i] % w, y = frontier[i] / w;
      const cv::Vec3b& p = img(y, x);
      double best = 1e300;
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int k = 0; k < 4; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
        const int l = out(ny[k], nx[k]);
        if (strip[l]) continue;
        const double d = std::abs(p[0] - static_cast<double>(sum[l][0]) / area[l]) +
                         std::abs(p[1] - static_cast<double>(sum[l][1]) / area[l]) +
                         std::abs(p[2] - static_cast<double>(sum[l][2]) / area[l]);
        if (d < best) {
          best = d;
          assign[i] = l;
        }
      }
    }
    next.clear();
    bool progress = false;
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      if (assign[i] < 0) {
        next.push_back(frontier[i]);
      } else {
        out(frontier[i] / w, frontier[i] % w) = assign[i];
        progress = true;
      }
    }
    // Strips with no wide neighbour at all (e.g. an image made only of strips) stay as they
    // were: their pixels were never written.
    if (!progress) break;
    frontier.swap(next);
  }
}

// Renumbers, in place, non-negative ids below `bound` (default: the pixel count, which bounds the
// pixel indices the segmenters use as ids) to 0..n-1 in raster order of first appearance; returns
// n. Runs of one id along a row look the map up once.
int Relabel(cv::Mat1i& labels, int bound = -1) {
  thread_local std::vector<int> map;  // kept between calls (see GraphScratch)
  map.assign(bound < 0 ? labels.total() : static_cast<std::size_t>(bound), -1);
  int next = 0;
  for (int y = 0; y < labels.rows; ++y) {
    int* r = labels[y];
    int last = -1, last_id = -1;
    for (int x = 0; x < labels.cols; ++x) {
      if (r[x] != last) {
        int& m = map[r[x]];
        if (m < 0) m = next++;
        last = r[x];
        last_id = m;
      }
      r[x] = last_id;
    }
  }
  return next;
}

}  // namespace

void SegmentOptions::Check() const {
  CheckOption(std::isfinite(smooth_sigma) && smooth_sigma >= 0 && smooth_sigma <= 5,
              "SegmentOptions.smooth_sigma", smooth_sigma, "must be in [0, 5]");
  CheckOption(std::isfinite(graph_k) && graph_k > 0, "SegmentOptions.graph_k", graph_k,
              "must be > 0");
  CheckOption(meanshift_spatial_radius > 0, "SegmentOptions.meanshift_spatial_radius",
              meanshift_spatial_radius, "must be > 0");
  CheckOption(meanshift_color_radius > 0, "SegmentOptions.meanshift_color_radius",
              meanshift_color_radius, "must be > 0");
  CheckOption(std::isfinite(max_strip_thickness_px) && max_strip_thickness_px >= 0 &&
                  max_strip_thickness_px <= 10,
              "SegmentOptions.max_strip_thickness_px", max_strip_thickness_px,
              "must be in [0, 10]");
  CheckOption(min_region_px >= 1, "SegmentOptions.min_region_px", min_region_px, "must be >= 1");
}

Segmentation SegmentImage(const cv::Mat& image, const SegmentOptions& o) {
  o.Check();
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    ThrowBadInput("segmentation: the image must be 8-bit grey or BGR and not empty");
  }
  cv::Mat3b bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image;
  }
  // A fresh output: assigning bgr first would make GaussianBlur write into the caller's image.
  cv::Mat3b smoothed;
  if (o.smooth_sigma > 0) {
    cv::GaussianBlur(bgr, smoothed, cv::Size(0, 0), o.smooth_sigma);
  } else {
    smoothed = bgr;
  }
  // One label image, fresh (it becomes the result's) and then changed in place.
  cv::Mat1i labels;
  int n = 0;
  if (o.method == SegmentMethod::kGraph) {
    n = GraphSegment(smoothed, o, labels);
  } else {
    labels = MeanShiftSegment(smoothed, o);
    n = Relabel(labels);
  }
  if (o.max_strip_thickness_px > 0) {
    AbsorbEdgeStrips(labels, n, bgr, o.max_strip_thickness_px);
    Relabel(labels, n);
  }
  return BuildSegmentation(std::move(labels), bgr);
}

}  // namespace stereoplanes::segment
