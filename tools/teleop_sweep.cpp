// vfix teleop --sim --trials N --seed S --sweep-depth-bias-mm B1,B2,.. --sweep-trust T1,T2,.. --out DIR:
// where the fixtures help the human operator model and where they do not. Each cell (depth error
// SD B, trust T) is the paired batch of --trials (each seed with and without fixtures) in
// DIR/bias<B>mm_trust<T>/, resumable as any batch; a list left out is the single --depth-bias-mm or
// --trust. Writes DIR/sweep.csv (a row per cell) and prints it as a table.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "teleop_options.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/sim/paired_comparison.hpp"

namespace vfix::tools {

namespace fs = std::filesystem;

namespace {

std::string cell_folder(double bias_mm, double trust) {
  std::ostringstream s;
  s << "bias" << bias_mm << "mm_trust" << trust;
  return s.str();
}

// One cell's figures over the seeds that have both trials.
struct SweepCell {
  double bias_mm = 0, trust = 0;
  int seeds = 0, success_with = 0, success_without = 0, passive = 0, trials = 0;
  sim::PairedComparison place_time, place_attempts, contacts;
};

SweepCell summarise(const std::vector<TrialRow>& rows, double bias_mm, double trust, const TeleopOptions& o) {
  SweepCell c;
  c.bias_mm = bias_mm;
  c.trust = trust;
  std::map<unsigned, const TrialRow*> with, without;
  for (const TrialRow& r : rows) {
    const unsigned seed = static_cast<unsigned>(std::stoul(r.at("seed")));
    if (seed < o.seed || seed >= o.seed + static_cast<unsigned>(o.trials)) continue;
    (r.at("fixtures") == "1" ? with : without)[seed] = &r;
    ++c.trials;
    c.passive += r.at("passive") == "1";
  }
  std::vector<double> time_a, time_b, place_a, place_b, contact_a, contact_b;
  for (const auto& [seed, a] : with) {
    const auto b = without.find(seed);
    if (b == without.end()) continue;
    ++c.seeds;
    const bool ok_a = number_in(*a, "success") == 1, ok_b = number_in(*b->second, "success") == 1;
    c.success_with += ok_a;
    c.success_without += ok_b;
    // A failed trial counts as taking the whole time limit (a censored time), as in the batch's table.
    time_a.push_back(ok_a ? number_in(*a, "place_time_s") : o.max_duration_s);
    time_b.push_back(ok_b ? number_in(*b->second, "place_time_s") : o.max_duration_s);
    place_a.push_back(number_in(*a, "place_attempts"));
    place_b.push_back(number_in(*b->second, "place_attempts"));
    contact_a.push_back(number_in(*a, "contacts_other_parts"));
    contact_b.push_back(number_in(*b->second, "contacts_other_parts"));
  }
  c.place_time = sim::compare_paired(time_a, time_b);
  c.place_attempts = sim::compare_paired(place_a, place_b);
  c.contacts = sim::compare_paired(contact_a, contact_b);
  return c;
}

}  // namespace

int run_operator_sweep(const TeleopOptions& o) {
  if (o.trials <= 0) throw std::runtime_error("teleop: a sweep needs --trials N (the seeds of each cell)");
  if (o.operator_model != "human" || !o.operator_trajectory.empty())
    throw std::runtime_error("teleop: --sweep-depth-bias-mm and --sweep-trust are the human operator model's");
  const std::vector<double> biases =
      o.sweep_depth_bias_mm.empty() ? std::vector<double>{o.depth_bias_mm} : o.sweep_depth_bias_mm;
  const std::vector<double> trusts = o.sweep_trust.empty() ? std::vector<double>{o.trust} : o.sweep_trust;
  for (const double b : biases)
    if (!(b >= 0 && b <= 50)) throw std::runtime_error("teleop: --sweep-depth-bias-mm: each SD in 0..50 mm");
  for (const double t : trusts)
    if (!(t >= 0 && t <= 1)) throw std::runtime_error("teleop: --sweep-trust: each trust in 0..1");
  fs::create_directories(o.out);
  std::vector<SweepCell> cells;
  for (const double bias : biases) {
    for (const double trust : trusts) {
      TeleopOptions cell = o;
      cell.depth_bias_mm = bias;
      cell.trust = trust;
      cell.out = (fs::path(o.out) / cell_folder(bias, trust)).string();
      if (!o.curve_report_only) {
        std::printf("\n== depth error SD %g mm, trust %g: %s\n", bias, trust, cell.out.c_str());
        std::fflush(stdout);
        run_trials(cell);  // a failed trial is a finding here, not an error
      }
      cells.push_back(summarise(read_finished_trials((fs::path(cell.out) / "trials.csv").string()), bias, trust, o));
    }
  }
  std::ostringstream csv;
  csv << "depth_bias_mm,trust,seeds,success_with,success_without,place_time_median_with_s,"
         "place_time_median_without_s,place_time_median_difference_s,place_time_p,place_attempts_median_with,"
         "place_attempts_median_without,contacts_median_with,contacts_median_without,passive_trials,trials\n";
  std::printf("\nsweep over seeds %u..%u (place time of a failed trial: the %g s limit; p: Wilcoxon signed-rank)\n",
              o.seed, o.seed + static_cast<unsigned>(o.trials) - 1, o.max_duration_s);
  std::printf("%8s %6s %5s %9s %9s %10s %10s %9s %6s %9s %9s %8s\n", "bias_mm", "trust", "seeds", "succ_with",
              "succ_w/o", "place_with", "place_w/o", "diff_s", "p", "attempts", "contacts", "passive");
  bool all_passive = true;
  for (const SweepCell& c : cells) {
    csv << c.bias_mm << ',' << c.trust << ',' << c.seeds << ',' << c.success_with << ',' << c.success_without << ','
        << c.place_time.median_a << ',' << c.place_time.median_b << ',' << c.place_time.median_difference << ','
        << c.place_time.p_two_sided << ',' << c.place_attempts.median_a << ',' << c.place_attempts.median_b << ','
        << c.contacts.median_a << ',' << c.contacts.median_b << ',' << c.passive << ',' << c.trials << '\n';
    std::printf("%8g %6g %5d %5d/%-3d %5d/%-3d %10.2f %10.2f %9.2f %6.3f %4g/%-4g %4g/%-4g %4d/%-3d\n", c.bias_mm,
                c.trust, c.seeds, c.success_with, c.seeds, c.success_without, c.seeds, c.place_time.median_a,
                c.place_time.median_b, c.place_time.median_difference, c.place_time.p_two_sided,
                c.place_attempts.median_a, c.place_attempts.median_b, c.contacts.median_a, c.contacts.median_b,
                c.passive, c.trials);
    all_passive = all_passive && c.passive == c.trials;
  }
  const std::string path = (fs::path(o.out) / "sweep.csv").string();
  core::write_file_whole(path, csv.str());
  std::printf("(attempts, contacts: medians with / without fixtures)\nsweep: %s\n", path.c_str());
  return all_passive ? 0 : 2;
}

}  // namespace vfix::tools
