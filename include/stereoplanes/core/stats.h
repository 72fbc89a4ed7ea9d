// Small robust statistics shared by the stages.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace stereoplanes {

/// The element of rank size / 2 (the upper median for an even count), 0 for none. Reorders `v`.
inline double UpperMedian(std::vector<double>& v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

/// The median (the mean of the two middle elements for an even count), 0 for none. Reorders `v`.
inline double Median(std::vector<double>& v) {
  if (v.empty()) return 0;
  const double hi = UpperMedian(v);
  if (v.size() % 2) return hi;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  return 0.5 * (hi + *std::max_element(v.begin(), mid));
}

}  // namespace stereoplanes
