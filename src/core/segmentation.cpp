#include "stereoplanes/core/segmentation.h"

#include <algorithm>
#include <map>
#include <string>
#include <utility>

#include "stereoplanes/core/error.h"

namespace stereoplanes {

std::vector<int> Segmentation::Neighbours(int label) const {
  std::vector<int> out;
  for (const RegionAdjacency& e : adjacency) {
    if (e.a == label) out.push_back(e.b);
    if (e.b == label) out.push_back(e.a);
  }
  std::sort(out.begin(), out.end());
  return out;
}

Eigen::Vector3d Chromaticity(const Eigen::Vector3d& bgr) {
  const double s = bgr.sum();
  return s > 1e-9 ? Eigen::Vector3d(bgr / s) : Eigen::Vector3d::Constant(1.0 / 3);
}

Segmentation BuildSegmentation(const cv::Mat1i& labels, const cv::Mat& image) {
  if (!image.empty() && (image.size() != labels.size() || image.depth() != CV_8U ||
                         (image.channels() != 1 && image.channels() != 3))) {
    ThrowBadInput("segmentation: image must be 8-bit with 1 or 3 channels and the label size");
  }
  int max_label = -1;
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels[y];
    for (int x = 0; x < labels.cols; ++x) {
      if (row[x] < -1) {
        ThrowBadInput("segmentation: label " + std::to_string(row[x]) + " at (" +
                      std::to_string(x) + ", " + std::to_string(y) + ") is below -1");
      }
      max_label = std::max(max_label, row[x]);
    }
  }
  Segmentation seg;
  seg.labels = labels.clone();
  const int n = max_label + 1;
  seg.regions.resize(n);
  std::vector<int> x0(n, labels.cols), y0(n, labels.rows), x1(n, -1), y1(n, -1);
  std::vector<Eigen::Vector2d> sum_xy(n, Eigen::Vector2d::Zero());
  std::vector<Eigen::Vector3d> sum_color(n, Eigen::Vector3d::Zero());
  std::map<std::pair<int, int>, int> edges;
  const int channels = image.empty() ? 0 : image.channels();
  // Shared boundary pairs, counted through a one-entry cache: pixels along a boundary repeat
  // the same pair, so the map is touched about once per boundary piece.
  std::pair<int, int> last_pair{-1, -1};
  int last_count = 0;
  auto count_pair = [&](int l, int other) {
    if (l < 0 || other < 0 || other == l) return;
    const std::pair<int, int> key{std::min(l, other), std::max(l, other)};
    if (key != last_pair) {
      if (last_count > 0) edges[last_pair] += last_count;
      last_pair = key;
      last_count = 0;
    }
    ++last_count;
  };
  // Runs of one label along each row; integer sums, exact in double whatever the order.
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels[y];
    const int* next = y + 1 < labels.rows ? labels[y + 1] : nullptr;
    const uchar* pix = image.empty() ? nullptr : image.ptr<uchar>(y);
    for (int x = 0; x < labels.cols;) {
      const int l = row[x];
      int e = x;
      while (e + 1 < labels.cols && row[e + 1] == l) ++e;
      const int len = e - x + 1;
      if (l >= 0) {
        RegionStats& r = seg.regions[l];
        r.area_px += len;
        x0[l] = std::min(x0[l], x);
        x1[l] = std::max(x1[l], e);
        y0[l] = std::min(y0[l], y);
        y1[l] = std::max(y1[l], y);
        sum_xy[l] +=
            Eigen::Vector2d(0.5 * (static_cast<double>(x) + e) * len, static_cast<double>(y) * len);
        for (int c = 0; c < channels; ++c) {
          long sum = 0;
          for (int k = x; k <= e; ++k) sum += pix[k * channels + c];
          sum_color[l][c] += static_cast<double>(sum);
        }
        if (x == 0 || y == 0 || e == labels.cols - 1 || y == labels.rows - 1) {
          r.touches_border = true;
        }
        if (next) {
          for (int k = x; k <= e; ++k) {
            if (next[k] != l) count_pair(l, next[k]);
          }
        }
      }
      if (e + 1 < labels.cols) count_pair(l, row[e + 1]);
      x = e + 1;
    }
  }
  if (last_count > 0) edges[last_pair] += last_count;
  for (int l = 0; l < n; ++l) {
    RegionStats& r = seg.regions[l];
    r.label = l;
    if (r.area_px == 0) continue;
    r.bbox = cv::Rect(x0[l], y0[l], x1[l] - x0[l] + 1, y1[l] - y0[l] + 1);
    r.centroid_px = sum_xy[l] / r.area_px;
    r.mean_color = sum_color[l] / r.area_px;
  }
  seg.adjacency.reserve(edges.size());
  for (const auto& [key, count] : edges) seg.adjacency.push_back({key.first, key.second, count});
  return seg;
}

void UpdateSegmentation(Segmentation& seg, const cv::Mat1i& labels, const std::vector<int>& changed,
                        const cv::Rect& area, const cv::Mat& image) {
  const cv::Rect all(0, 0, labels.cols, labels.rows);
  // One pixel more on every side: the changed regions' 4-neighbours are inside the crop.
  const cv::Rect crop = (area + cv::Size(2, 2) - cv::Point(1, 1)) & all;
  const Segmentation part =
      BuildSegmentation(labels(crop), image.empty() ? cv::Mat() : image(crop));
  std::vector<char> is_changed(std::max(seg.regions.size(), part.regions.size()), 0);
  for (int l : changed) {
    if (l >= 0 && l < static_cast<int>(is_changed.size())) is_changed[l] = 1;
  }
  if (part.regions.size() > seg.regions.size()) seg.regions.resize(part.regions.size());
  for (int l : changed) {
    if (l < 0 || l >= static_cast<int>(part.regions.size())) continue;
    RegionStats r = part.regions[l];
    r.label = l;
    if (r.area_px > 0) {
      r.bbox += crop.tl();
      r.centroid_px += Eigen::Vector2d(crop.x, crop.y);
      r.touches_border = r.bbox.x == 0 || r.bbox.y == 0 || r.bbox.br().x == labels.cols ||
                         r.bbox.br().y == labels.rows;
    }
    seg.regions[l] = r;
  }
  for (int l = 0; l < static_cast<int>(seg.regions.size()); ++l) seg.regions[l].label = l;
  std::vector<RegionAdjacency> adjacency;
  for (const RegionAdjacency& e : seg.adjacency) {
    if (!is_changed[e.a] && !is_changed[e.b]) adjacency.push_back(e);
  }
  for (const RegionAdjacency& e : part.adjacency) {
    if (is_changed[e.a] || is_changed[e.b]) adjacency.push_back(e);
  }
  std::sort(adjacency.begin(), adjacency.end(), [](const auto& x, const auto& y) {
    return std::make_pair(x.a, x.b) < std::make_pair(y.a, y.b);
  });
  seg.adjacency = std::move(adjacency);
  labels.copyTo(seg.labels);
}

}  // namespace stereoplanes
