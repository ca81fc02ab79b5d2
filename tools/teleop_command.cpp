// vfix teleop: the teleoperation session. Today the simulated one (--sim): the paper's bolt
// pick-and-place in MuJoCo, single trials or a seeded series with and without fixtures.
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "teleop_options.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/drivers/force_dimension.hpp"
#include "vfix/live/live_session.hpp"
#include "vfix/sim/experiment.hpp"
#include "vfix/sim/paired_comparison.hpp"

namespace vfix::tools {

std::string batch_description(const TeleopOptions& o) {
  std::ostringstream d;
  d.precision(9);
  d << "operator: " << (o.operator_trajectory.empty() ? o.operator_model : "trajectory " + o.operator_trajectory)
    << "\ntrust: " << o.trust << "\ndepth_bias_mm: " << o.depth_bias_mm << "\ndelay_ms: " << o.delay_ms
    << "\nloss: " << o.loss << "\nscheme: " << o.scheme << "\ntransfer: " << o.transfer
    << "\nlow_tank_damping: " << o.low_tank_damping_Ns_m << "\nforce_scale: " << o.force_scale
    << "\nposition_scale: " << o.position_scale << "\ncamera_hz: " << o.camera_hz
    << "\nmax_duration_s: " << o.max_duration_s << "\nlockstep: " << o.lockstep << "\n";
  // Batches of the first revision predate the line: they carry none.
  if (o.operator_trajectory.empty() && o.operator_model == "human")
    d << "human_model_revision: " << sim::kHumanOperatorRevision << "\n";
  // Options that are off by default are named only when on, so batches from before them resume.
  if (std::isfinite(o.downhill_gap_J)) d << "downhill_gap: " << o.downhill_gap_J << "\n";
  if (o.display_reserve_J != 0) d << "display_reserve: " << o.display_reserve_J << "\n";
  // Left out where the trials are as they were before the option (untared), so those batches
  // still resume; a curve (delay -1) that takes auto says so, since auto tares its delayed points.
  if (!(o.wrist == "untared" || (o.wrist == "auto" && o.delay_ms == 0))) d << "wrist: " << o.wrist << "\n";
  // The task by what it says, not where it lies: a batch resumes in another checkout.
  std::ifstream task(o.task, std::ios::binary);
  std::uint64_t fnv = 14695981039346656037ull;
  for (char c; task.get(c);) fnv = (fnv ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  d << "task: " << std::filesystem::path(o.task).filename().string() << " (FNV-1a " << std::hex << fnv << ")\n";
  if (!o.without_from.empty()) d << "without_from: " << o.without_from << "\n";
  return d.str();
}

bool batch_fits(const std::string& was, const std::string& now, bool report_only, const std::string& folder) {
  if (was == now) return true;
  if (!report_only) return false;
  const std::string key = "human_model_revision: ";
  const auto revision_line = [&](const std::string& d) {
    const auto at = d.find(key);
    return at == std::string::npos ? std::string() : d.substr(at, d.find('\n', at) + 1 - at);
  };
  const auto without = [&](std::string d) {
    const std::string line = revision_line(d);
    if (!line.empty()) d.erase(d.find(line), line.size());
    return d;
  };
  if (without(was) != without(now)) return false;
  const std::string theirs = revision_line(was);
  std::printf("note: the trials in %s ran with the human operator model's revision %s, not this build's %d\n",
              folder.c_str(), theirs.empty() ? "1" : theirs.substr(key.size(), theirs.size() - key.size() - 1).c_str(),
              sim::kHumanOperatorRevision);
  return true;
}

namespace {

// A batch's description without the lines that do not shape its trials without fixtures: the task
// (without fixtures no guidance is computed, so the task plays no part) and where those came from.
std::string description_of_trials_without_fixtures(const std::string& description) {
  std::istringstream in(description);
  std::string kept;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("task: ", 0) != 0 && line.rfind("without_from: ", 0) != 0) kept += line + "\n";
  return kept;
}

// Whether the row's seed is one of the batch's (--seed S --trials N: S .. S + N - 1).
bool seed_in_batch(const TeleopOptions& o, const TrialRow& r) {
  const unsigned seed = static_cast<unsigned>(std::stoul(r.at("seed")));
  return seed >= o.seed && seed < o.seed + static_cast<unsigned>(o.trials);
}

void print_summary(const sim::TrialSummary& s, const std::string& out) {
  std::printf("success: %s (bolt %d%s)\n", s.success ? "yes" : "no", s.target_bolt, s.fixtures ? "" : ", no fixtures");
  if (s.target_bolt >= 0)
    std::printf("target_end: %.1f mm off the hole's axis, base %.1f mm below the rim, tilted %.0f deg\n",
                1e3 * s.target_off_axis_m, 1e3 * s.target_below_rim_m, s.target_tilt_deg);
  std::printf("grasp_time_s: %.2f\nplace_time_s: %.2f\nduration_s: %.2f\npath_length_m: %.3f\n", s.grasp_time_s,
              s.place_time_s, s.duration_s, s.path_length_m);
  std::printf("closest_other_bolt_m: %.4f\n", s.closest_other_bolt_m);
  std::printf(
      "operator: %s; grasp attempts %d, place attempts %d%s, other bolts disturbed %d, contacts with other parts %d\n",
      s.operator_model.c_str(), s.grasp_attempts, s.place_attempts, s.operator_gave_up ? " (gave up)" : "",
      s.parts_disturbed, s.contacts_other_parts);
  std::printf("operator's perception error: at grasp %.4f m, at release %.4f m (-1: not reached)\n",
              s.perception_error_grasp_m, s.perception_error_release_m);
  const std::string held =
      s.held_track_id == constraints::TaskState::kUnseenPart ? "unseen" : std::to_string(s.held_track_id);
  std::printf("phase: holding from %.2f s (track %s); roles at start %s, at grasp %s\n", s.holding_phase_at_s,
              held.c_str(), s.roles_free_ok ? "ok" : "WRONG", s.roles_holding_ok ? "ok" : "WRONG");
  std::printf("max_F_vf_holding_N: %.3f\nmedian_F_ext_holding_N: %.3f\nvf_to_ext_ratio: %.3f\n", s.max_F_vf_holding_N,
              s.median_F_ext_holding_N, s.vf_ext_ratio);
  std::printf("tank_min_J: master %.3f, slave %.3f (H_min %.3f)\n", s.tank_master_min_J, s.tank_slave_min_J,
              s.tank_min_allowed_J);
  std::printf("energy_to_operator_J: delivered %.3f, absorbed %.3f, largest net %.3f of %.3f initial: %s\n",
              s.delivered_to_operator_J, s.absorbed_from_operator_J, s.max_net_to_operator_J, s.initial_tanks_J,
              s.passive ? "passive" : "NOT PASSIVE");
  std::printf("tank_overdrawn_cycles: master %ld, slave %ld\n", s.tank_master_overdrawn_cycles,
              s.tank_slave_overdrawn_cycles);
  if (s.perception_source == "ros") {
    std::printf(
        "overruns: %ld\nperception: %ld PartSets from ROS (median age %.3f s on the session's clock), %llu "
        "frames published (render %.1f ms)\n",
        s.overruns, s.perception_frames, s.ros.part_set_age_p50_s,
        static_cast<unsigned long long>(s.ros.frames_published), s.render_ms_median);
  } else {
    std::printf("overruns: %ld\nperception: %ld frames, %.1f ms median (render %.1f ms)\n", s.overruns,
                s.perception_frames, s.perception_ms_median, s.render_ms_median);
  }
  if (s.nonfinite_commands > 0 || s.implausible_commands > 0)
    std::fprintf(stderr,
                 "error: the controller asked for a non-finite force in %ld cycles and an implausibly large one in %ld "
                 "(zeroed)\n",
                 s.nonfinite_commands, s.implausible_commands);
  std::printf("outputs: %s/log.csv, fixtures.csv, summary.json; plots in %s/plots/\n", out.c_str(), out.c_str());
}

// trials.csv: one row per trial, in this order of columns (the first twenty are the older table's).
}  // namespace

const std::vector<std::string> kTrialColumns = {"seed",
                                                "fixtures",
                                                "success",
                                                "target_bolt",
                                                "grasp_time_s",
                                                "place_time_s",
                                                "duration_s",
                                                "path_length_m",
                                                "closest_other_bolt_m",
                                                "roles_free_ok",
                                                "roles_holding_ok",
                                                "max_F_vf_holding_N",
                                                "median_F_ext_holding_N",
                                                "vf_to_ext_ratio",
                                                "tank_master_min_J",
                                                "tank_slave_min_J",
                                                "max_net_to_operator_J",
                                                "initial_tanks_J",
                                                "passive",
                                                "overruns",
                                                "operator",
                                                "grasp_attempts",
                                                "place_attempts",
                                                "operator_gave_up",
                                                "parts_disturbed",
                                                "contacts_other_parts",
                                                "closest_other_part_m",
                                                "max_net_energy_J",
                                                "perception_error_grasp_m",
                                                "perception_error_release_m"};

std::string csv_line(const TrialRow& row) {
  std::string line;
  for (const std::string& c : kTrialColumns) line += (line.empty() ? "" : ",") + row.at(c);
  return line + "\n";
}

TrialRow trial_row(const sim::TrialSummary& s) {
  const auto num = [](double v) {
    std::ostringstream o;
    o.precision(9);
    o << v;
    return o.str();
  };
  const auto flag = [](bool b) { return std::string(b ? "1" : "0"); };
  return {{"seed", std::to_string(s.seed)},
          {"fixtures", flag(s.fixtures)},
          {"success", flag(s.success)},
          {"target_bolt", std::to_string(s.target_bolt)},
          {"grasp_time_s", num(s.grasp_time_s)},
          {"place_time_s", num(s.place_time_s)},
          {"duration_s", num(s.duration_s)},
          {"path_length_m", num(s.path_length_m)},
          {"closest_other_bolt_m", num(s.closest_other_bolt_m)},
          {"roles_free_ok", flag(s.roles_free_ok)},
          {"roles_holding_ok", flag(s.roles_holding_ok)},
          {"max_F_vf_holding_N", num(s.max_F_vf_holding_N)},
          {"median_F_ext_holding_N", num(s.median_F_ext_holding_N)},
          {"vf_to_ext_ratio", num(s.vf_ext_ratio)},
          {"tank_master_min_J", num(s.tank_master_min_J)},
          {"tank_slave_min_J", num(s.tank_slave_min_J)},
          {"max_net_to_operator_J", num(s.max_net_to_operator_J)},
          {"initial_tanks_J", num(s.initial_tanks_J)},
          {"passive", flag(s.passive)},
          {"overruns", std::to_string(s.overruns)},
          {"operator", s.operator_model},
          {"grasp_attempts", std::to_string(s.grasp_attempts)},
          {"place_attempts", std::to_string(s.place_attempts)},
          {"operator_gave_up", flag(s.operator_gave_up)},
          {"parts_disturbed", std::to_string(s.parts_disturbed)},
          {"contacts_other_parts", std::to_string(s.contacts_other_parts)},
          {"closest_other_part_m", num(s.closest_other_bolt_m)},
          {"max_net_energy_J", num(s.max_net_to_operator_J)},
          {"perception_error_grasp_m", num(s.perception_error_grasp_m)},
          {"perception_error_release_m", num(s.perception_error_release_m)}};
}

// The rows of an earlier run of the same batch (a batch resumes where it stopped).
std::vector<TrialRow> read_finished_trials(const std::string& path) {
  std::vector<TrialRow> rows;
  std::ifstream in(path);
  if (!in) return rows;
  std::string line;
  std::string header;
  for (const std::string& c : kTrialColumns) header += (header.empty() ? "" : ",") + c;
  if (!std::getline(in, line) || line != header) {
    throw std::runtime_error(path + ":1: not the trial table of this version (expected the header " + header +
                             "); move it away or choose another --out to start a new batch");
  }
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    if (cells.size() != kTrialColumns.size()) {
      throw std::runtime_error(path + ":" + std::to_string(number) + ": " + std::to_string(cells.size()) +
                               " cells, expected " + std::to_string(kTrialColumns.size()));
    }
    TrialRow row;
    for (std::size_t i = 0; i < cells.size(); ++i) row[kTrialColumns[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

double number_in(const TrialRow& row, const std::string& column) {
  try {
    return std::stod(row.at(column));
  } catch (const std::exception&) {
    return std::nan("");
  }
}

namespace {

// The paired table of two sets of trials by seed (a - b), over the seeds both hold.
void print_paired(const std::map<unsigned, const TrialRow*>& a_by_seed,
                  const std::map<unsigned, const TrialRow*>& b_by_seed, const char* title, const char* label_a,
                  const char* label_b, const TeleopOptions& o) {
  std::vector<unsigned> seeds;
  for (const auto& [seed, row] : a_by_seed)
    if (b_by_seed.count(seed)) seeds.push_back(seed);
  std::printf("\npaired over %zu seeds (%s; Wilcoxon signed-rank, exact two-sided p):\n", seeds.size(), title);
  std::printf("%-28s %12s %12s %12s %6s %9s\n", "", label_a, label_b, "median diff", "n", "p");
  struct Metric {
    const char* column;
    const char* label;
  };
  for (const Metric m :
       {Metric{"success", "success (1/0)"}, Metric{"place_time_s", "place time [s] (fail: limit)"},
        Metric{"grasp_attempts", "grasp attempts"}, Metric{"place_attempts", "place attempts"},
        Metric{"contacts_other_parts", "contacts with other parts"}, Metric{"parts_disturbed", "other bolts disturbed"},
        Metric{"closest_other_part_m", "closest other bolt [m]"}, Metric{"path_length_m", "path length [m]"},
        Metric{"perception_error_release_m", "belief error at release [m]"},
        Metric{"max_net_energy_J", "largest net energy out [J]"}}) {
    std::vector<double> a, b;
    for (unsigned seed : seeds) {
      const TrialRow &ra = *a_by_seed.at(seed), &rb = *b_by_seed.at(seed);
      double x = number_in(ra, m.column), y = number_in(rb, m.column);
      if (std::string(m.column) == "place_time_s") {
        // A trial that failed counts as taking the whole time limit (a censored time).
        if (number_in(ra, "success") != 1) x = o.max_duration_s;
        if (number_in(rb, "success") != 1) y = o.max_duration_s;
      }
      if (std::string(m.column) == "perception_error_release_m") {
        if (x < 0) x = std::nan("");
        if (y < 0) y = std::nan("");
      }
      a.push_back(x);
      b.push_back(y);
    }
    const sim::PairedComparison c = sim::compare_paired(a, b);
    std::printf("%-28s %12.4g %12.4g %12.4g %6zu %9.3g\n", m.label, c.median_a, c.median_b, c.median_difference,
                c.nonzero, c.p_two_sided);
  }
}

// The paired table: each seed's trial with fixtures against its trial without.
void print_paired_table(const std::vector<TrialRow>& rows, const TeleopOptions& o) {
  std::map<unsigned, const TrialRow*> with, without;
  for (const TrialRow& r : rows) (r.at("fixtures") == "1" ? with : without)[std::stoul(r.at("seed"))] = &r;
  print_paired(with, without, "with fixtures - without", "median with", "without", o);
}

// --against DIR2: this batch's trials with fixtures against DIR2's (two guidance designs), by seed.
void print_designs_paired(const std::vector<TrialRow>& rows, const TeleopOptions& o) {
  namespace fs = std::filesystem;
  const std::vector<TrialRow> theirs = read_finished_trials((fs::path(o.against) / "trials.csv").string());
  if (theirs.empty()) throw std::runtime_error("--against " + o.against + ": no trials.csv with rows there");
  std::map<unsigned, const TrialRow*> mine_with, their_with;
  const auto in_batch = [&](const TrialRow& r) { return seed_in_batch(o, r) && r.at("fixtures") == "1"; };
  for (const TrialRow& r : rows)
    if (in_batch(r)) mine_with[std::stoul(r.at("seed"))] = &r;
  for (const TrialRow& r : theirs)
    if (in_batch(r)) their_with[std::stoul(r.at("seed"))] = &r;
  const std::string title = "with fixtures: " + o.out + " - " + o.against;
  print_paired(mine_with, their_with, title.c_str(), "median this", "against", o);
}

// --without-from DIR: this batch's seeds without fixtures taken from DIR's batch, when it ran with
// the same options but for the task; seeds DIR lacks are run here.
void take_trials_without_fixtures(const TeleopOptions& o, std::vector<TrialRow>& rows) {
  namespace fs = std::filesystem;
  const std::string their_batch = (fs::path(o.without_from) / "batch.txt").string();
  std::ifstream in(their_batch);
  if (!in) throw std::runtime_error("--without-from " + o.without_from + ": no batch.txt (not a --trials folder)");
  std::stringstream theirs;
  theirs << in.rdbuf();
  const std::string wanted = description_of_trials_without_fixtures(batch_description(o));
  if (!batch_fits(description_of_trials_without_fixtures(theirs.str()), wanted, o.curve_report_only, o.without_from)) {
    throw std::runtime_error(their_batch +
                             ": that batch ran with other options than this one (only the task may differ):\n" +
                             theirs.str() + "this run has:\n" + wanted);
  }
  int taken = 0;
  for (const TrialRow& r : read_finished_trials((fs::path(o.without_from) / "trials.csv").string())) {
    if (r.at("fixtures") != "0" || !seed_in_batch(o, r)) continue;
    bool have = false;
    for (const TrialRow& mine : rows) have |= mine.at("seed") == r.at("seed") && mine.at("fixtures") == "0";
    if (!have) rows.push_back(r), ++taken;
  }
  std::printf("without fixtures: %d trials taken from %s\n", taken, o.without_from.c_str());
}

std::atomic<bool> g_stop_requested{false};
void on_stop_signal(int) { g_stop_requested.store(true); }

}  // namespace

int run_trials(const TeleopOptions& o) {
  namespace fs = std::filesystem;
  if (o.curve_report_only && !fs::exists(fs::path(o.out) / "trials.csv"))
    throw std::runtime_error("teleop --report-only: " + o.out + " holds no trials.csv (no batch ran there)");
  fs::create_directories(o.out);
  const std::string batch_path = (fs::path(o.out) / "batch.txt").string();
  if (std::ifstream earlier{batch_path}) {
    std::stringstream was;
    was << earlier.rdbuf();
    if (!batch_fits(was.str(), batch_description(o), o.curve_report_only, o.out)) {
      throw std::runtime_error(batch_path + ": this folder holds a batch run with other options:\n" + was.str() +
                               "this run has:\n" + batch_description(o) + "choose another --out");
    }
  } else {
    core::write_file_whole(batch_path, batch_description(o));
  }
  const std::string table_path = (fs::path(o.out) / "trials.csv").string();
  std::vector<TrialRow> rows = read_finished_trials(table_path);
  const auto write_table = [&] {
    // Rewritten whole after every trial: a reader (or a crash) never sees half a row.
    std::string table;
    for (const std::string& c : kTrialColumns) table += (table.empty() ? "" : ",") + c;
    table += "\n";
    for (const TrialRow& r : rows) table += csv_line(r);
    core::write_file_whole(table_path, table);
  };
  if (!o.without_from.empty()) take_trials_without_fixtures(o, rows), write_table();
  const auto finished = [&](unsigned seed, bool fixtures) {
    for (const TrialRow& r : rows)
      if (r.at("seed") == std::to_string(seed) && r.at("fixtures") == (fixtures ? "1" : "0")) return &r;
    return static_cast<const TrialRow*>(nullptr);
  };
  std::printf("%5s %4s %7s %6s %7s %5s %5s %7s %8s %6s %6s %8s\n", "seed", "vf", "success", "bolt", "place_s", "grasp",
              "place", "path_m", "closest", "roles", "ratio", "passive");
  for (int i = 0; i < o.trials && !o.curve_report_only; ++i) {
    const unsigned seed = o.seed + static_cast<unsigned>(i);
    for (const bool fixtures : {true, false}) {
      if (const TrialRow* done = finished(seed, fixtures)) {
        std::printf("%5u %4s %7s (finished before: %s)\n", seed, fixtures ? "yes" : "no",
                    done->at("success") == "1" ? "yes" : "NO", table_path.c_str());
        continue;
      }
      const std::string dir =
          (fs::path(o.out) / ("seed" + std::to_string(seed) + (fixtures ? "_vf" : "_novf"))).string();
      const sim::TrialSummary s = sim::run_trial(experiment(o, seed, fixtures, dir));
      std::printf("%5u %4s %7s %6d %7.2f %5d %5d %7.3f %8.4f %6s %6.3f %8s\n", seed, fixtures ? "yes" : "no",
                  s.success ? "yes" : "NO", s.target_bolt, s.place_time_s, s.grasp_attempts, s.place_attempts,
                  s.path_length_m, s.closest_other_bolt_m,
                  !fixtures                                 ? "-"
                  : (s.roles_free_ok && s.roles_holding_ok) ? "ok"
                                                            : "WRONG",
                  s.vf_ext_ratio, s.passive ? "yes" : "NO");
      std::fflush(stdout);
      rows.push_back(trial_row(s));
      write_table();
    }
  }
  // The figures of this batch's seeds (rows of other seeds in the table are kept, not counted).
  std::vector<TrialRow> batch;
  for (const TrialRow& r : rows)
    if (seed_in_batch(o, r)) batch.push_back(r);
  int with_n = 0, with_ok = 0, without_n = 0, without_ok = 0, passive = 0, roles = 0;
  double max_ratio = 0;
  for (const TrialRow& r : batch) {
    const bool vf = r.at("fixtures") == "1", ok = r.at("success") == "1";
    (vf ? with_n : without_n)++;
    (vf ? with_ok : without_ok) += ok;
    passive += r.at("passive") == "1";
    if (vf) {
      roles += r.at("roles_free_ok") == "1" && r.at("roles_holding_ok") == "1";
      max_ratio = std::max(max_ratio, number_in(r, "vf_to_ext_ratio"));
    }
  }
  std::printf("with fixtures: success %d/%d; without: %d/%d; passive %d/%d\n", with_ok, with_n, without_ok, without_n,
              passive, with_n + without_n);
  std::printf("with fixtures: roles right in %d/%d trials; largest max|F_vf| / median|F_ext| while holding %.3f\n",
              roles, with_n, max_ratio);
  print_paired_table(batch, o);
  if (!o.against.empty()) print_designs_paired(batch, o);
  std::printf("table: %s\n", table_path.c_str());
  return with_ok == with_n && passive == with_n + without_n ? 0 : 2;
}

std::function<int()> add_teleop_command(CLI::App& app) {
  auto o = std::make_shared<TeleopOptions>();
  CLI::App* cmd = app.add_subcommand("teleop", "Run a teleoperation session (--sim: the simulated pick-and-place)");
  cmd->footer(
      "The simulated session: a seeded MuJoCo table scene, the slave tool under Cartesian impedance, a\n"
      "simulated operator on a simulated Omega 7 who picks a bolt and puts it into the fixture's hole (by\n"
      "default a model of a person who sees only the left camera image; --operator oracle is told the truth);\n"
      "perception runs on the rendered eye-in-hand images and the fixtures follow on-line. Writes DIR/log.csv\n"
      "(1 kHz), DIR/fixtures.csv, DIR/summary.json and DIR/plots/*.png. With --trials N: N seeds from --seed,\n"
      "each with and without fixtures, one folder per trial, a table on stdout, DIR/trials.csv and the paired\n"
      "comparison (medians, Wilcoxon signed-rank); a batch resumes where it stopped (trials.csv's finished\n"
      "rows are kept). Exit status 2 when a trial with fixtures failed or a trial was not passive.");
  cmd->add_flag("--sim", o->sim, "Simulated devices and world");
  cmd->add_option("--config", o->config, "live.yaml: the live session on devices (docs/hardware.md: The live session)")
      ->check(CLI::ExistingFile);
  auto* duration = cmd->add_option("--duration", o->duration_s,
                                   "Live session: seconds to run (default: live.yaml's duration_s; 0 until Ctrl-C)");
  cmd->add_option("--scenario", o->scenario, "Scenario")
      ->capture_default_str()
      ->check(CLI::IsMember({"pick-and-place"}));
  cmd->add_option("--seed", o->seed, "Seed of the scene, the operator's choice and noise")->capture_default_str();
  cmd->add_flag("--lockstep", o->lockstep, "Lock-stepped: as fast as the machine allows (default: 1 kHz wall clock)");
  cmd->add_option("--delay-ms", o->delay_ms, "Master-slave channel delay each way [ms]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--loss", o->loss, "Packet loss probability each way")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.99));
  cmd->add_flag("--no-fixtures", o->no_fixtures, "No guidance (perception is not run)");
  cmd->add_option("--trials", o->trials, "Run N seeded trials with and without fixtures")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--delay-curve", o->curve_delays_ms,
                  "With --trials N: the N seeds at each of these one-way delays [ms] (e.g. 0,50,100,200,250,300,500) "
                  "and each --losses, with fixtures (or --no-fixtures); DIR/curve.csv and DIR/curve.png; resumable")
      ->delimiter(',');
  cmd->add_flag(
      "--report-only", o->curve_report_only,
      "With --delay-curve, a sweep or --trials: run nothing, write the curve (sweep.csv) or the tables from the "
      "trials DIR holds (a point counts the seeds that have finished; a curve's point with none is left out)");
  cmd->add_option("--losses", o->curve_losses, "With --delay-curve: the packet losses each way")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--sweep-depth-bias-mm", o->sweep_depth_bias_mm,
                  "With --trials N: the paired batch at each of these depth-error SDs [mm] of the human operator "
                  "(e.g. 2,6,12) and each --sweep-trust; DIR/sweep.csv; resumable")
      ->delimiter(',');
  cmd->add_option("--sweep-trust", o->sweep_trust,
                  "With --trials N: the paired batch at each of these trusts in guidance (e.g. 0,0.5,1) and each "
                  "--sweep-depth-bias-mm")
      ->delimiter(',');
  cmd->add_option("--task", o->task, "Task file")->capture_default_str()->check(CLI::ExistingFile);
  cmd->add_option("--against", o->against,
                  "With --trials N: also the paired table of this batch's trials with fixtures against those of the "
                  "batch in this folder (another guidance design), over the seeds both have finished")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--without-from", o->without_from,
                  "With --trials N: take the trials without fixtures from this batch folder, run with the same "
                  "options but another --task (without fixtures the task plays no part); its missing seeds run here")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--operator", o->operator_model,
                  "human: a model of a person who sees only the left camera image on a monitor (docs/teleop.md); "
                  "oracle: the scripted operator told the true positions")
      ->capture_default_str()
      ->check(CLI::IsMember({"human", "oracle"}));
  cmd->add_option("--trust", o->trust, "Human operator: how far the hand yields to a pull towards its goal (0..1)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--depth-bias-mm", o->depth_bias_mm,
                  "Human operator: SD of its per-part depth misjudgement along the viewing ray [mm]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 50.0));
  cmd->add_option("--master", o->master,
                  "sim: the simulated Omega 7 held by the operator model; force-dimension: a real Omega 7 through "
                  "Force Dimension's SDK (the person at it is the operator; real time; the camera view is shown, "
                  "see --view)")
      ->capture_default_str()
      ->check(CLI::IsMember({"sim", "force-dimension"}));
  cmd->add_option("--library", o->master_library, "With --master force-dimension: the SDK's libdhd (name or path)")
      ->capture_default_str();
  cmd->add_flag("--view", o->view,
                "Show the left camera image with the fixtures and the tool drawn over it: a window when a display is "
                "present, else DIR/view.mp4 at the camera rate (on by default with --master force-dimension)");
  cmd->add_option("--operator-trajectory", o->operator_trajectory, "CSV t,x,y,z,gripper replacing the operator model")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scheme", o->scheme, "Bilateral scheme")
      ->capture_default_str()
      ->check(CLI::IsMember({"position-force", "position-position"}));
  cmd->add_option("--transfer", o->transfer,
                  "Tank energy transfer: request (a side below 1 J asks for what it lacks below H_desired; the "
                  "other grants it from what it holds above 1 J) or threshold (beta of the level above 0.5 J, "
                  "both ways, every cycle: the classic rule, for comparison)")
      ->capture_default_str()
      ->check(CLI::IsMember({"threshold", "request"}));
  cmd->add_option("--low-tank-damping", o->low_tank_damping_Ns_m,
                  "A handle damper [Ns/m] blended in as the master tank falls below 1 J, full at H_min; what it "
                  "absorbs is not put back in the tank (0: off)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 200.0));
  cmd->add_option("--downhill-gap", o->downhill_gap_J,
                  "With --transfer request: a tank more than this [J] above its peer (the peer's reported level "
                  "plus what is on its way to it) grants what the peer asked for, up to half the difference, even "
                  "from below 1 J (inf: only from above 1 J)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& word) {
            char* end = nullptr;
            const double v = std::strtod(word.c_str(), &end);
            return end != word.c_str() && *end == '\0' && v > 0 ? std::string()
                                                                : "a gap in J above 0, or inf, not '" + word + "'";
          },
          "J > 0 or inf"));
  cmd->add_option("--display-reserve", o->display_reserve_J,
                  "What the low-tank damper absorbs is kept while the master tank is below H_min + this [J], so "
                  "that a tank at H_min can show a force again (0: all of it is discarded)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--wrist", o->wrist,
                  "The wrist force-torque sensor: untared (the operator feels the gripper's 8.8 N, as in the paper), "
                  "tared at the start with the gripper hanging still (contact forces and the held part's weight "
                  "only), compensated (tared, and the gripper's inertia taken off the force the slave sends), or "
                  "auto: untared without delay, tared with --delay-ms above 0")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "untared", "tared", "compensated"}));
  cmd->add_option("--force-scale", o->force_scale, "Position-force: master force per wrist force")
      ->capture_default_str();
  cmd->add_option("--position-scale", o->position_scale, "Tool motion per master motion")->capture_default_str();
  cmd->add_option("--camera-hz", o->camera_hz, "Camera (and perception) rate [Hz]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-duration", o->max_duration_s, "Longest session [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-plots", o->no_plots, "Skip the PNG plots");
  cmd->add_flag("--ros", o->ros,
                "Simulated session on ROS 1 (docs/ros.md): publishes the images, CameraInfo, tf, the parts, fields "
                "and forces, and /clock when lock-stepped (sets /use_sim_time)");
  cmd->add_option("--perception", o->perception,
                  "With --ros: own (the session's detector) or ros (the parts from --parts-topic, e.g. vfix "
                  "perception-node on the published images; lock-stepped, each frame's PartSet is waited for)")
      ->capture_default_str()
      ->check(CLI::IsMember({"own", "ros"}));
  cmd->add_option("--parts-topic", o->parts_topic, "With --perception ros: the vfix_msgs/PartSet topic")
      ->capture_default_str();
  cmd->add_option("--base-frame", o->base_frame, "With --ros: the robot's base frame in tf")->capture_default_str();
  cmd->add_option("--ros-wait", o->ros_wait_s,
                  "With --perception ros: how long to wait for the node, and for each frame's PartSet [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out, "Output folder")->required();
  return [o, duration]() {
    if (!o->config.empty() && o->sim) throw std::runtime_error("teleop: --sim and --config exclude each other");
    if (duration->count() > 0 && !(std::isfinite(o->duration_s) && o->duration_s >= 0)) {
      throw std::runtime_error("teleop: --duration " + duration->as<std::string>() +
                               ": must be a finite number of seconds >= 0 (0: until Ctrl-C)");
    }
    if (!o->config.empty()) {
      const live::LiveConfig config = live::load_live_config(o->config);
      live::LiveOptions lo;
      lo.out_dir = o->out;
      lo.duration_s = o->duration_s;
      lo.progress = [](const std::string& m) { std::fprintf(stderr, "teleop: %s\n", m.c_str()); };
      return live::run_live_session(config, lo);
    }
    if (!o->sim)
      throw std::runtime_error("teleop: choose --sim (the simulated session) or --config live.yaml (devices)");
    if (o->perception == "ros" && !o->ros) throw std::runtime_error("teleop: --perception ros needs --ros");
    if (o->ros && o->trials > 0) throw std::runtime_error("teleop: --ros runs single trials, not --trials");
    for (const auto& [option, given] : {std::pair<const char*, bool>{"--without-from", !o->without_from.empty()},
                                        std::pair<const char*, bool>{"--against", !o->against.empty()}}) {
      if (given &&
          (o->trials == 0 || !o->curve_delays_ms.empty() || !o->sweep_depth_bias_mm.empty() || !o->sweep_trust.empty()))
        throw std::runtime_error(std::string("teleop: ") + option +
                                 " belongs to a paired batch (--trials N, no curve or sweep)");
    }
    if (!o->curve_delays_ms.empty()) {
      if (o->ros) throw std::runtime_error("teleop: --ros runs single trials, not --delay-curve");
      return run_delay_curve(*o);
    }
    const bool real_master = o->master == "force-dimension";
    if (real_master) {
      const auto refuse = [](const char* what) {
        throw std::runtime_error(std::string("teleop: --master force-dimension runs one real-time session, not ") +
                                 what);
      };
      if (o->lockstep) refuse("--lockstep (a person needs the world in real time)");
      if (o->trials > 0) refuse("--trials");
      if (!o->curve_delays_ms.empty()) refuse("--delay-curve");
      if (o->ros) refuse("--ros");
      if (!o->operator_trajectory.empty()) refuse("--operator-trajectory (the person is the operator)");
    }
    if (!o->sweep_depth_bias_mm.empty() || !o->sweep_trust.empty()) {
      if (real_master || o->ros || !o->curve_delays_ms.empty())
        throw std::runtime_error("teleop: a sweep of the operator model runs the simulated operator, alone");
      return run_operator_sweep(*o);
    }
    if (o->trials > 0) return run_trials(*o);
    sim::ExperimentConfig c = experiment(*o, o->seed, !o->no_fixtures, o->out);
    std::fprintf(stderr, "teleop: seed %u, %s%s, %s, delay %.0f ms, loss %.2f, wrist %s\n", o->seed,
                 o->lockstep ? "lock-stepped" : "real time", o->no_fixtures ? ", no fixtures" : "", o->scheme.c_str(),
                 o->delay_ms, o->loss,
                 sim::wrist_compensated(c) ? "compensated"
                 : sim::wrist_tared(c)     ? "tared"
                                           : "untared");
    c.progress = [](const std::string& m) { std::fprintf(stderr, "teleop: %s\n", m.c_str()); };
    std::unique_ptr<drivers::ForceDimensionMaster> device;  // outlives the session: zero force when it ends
    if (real_master) {
      // Ctrl-C ends the session with its outputs; the driver's own handler, installed after this
      // one, zeroes the device's force first.
      g_stop_requested = false;
      std::signal(SIGINT, on_stop_signal);
      std::signal(SIGTERM, on_stop_signal);
      c.stop_requested = &g_stop_requested;
      drivers::ForceDimensionConfig fd;
      fd.library = o->master_library;
      device = std::make_unique<drivers::ForceDimensionMaster>(fd);
      c.master_device = device.get();
      c.master_name = "force-dimension";
      c.view = true;
    }
    const sim::TrialSummary s = sim::run_trial(c);
    print_summary(s, o->out);
    return 0;
  };
}

}  // namespace vfix::tools
