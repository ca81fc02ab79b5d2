#pragma once
// Percentiles of a run of any length in constant memory: a histogram with geometric bins, so
// that a quantile is known to within one bin's relative width whether the run lasted a second
// or a day. add() is allocation-free and wait-free (one logarithm), fit for the 1 kHz loop.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace vfix::core {

/// Values in [kLowest, kHighest] land in bins 1 % wide; values below count in the first bin and
/// values above in the last (the exact maximum is kept besides).
class LogHistogram {
 public:
  static constexpr double kLowest = 1e-7, kHighest = 10.0, kRatio = 1.01;
  static constexpr std::size_t kBins = 1853;  // ceil(log(kHighest / kLowest) / log(kRatio)) + 1

  void add(double value) noexcept {
    if (!(value == value)) return;  // NaN: not a duration
    ++count_;
    max_ = count_ == 1 ? value : std::max(max_, value);
    std::size_t bin = 0;
    if (value > kLowest) {
      const double index = std::log(value / kLowest) / std::log(kRatio);
      bin = std::min(kBins - 1, static_cast<std::size_t>(index) + 1);
    }
    ++counts_[bin];
  }

  std::uint64_t count() const noexcept { return count_; }
  double max() const noexcept { return max_; }

  /// The q-quantile (0 <= q <= 1), as the upper edge of the bin that holds it (at most 1 % above
  /// the true value, never below it), capped by the maximum; 0 for an empty histogram.
  double quantile(double q) const noexcept {
    if (count_ == 0) return 0;
    const double wanted = std::clamp(q, 0.0, 1.0) * static_cast<double>(count_);
    std::uint64_t seen = 0;
    for (std::size_t bin = 0; bin < kBins; ++bin) {
      seen += counts_[bin];
      if (static_cast<double>(seen) >= wanted && seen > 0)
        return bin == kBins - 1 ? max_ : std::min(max_, kLowest * std::pow(kRatio, static_cast<double>(bin)));
    }
    return max_;
  }

  void clear() noexcept {
    counts_.fill(0);
    count_ = 0;
    max_ = 0;
  }

 private:
  std::array<std::uint64_t, kBins> counts_{};
  std::uint64_t count_ = 0;
  double max_ = 0;
};

}  // namespace vfix::core
