#pragma once
// The paired comparison of a trial series: each seed run with and without fixtures under the same
// operator, so each seed gives one difference. Medians, and the Wilcoxon signed-rank test (exact,
// from the distribution of the rank sum over all sign patterns; tied |differences| take mid-ranks,
// zero differences are dropped, as in Wilcoxon 1945 and most statistics packages' default).

#include <cstddef>
#include <vector>

namespace vfix::sim {

struct PairedComparison {
  std::size_t pairs = 0;    ///< Seeds with both values finite.
  std::size_t nonzero = 0;  ///< ...whose difference is not zero (the test's n).
  double median_a = 0, median_b = 0;
  double median_difference = 0;  ///< Median of a - b over the pairs.
  double w_plus = 0;             ///< Sum of the ranks of |a - b| where a > b.
  double p_two_sided = 1;        ///< Exact two-sided p of the signed-rank test (1 without nonzero pairs).
};

/// a[i] and b[i] are one seed's values; pairs with a non-finite value are left out.
/// Throws std::invalid_argument when the lengths differ or there are more than 200 pairs.
PairedComparison compare_paired(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace vfix::sim
