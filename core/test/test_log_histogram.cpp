#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "vfix/core/log_histogram.hpp"

namespace vfix::core {
namespace {

TEST(LogHistogram, QuantilesAreWithinOnePercentAboveTheExactOnes) {
  std::mt19937 rng(3);
  std::lognormal_distribution<double> duration(std::log(50e-6), 1.0);  // a loop body's spread
  LogHistogram h;
  std::vector<double> all;
  for (int i = 0; i < 200000; ++i) {
    const double x = duration(rng);
    h.add(x);
    all.push_back(x);
  }
  std::sort(all.begin(), all.end());
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    const double exact = all[static_cast<std::size_t>(q * all.size()) - 1];
    EXPECT_GE(h.quantile(q), exact * (1 - 1e-12)) << q;
    EXPECT_LE(h.quantile(q), exact * LogHistogram::kRatio * (1 + 1e-12)) << q;
  }
  EXPECT_EQ(h.max(), all.back());
  EXPECT_EQ(h.quantile(1.0), all.back());
  EXPECT_EQ(h.count(), all.size());
}

TEST(LogHistogram, OutOfRangeAndNanValuesAreHandled) {
  LogHistogram h;
  EXPECT_EQ(h.quantile(0.5), 0.0) << "empty";
  h.add(std::nan(""));
  EXPECT_EQ(h.count(), 0u);
  h.add(0.0);
  h.add(-1.0);
  h.add(100.0);  // above the top bin: counted there, the maximum exact
  EXPECT_EQ(h.count(), 3u);
  EXPECT_LE(h.quantile(0.5), LogHistogram::kLowest);
  EXPECT_EQ(h.max(), 100.0);
  EXPECT_EQ(h.quantile(1.0), 100.0);
  h.clear();
  EXPECT_EQ(h.count(), 0u);
}

}  // namespace
}  // namespace vfix::core
