#include "stereoplanes/range/correspond.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "stereoplanes/core/error.h"
#include "stereoplanes/core/segmentation.h"

namespace stereoplanes::range {

void CorrespondOptions::Check() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  CheckOption(std::isfinite(min_disparity_px) && min_disparity_px >= 0,
              "CorrespondOptions.min_disparity_px", min_disparity_px, "must be >= 0");
  CheckOption(std::isfinite(max_disparity_px) &&
                  (max_disparity_px == 0 || max_disparity_px > min_disparity_px),
              "CorrespondOptions.max_disparity_px", max_disparity_px,
              "must be 0 (the image width) or > min_disparity_px");
  CheckOption(positive(row_tolerance_px), "CorrespondOptions.row_tolerance_px", row_tolerance_px,
              "must be > 0");
  CheckOption(std::isfinite(row_tolerance_rel) && row_tolerance_rel >= 0,
              "CorrespondOptions.row_tolerance_rel", row_tolerance_rel, "must be >= 0");
  CheckOption(positive(area_tolerance), "CorrespondOptions.area_tolerance", area_tolerance,
              "must be > 0");
  CheckOption(positive(box_tolerance), "CorrespondOptions.box_tolerance", box_tolerance,
              "must be > 0");
  CheckOption(positive(shape_tolerance), "CorrespondOptions.shape_tolerance", shape_tolerance,
              "must be > 0");
  CheckOption(positive(colour_tolerance), "CorrespondOptions.colour_tolerance", colour_tolerance,
              "must be > 0");
  CheckOption(positive(weak_cue_cap), "CorrespondOptions.weak_cue_cap", weak_cue_cap,
              "must be > 0");
  CheckOption(positive(max_cost), "CorrespondOptions.max_cost", max_cost, "must be > 0");
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double LogHu(double h) {
  const double a = std::abs(h);
  if (a < 1e-30) return 0;
  return (h > 0 ? 1.0 : -1.0) * std::log10(a);
}

// Minimum-cost assignment of rows to columns (rows <= columns), Kuhn-Munkres with potentials.
// Returns the column of each row.
std::vector<int> Assign(const std::vector<std::vector<double>>& cost) {
  const int n = static_cast<int>(cost.size());
  const int m = n ? static_cast<int>(cost[0].size()) : 0;
  std::vector<double> u(n + 1, 0), v(m + 1, 0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, kInf);
    std::vector<char> used(m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  std::vector<int> col(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (p[j] > 0) col[p[j] - 1] = j - 1;
  }
  return col;
}

}  // namespace

double PairCost(const ImageObject& l, const ImageObject& r, int image_width,
                const CorrespondOptions& o) {
  // Epipolar band: tops, bottoms or centroids agree (a border or an occluder may change one).
  const double tol =
      std::max(o.row_tolerance_px, o.row_tolerance_rel * std::max(l.box.height, r.box.height));
  const double row =
      std::min({std::abs(static_cast<double>(l.box.y - r.box.y)),
                std::abs(static_cast<double>((l.box.y + l.box.height) - (r.box.y + r.box.height))),
                std::abs(l.centroid.y() - r.centroid.y())}) /
      tol;
  if (row > 1) return kInf;
  // Disparity in the search range: of the centroids, or of the uncut box side.
  const bool cut = ((l.border | r.border) & (kBorderLeft | kBorderRight)) != 0;
  double d = l.centroid.x() - r.centroid.x();
  if ((l.border | r.border) & kBorderLeft) {
    d = (l.box.x + l.box.width) - (r.box.x + r.box.width);
  } else if ((l.border | r.border) & kBorderRight) {
    d = l.box.x - r.box.x;
  }
  const double max_d = o.max_disparity_px > 0 ? o.max_disparity_px : image_width;
  const double slack = 1.0;
  if (d < o.min_disparity_px - slack || d > max_d + slack) return kInf;

  // Strong cues: rows, height, colour. Weak cues (an occluder or the border changes them in one
  // view only): width, area, shape, together at most weak_cue_cap.
  double cost = row;
  cost += std::abs(std::log(static_cast<double>(l.box.height) / r.box.height)) / o.box_tolerance;
  cost += (Chromaticity(l.mean_bgr) - Chromaticity(r.mean_bgr)).lpNorm<1>() / o.colour_tolerance;
  if (!cut) {
    double weak =
        std::abs(std::log(static_cast<double>(l.box.width) / r.box.width)) / o.box_tolerance;
    weak += std::abs(std::log(static_cast<double>(l.area_px) / r.area_px)) / o.area_tolerance;
    double shape = 0;
    for (int i = 0; i < 3; ++i) shape += std::abs(LogHu(l.hu[i]) - LogHu(r.hu[i]));
    weak += shape / o.shape_tolerance;
    cost += std::min(weak, o.weak_cue_cap);
  }
  return cost;
}

ObjectCorrespondence MatchObjects(const ObjectSegmentation& left, const ObjectSegmentation& right,
                                  const CorrespondOptions& o) {
  o.Check();
  const int nl = static_cast<int>(left.objects.size());
  const int nr = static_cast<int>(right.objects.size());
  const int width = left.labels.cols;
  ObjectCorrespondence out;
  // Infeasible pairs get a cost no feasible assignment reaches, and are dropped afterwards.
  const double big = 1e6;
  const bool transpose = nl > nr;
  const int rows = transpose ? nr : nl, cols = transpose ? nl : nr;
  std::vector<std::vector<double>> cost(rows, std::vector<double>(cols, big));
  std::vector<std::vector<double>> raw(nl, std::vector<double>(nr, kInf));
  for (int i = 0; i < nl; ++i) {
    for (int j = 0; j < nr; ++j) {
      raw[i][j] = PairCost(left.objects[i], right.objects[j], width, o);
      const double c = raw[i][j] <= o.max_cost ? raw[i][j] : big;
      (transpose ? cost[j][i] : cost[i][j]) = c;
    }
  }
  std::vector<int> partner_of_left(nl, -1);
  if (rows > 0 && cols > 0) {
    const std::vector<int> col = Assign(cost);
    for (int r = 0; r < rows; ++r) {
      const int i = transpose ? col[r] : r, j = transpose ? r : col[r];
      if (i < 0 || j < 0 || !(raw[i][j] <= o.max_cost)) continue;
      partner_of_left[i] = j;
    }
  }
  std::vector<char> right_used(nr, 0);
  for (int i = 0; i < nl; ++i) {
    const int j = partner_of_left[i];
    if (j < 0) {
      out.unmatched_left.push_back(i);
      continue;
    }
    right_used[j] = 1;
    out.pairs.push_back({i, j, raw[i][j], std::exp(-raw[i][j] / 4)});
  }
  for (int j = 0; j < nr; ++j) {
    if (!right_used[j]) out.unmatched_right.push_back(j);
  }
  return out;
}

}  // namespace stereoplanes::range
