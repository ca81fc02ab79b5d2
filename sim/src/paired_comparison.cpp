#include "vfix/sim/paired_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vfix::sim {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

PairedComparison compare_paired(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("compare_paired: the two series differ in length");
  if (a.size() > 200) throw std::invalid_argument("compare_paired: at most 200 pairs");
  PairedComparison r;
  std::vector<double> va, vb, d;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i]) || !std::isfinite(b[i])) continue;
    va.push_back(a[i]);
    vb.push_back(b[i]);
    d.push_back(a[i] - b[i]);
  }
  r.pairs = d.size();
  r.median_a = median(va);
  r.median_b = median(vb);
  r.median_difference = median(d);

  std::vector<double> nonzero;
  for (double x : d)
    if (x != 0) nonzero.push_back(x);
  r.nonzero = nonzero.size();
  if (nonzero.empty()) return r;
  // Mid-ranks of |d|, doubled so that every rank is an integer.
  std::vector<std::size_t> order(nonzero.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t x, std::size_t y) { return std::abs(nonzero[x]) < std::abs(nonzero[y]); });
  std::vector<int> rank2(nonzero.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && std::abs(nonzero[order[j + 1]]) == std::abs(nonzero[order[i]])) ++j;
    const int doubled = static_cast<int>(i + 1 + j + 1);  // 2 * mid-rank of positions i..j (1-based)
    for (std::size_t k = i; k <= j; ++k) rank2[order[k]] = doubled;
    i = j + 1;
  }
  int w2 = 0, total2 = 0;
  for (std::size_t i = 0; i < nonzero.size(); ++i) {
    total2 += rank2[i];
    if (nonzero[i] > 0) w2 += rank2[i];
  }
  r.w_plus = 0.5 * w2;
  // Under the null each sign is + or - with probability 1/2: count the sign patterns per rank sum.
  std::vector<double> ways(static_cast<std::size_t>(total2) + 1, 0.0);
  ways[0] = 1;
  int reach = 0;
  for (int r2 : rank2) {
    for (int s = reach; s >= 0; --s)
      if (ways[static_cast<std::size_t>(s)] > 0)
        ways[static_cast<std::size_t>(s + r2)] += ways[static_cast<std::size_t>(s)];
    reach += r2;
  }
  const double patterns = std::pow(2.0, static_cast<double>(nonzero.size()));
  double below = 0, above = 0;
  for (int s = 0; s <= total2; ++s) {
    if (s <= w2) below += ways[static_cast<std::size_t>(s)];
    if (s >= w2) above += ways[static_cast<std::size_t>(s)];
  }
  r.p_two_sided = std::min(1.0, 2.0 * std::min(below, above) / patterns);
  return r;
}

}  // namespace vfix::sim
