#include "vfix/perception/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

namespace vfix::perception {

std::map<std::string, ClassScores> evaluate_parts(const std::vector<ReportedPart>& reported,
                                                  const std::vector<GroundTruthPart>& truth, double radius) {
  auto key = [](double stamp) { return std::llround(stamp * 1e6); };
  std::set<long long> stamps;
  for (const auto& r : reported) stamps.insert(key(r.stamp_s));
  for (const auto& t : truth) stamps.insert(key(t.stamp_s));
  std::map<std::string, ClassScores> scores;
  std::map<std::string, double> error_sum;
  for (long long stamp : stamps) {
    std::vector<const ReportedPart*> rs;
    std::vector<const GroundTruthPart*> ts;
    for (const auto& r : reported)
      if (key(r.stamp_s) == stamp) rs.push_back(&r);
    for (const auto& t : truth)
      if (key(t.stamp_s) == stamp) ts.push_back(&t);
    std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < rs.size(); ++i)
      for (std::size_t j = 0; j < ts.size(); ++j) {
        if (rs[i]->class_name != ts[j]->class_name) continue;
        const double d = (rs[i]->p_base - ts[j]->p_base).norm();
        if (d <= radius) pairs.emplace_back(d, i, j);
      }
    std::sort(pairs.begin(), pairs.end());
    std::vector<bool> r_used(rs.size(), false), t_used(ts.size(), false);
    for (const auto& [d, i, j] : pairs) {
      if (r_used[i] || t_used[j]) continue;
      r_used[i] = t_used[j] = true;
      ClassScores& s = scores[rs[i]->class_name];
      ++s.true_positives;
      error_sum[rs[i]->class_name] += d;
      s.max_error_m = std::max(s.max_error_m, d);
      s.errors_m.push_back(d);
      s.found_ids.push_back(ts[j]->id);
    }
    for (std::size_t i = 0; i < rs.size(); ++i)
      if (!r_used[i]) ++scores[rs[i]->class_name].false_positives;
    for (std::size_t j = 0; j < ts.size(); ++j)
      if (!t_used[j]) {
        ClassScores& s = scores[ts[j]->class_name];
        ++s.false_negatives;
        s.missed_ids.push_back(ts[j]->id);
      }
  }
  for (auto& [cls, s] : scores) {
    if (s.true_positives) s.mean_error_m = error_sum[cls] / s.true_positives;
  }
  return scores;
}

}  // namespace vfix::perception
