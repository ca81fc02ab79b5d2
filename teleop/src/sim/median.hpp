#pragma once
// The median of a sample (0 for none), for the simulated session's reports.

#include <algorithm>
#include <vector>

namespace vfix::teleop::sim {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace vfix::teleop::sim
