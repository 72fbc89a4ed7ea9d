#include "stereoplanes/segment/segment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <span>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/simd.h"

namespace stereoplanes::segment {
namespace {

// Union-find over the pixels with Felzenszwalb-Huttenlocher's per-component state: size and
// internal difference (the largest edge weight of its minimum spanning tree; weights are
// integers), and the merge limit derived from them: an edge of integer weight w may join a
// component when w <= internal + k / size, i.e. when w <= floor(internal + k / size). That integer
// is kept beside each node's parent, so that the test of an edge reads one 8-byte node per side
// (the pixel's, then its root's). The arrays live in the caller's scratch: no allocation per image
// once warm.
struct Node {
  int parent;
  int limit;  // roots: floor(internal + k / size)
};
struct SetState {
  int size;
  int internal;
};
class DisjointSet {
 public:
  DisjointSet(int n, double k, std::vector<Node>& node, std::vector<SetState>& state,
              std::vector<int>& k_over_size)
      : node_(node), state_(state), k_over_size_(k_over_size) {
    node_.resize(n);
    // floor(k / size) by size, saturated (see Join); 0 beyond the table, where size > k.
    const double sizes = std::min(std::floor(k) + 1, static_cast<double>(n));
    k_over_size_.resize(static_cast<std::size_t>(std::max(sizes, 1.0)) + 1);
    k_over_size_[0] = 0;
    for (std::size_t size = 1; size < k_over_size_.size(); ++size) {
      k_over_size_[size] =
          static_cast<int>(std::min(std::floor(k / static_cast<double>(size)), 1e9));
    }
    const int limit = k_over_size_[1];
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
    // floor(internal + k / size) = internal + floor(k / size), internal being an integer; limits
    // beyond any weight (tiny components, huge k) saturate: the test is the same.
    const int q = s.size < static_cast<int>(k_over_size_.size()) ? k_over_size_[s.size] : 0;
    node_[a].limit = std::min(s.internal + q, 1000000000);
    return a;
  }
  int Size(int root) const { return state_[root].size; }
  int Limit(int root) const { return node_[root].limit; }

 private:
  std::vector<Node>& node_;
  std::vector<SetState>& state_;
  std::vector<int>& k_over_size_;
};

// Per-thread scratch of the graph segmentation, kept between calls: the edge list and the
// union-find arrays of a 640x480 image are ~11 MB, and fresh pages each call cost more than the
// segmentation itself on a virtual machine (page faults).
struct GraphScratch {
  cv::Mat1b planes[3];                 // the image's channels
  std::vector<std::uint16_t> weights;  // per direction plane, per pixel
  std::vector<std::uint32_t> edges;    // pixel index << 2 | direction, sorted by weight
  std::vector<int> count;
  std::vector<Node> node;
  std::vector<SetState> state;
  std::vector<int> k_over_size;
  std::vector<std::uint8_t> large;        // per pixel: its component is already >= min_region_px
  std::vector<std::uint8_t> small_edges;  // per pixel: bit k = its edge k touches a small one
  std::vector<std::uint32_t> second;      // those edges, sorted by weight
};

// L1 colour differences of n pixel pairs, channel by channel: out[x] = |b0 - b1| + |g0 - g1| +
// |r0 - r1| at x.
SP_SIMD_CLONES void EdgeWeights(const uchar* __restrict b0, const uchar* __restrict g0,
                                const uchar* __restrict r0, const uchar* __restrict b1,
                                const uchar* __restrict g1, const uchar* __restrict r1, int n,
                                std::uint16_t* __restrict out) {
  for (int x = 0; x < n; ++x) {
    out[x] = static_cast<std::uint16_t>(std::abs(b0[x] - b1[x]) + std::abs(g0[x] - g1[x]) +
                                        std::abs(r0[x] - r1[x]));
  }
}

// Felzenszwalb-Huttenlocher on an 8-connected grid; weights are L1 colour differences (integers
// in [0, 765]), sorted by counting sort into buckets (the weight of an edge is its bucket's).
cv::Mat1i GraphSegment(const cv::Mat3b& img, const SegmentOptions& o) {
  const int w = img.cols, h = img.rows;
  constexpr int kMaxWeight = 3 * 255;
  thread_local GraphScratch scratch;
  std::vector<int>& count = scratch.count;
  count.assign(kMaxWeight + 2, 0);
  // Neighbours right, down, down-right, up-right.
  const int dx[4] = {1, 0, 1, 1};
  // Each edge's weight, computed once, in one plane per direction (kNoEdge where the neighbour
  // is outside the image), from the image's channels as planes (the loops vectorise).
  const std::size_t npx = static_cast<std::size_t>(w) * h;
  std::vector<std::uint16_t>& wts = scratch.weights;
  wts.resize(4 * npx);
  constexpr std::uint16_t kNoEdge = 0xFFFF;
  cv::Mat1b* planes = scratch.planes;
  for (cv::Mat1b& c : scratch.planes) c.create(h, w);  // kept between calls
  cv::split(img, planes);
  for (int y = 0; y < h; ++y) {
    // The neighbour rows of directions right, down, down-right, up-right.
    const int ny[4] = {y, y + 1, y + 1, y - 1};
    for (int k = 0; k < 4; ++k) {
      std::uint16_t* out = wts.data() + k * npx + static_cast<std::size_t>(y) * w;
      const int n = ny[k] >= 0 && ny[k] < h ? w - dx[k] : 0;
      if (n > 0)
        EdgeWeights(planes[0][y], planes[1][y], planes[2][y], planes[0][ny[k]] + dx[k],
                    planes[1][ny[k]] + dx[k], planes[2][ny[k]] + dx[k], n, out);
      std::fill(out + n, out + w, kNoEdge);
    }
  }
  // The counting sort's buckets; four histograms, summed, so that runs of equal weights do not
  // wait on one counter.
  {
    std::array<std::array<int, kMaxWeight + 2>, 4> hist{};
    for (int k = 0; k < 4; ++k) {
      const std::uint16_t* q = wts.data() + k * npx;
      for (std::size_t i = 0; i < npx; ++i) {
        if (q[i] != kNoEdge) ++hist[k][q[i] + 1];
      }
    }
    for (int i = 0; i <= kMaxWeight + 1; ++i) {
      count[i] = hist[0][i] + hist[1][i] + hist[2][i] + hist[3][i];
    }
  }
  for (int i = 1; i < static_cast<int>(count.size()); ++i) count[i] += count[i - 1];
  // Edges scattered into their buckets in raster order of their pixel, each pixel's in the
  // order of its directions (the order of equal weights decides the result).
  std::vector<std::uint32_t>& edges = scratch.edges;
  edges.resize(static_cast<std::size_t>(count.back()));
  {
    std::vector<int> pos(count.begin(), count.end() - 1);
    const std::uint16_t* q[4] = {wts.data(), wts.data() + npx, wts.data() + 2 * npx,
                                 wts.data() + 3 * npx};
    for (std::size_t i = 0; i < npx; ++i) {
      const std::uint32_t e = static_cast<std::uint32_t>(i) << 2;
      for (std::uint32_t k = 0; k < 4; ++k) {
        if (q[k][i] != kNoEdge) edges[pos[q[k][i]]++] = e | k;
      }
    }
  }
  // Edge endpoints: the pixel and its neighbour in the edge's direction.
  const int step[4] = {1, w, w + 1, 1 - w};
  DisjointSet sets(w * h, o.graph_k, scratch.node, scratch.state, scratch.k_over_size);
  for (int wt = 0; wt <= kMaxWeight; ++wt) {
    for (int i = count[wt]; i < count[wt + 1]; ++i) {
      const int pa = static_cast<int>(edges[i] >> 2);
      const int a = sets.Find(pa);
      if (wt > sets.Limit(a)) continue;  // joins nothing, whatever the other side's root
      const int b = sets.Find(pa + step[edges[i] & 3]);
      if (a != b && wt <= sets.Limit(b)) sets.Join(a, b, wt);
    }
  }
  // Small components join the neighbour across their weakest edge (edges in weight order). An
  // edge between two pixels whose components are already large cannot join anything (sizes
  // only grow): only the edges touching a pixel of a small component are visited, gathered in
  // the order of the full list (by weight, then by pixel and direction).
  std::vector<std::uint8_t>& large = scratch.large;
  large.resize(npx);
  for (std::size_t i = 0; i < npx; ++i) {
    large[i] = sets.Size(sets.Find(static_cast<int>(i))) >= o.min_region_px;
  }
  std::vector<std::uint8_t>& mark = scratch.small_edges;
  mark.assign(npx, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (large[i]) continue;
      // Its own edges, and its neighbours' edges that end at it (left, up, up-left, down-left).
      mark[i] |= 0xF;
      if (x > 0) mark[i - 1] |= 1;
      if (y > 0) mark[i - w] |= 2;
      if (x > 0 && y > 0) mark[i - w - 1] |= 4;
      if (x > 0 && y + 1 < h) mark[i + w - 1] |= 8;
    }
  }
  std::fill(count.begin(), count.end(), 0);
  std::vector<std::uint32_t>& second = scratch.second;
  second.clear();
  for (std::size_t i = 0; i < npx; ++i) {
    if (!mark[i]) continue;
    for (std::uint32_t k = 0; k < 4; ++k) {
      if ((mark[i] >> k & 1) && wts[k * npx + i] != kNoEdge) ++count[wts[k * npx + i] + 1];
    }
  }
  for (int i = 1; i < static_cast<int>(count.size()); ++i) count[i] += count[i - 1];
  second.resize(static_cast<std::size_t>(count.back()));
  {
    std::vector<int> pos(count.begin(), count.end() - 1);
    for (std::size_t i = 0; i < npx; ++i) {
      if (!mark[i]) continue;
      for (std::uint32_t k = 0; k < 4; ++k) {
        const std::uint16_t wt = wts[k * npx + i];
        if ((mark[i] >> k & 1) && wt != kNoEdge) {
          second[pos[wt]++] = static_cast<std::uint32_t>(i) << 2 | k;
        }
      }
    }
  }
  for (int wt = 0; wt <= kMaxWeight; ++wt) {
    for (int i = count[wt]; i < count[wt + 1]; ++i) {
      const int pa = static_cast<int>(second[i] >> 2), pb = pa + step[second[i] & 3];
      if (large[pa] & large[pb]) continue;
      const int a = sets.Find(pa), b = sets.Find(pb);
      if (a != b && (sets.Size(a) < o.min_region_px || sets.Size(b) < o.min_region_px)) {
        sets.Join(a, b, wt);
      }
    }
  }
  cv::Mat1i labels(h, w);
  for (int y = 0; y < h; ++y) {
    int* l = labels[y];
    for (int x = 0; x < w; ++x) l[x] = sets.Find(y * w + x);
  }
  return labels;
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
// nearest to each pixel's own colour. `labels` holds dense ids in [0, n), changed in place into
// a subset of them; pixels are written only between passes, so in place is order-free.
void AbsorbEdgeStrips(cv::Mat1i& labels, int n, const cv::Mat3b& img, double max_thickness) {
  const int w = labels.cols, h = labels.rows;
  std::vector<int> area(n, 0), perimeter(n, 0);
  std::vector<std::array<std::int64_t, 3>> sum(n, {0, 0, 0});
  for (int y = 0; y < h; ++y) {
    const int* up = labels[std::max(y - 1, 0)];
    const int* row = labels[y];
    const int* down = labels[std::min(y + 1, h - 1)];
    const uchar* p = img.ptr<uchar>(y);
    // Runs of one label: integer sums, the same in any order. A pixel is on the perimeter when
    // a 4-neighbour has another label; out-of-image neighbours are clamped to the pixel itself
    // (never another label), and along the row only a run's ends can differ.
    for (int x = 0; x < w;) {
      const int l = row[x];
      int e = x + 1;
      while (e < w && row[e] == l) ++e;
      area[l] += e - x;
      std::int64_t b = 0, g = 0, r = 0;
      int across = 0;
      for (int u = x; u < e; ++u) {
        b += p[3 * u];
        g += p[3 * u + 1];
        r += p[3 * u + 2];
        across += (up[u] != l) | (down[u] != l);
      }
      sum[l][0] += b;
      sum[l][1] += g;
      sum[l][2] += r;
      // The ends, when their only other-label neighbour is along the row.
      const bool left_end = x > 0 && up[x] == l && down[x] == l;
      const bool right_end = e < w && e - 1 != x && up[e - 1] == l && down[e - 1] == l;
      const bool single = e - 1 == x && x == 0 && e < w && up[x] == l && down[x] == l;
      perimeter[l] += across + left_end + right_end + single;
      x = e;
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
  std::vector<int> frontier, next;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (strip[labels(y, x)]) frontier.push_back(y * w + x);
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
        const int l = labels(ny[k], nx[k]);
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
        labels(frontier[i] / w, frontier[i] % w) = assign[i];
        progress = true;
      }
    }
    // Strips with no wide neighbour at all (e.g. an image made only of strips) stay as they
    // were: their pixels were never written.
    if (!progress) break;
    frontier.swap(next);
  }
}

// Boundary pixels given to the neighbouring region they resemble: a pixel next to another
// region moves to it when its colour is at least `min_difference` (sum over channels) from the
// mean of its own region's pixels around it (5 x 5) and under half as far from that region's. The
// graph segmentation can join a surface's outermost column to the region across a blurred edge (a
// box's two leftmost columns in the floor's region, through the mixed pixels of its bottom-left
// corner), which puts the box's boundary two pixels inside its edge, out of reach of its matching
// window. Local means, not region means: a shaded wall is 150 grey levels at the top and 66 beside
// the floor. Each pass reads the previous pass's labels (order-free); its moves are then applied
// in raster order, but none that would leave a region smaller than `min_region_px` (`area`: the
// regions' sizes, by label, kept up to date). Returns whether any pixel moved.
bool RefineBoundaryPixels(cv::Mat1i& labels, const cv::Mat3b& img, double min_difference,
                          std::vector<int>& area, int min_region_px) {
  const int w = labels.cols, h = labels.rows;
  std::vector<std::pair<int, int>> moves;  // pixel index, new label
  for (int y = 0; y < h; ++y) {
    const int* row = labels[y];
    const int* up = y > 0 ? labels[y - 1] : nullptr;
    const int* down = y + 1 < h ? labels[y + 1] : nullptr;
    // The 5 x 5 window's rows, clamped to the image.
    const int y0 = std::max(y - 2, 0), y1 = std::min(y + 2, h - 1);
    for (int x = 0; x < w; ++x) {
      const int own = row[x];
      const bool boundary = (x > 0 && row[x - 1] != own) || (x + 1 < w && row[x + 1] != own) ||
                            (up && up[x] != own) || (down && down[x] != own);
      if (!boundary) continue;
      // Colour sums of the labels around (at most a few), the pixel itself left out.
      std::array<int, 8> lab;
      std::array<std::array<int, 4>, 8> sum;  // B, G, R, count; the first nl set
      int nl = 0;
      const int x0 = std::max(x - 2, 0), x1 = std::min(x + 2, w - 1);
      for (int yy = y0; yy <= y1; ++yy) {
        const int* lr = labels[yy];
        const uchar* cr = img.ptr<uchar>(yy);
        int k = 0;  // the label of the previous pixel: runs share it
        for (int xx = x0; xx <= x1; ++xx) {
          if (xx == x && yy == y) continue;
          const int l = lr[xx];
          if (k >= nl || lab[k] != l) {
            k = 0;
            while (k < nl && lab[k] != l) ++k;
            if (k == nl) {
              if (nl == static_cast<int>(lab.size())) continue;
              lab[nl] = l;
              sum[nl++] = {0, 0, 0, 0};
            }
          }
          const uchar* c = cr + 3 * xx;
          sum[k][0] += c[0];
          sum[k][1] += c[1];
          sum[k][2] += c[2];
          ++sum[k][3];
        }
      }
      const uchar* p = img.ptr<uchar>(y) + 3 * x;
      auto distance = [&](int k) {
        const double n = sum[k][3];
        return std::abs(p[0] - sum[k][0] / n) + std::abs(p[1] - sum[k][1] / n) +
               std::abs(p[2] - sum[k][2] / n);
      };
      double d_own = -1, d_best = 1e300;
      int best = -1;
      for (int k = 0; k < nl; ++k) {
        if (lab[k] == own) {
          d_own = distance(k);
        } else if (sum[k][3] >= 3) {
          const double d = distance(k);
          if (d < d_best) {
            d_best = d;
            best = lab[k];
          }
        }
      }
      // A pixel alone of its region in the window has no local colour to judge by: it stays.
      if (d_own < 0 || best < 0) continue;
      if (d_own >= min_difference && 2 * d_best < d_own) moves.push_back({y * w + x, best});
    }
  }
  bool moved = false;
  for (const auto& [i, l] : moves) {
    int& from = labels(i / w, i % w);
    if (area[from] <= min_region_px) continue;
    --area[from];
    ++area[l];
    from = l;
    moved = true;
  }
  return moved;
}

// Renumbers non-negative ids below `bound` (default: the pixel count, which bounds the pixel
// indices the segmenters use as ids) to 0..n-1 in raster order of first appearance, in place.
// Runs of one id along a row look the map up once.
void Relabel(cv::Mat1i& labels, int bound = -1) {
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
  CheckOption(boundary_refine_passes >= 0 && boundary_refine_passes <= 5,
              "SegmentOptions.boundary_refine_passes", boundary_refine_passes, "must be in [0, 5]");
  CheckOption(std::isfinite(boundary_refine_min_difference) && boundary_refine_min_difference >= 0,
              "SegmentOptions.boundary_refine_min_difference", boundary_refine_min_difference,
              "must be finite and >= 0");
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
  cv::Mat1i labels =
      o.method == SegmentMethod::kGraph ? GraphSegment(smoothed, o) : MeanShiftSegment(smoothed, o);
  Relabel(labels);
  if (o.max_strip_thickness_px > 0) {
    double max_label = 0;
    cv::minMaxLoc(labels, nullptr, &max_label);
    const int n = static_cast<int>(max_label) + 1;
    AbsorbEdgeStrips(labels, n, bgr, o.max_strip_thickness_px);
    Relabel(labels, n);
  }
  if (o.boundary_refine_passes > 0) {
    double max_label = 0;
    cv::minMaxLoc(labels, nullptr, &max_label);
    const int n = static_cast<int>(max_label) + 1;
    std::vector<int> area(n, 0);
    for (int y = 0; y < labels.rows; ++y) {
      for (const int l : std::span<const int>(labels[y], labels.cols)) ++area[l];
    }
    bool moved = false;
    for (int pass = 0; pass < o.boundary_refine_passes; ++pass) {
      if (!RefineBoundaryPixels(labels, bgr, o.boundary_refine_min_difference, area,
                                o.min_region_px)) {
        break;
      }
      moved = true;
    }
    if (moved) Relabel(labels, n);
  }
  return BuildSegmentation(labels, bgr);
}

}  // namespace stereoplanes::segment
