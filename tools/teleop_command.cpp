// vfix teleop: the teleoperation session. Today the simulated one (--sim): the paper's bolt
// pick-and-place in MuJoCo, single trials or a seeded series with and without fixtures.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/live/live_session.hpp"
#include "vfix/sim/experiment.hpp"

namespace vfix::tools {

namespace {

struct Options {
  bool sim = false, lockstep = false, no_fixtures = false, no_plots = false, quiet = false;
  std::string scenario = "pick-and-place", out, task = VFIX_SOURCE_DIR "/data/tasks/pick_and_place.yaml";
  std::string operator_trajectory, scheme = "position-force", config, transfer = "threshold";
  double duration_s = -1;
  unsigned seed = 1;
  int trials = 0;
  double low_tank_damping_Ns_m = 0;
  double delay_ms = 0, loss = 0, camera_hz = 30, max_duration_s = 40, force_scale = 1.0, position_scale = 4.5;
};

sim::ExperimentConfig experiment(const Options& o, unsigned seed, bool fixtures, const std::string& out) {
  sim::ExperimentConfig c;
  c.seed = seed;
  c.lockstep = o.lockstep;
  c.delay_s = o.delay_ms / 1000.0;
  c.loss = o.loss;
  c.fixtures = fixtures;
  c.transparency.scheme = teleop::parse_bilateral_scheme(o.scheme);
  c.transparency.force_scale = o.force_scale;
  c.transfer = teleop::parse_energy_transfer(o.transfer);
  c.low_tank_damping_Ns_m = o.low_tank_damping_Ns_m;
  c.position_scale = o.position_scale;
  c.max_duration_s = o.max_duration_s;
  c.camera_hz = o.camera_hz;
  c.task_path = o.task;
  c.operator_trajectory = o.operator_trajectory;
  c.out_dir = out;
  c.write_plots = !o.no_plots;
  return c;
}

void print_summary(const sim::TrialSummary& s, const std::string& out) {
  std::printf("success: %s (bolt %d%s)\n", s.success ? "yes" : "no", s.target_bolt, s.fixtures ? "" : ", no fixtures");
  std::printf("grasp_time_s: %.2f\nplace_time_s: %.2f\nduration_s: %.2f\npath_length_m: %.3f\n", s.grasp_time_s,
              s.place_time_s, s.duration_s, s.path_length_m);
  std::printf("closest_other_bolt_m: %.4f\n", s.closest_other_bolt_m);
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
  std::printf("overruns: %ld\nperception: %ld frames, %.1f ms median (render %.1f ms)\n", s.overruns,
              s.perception_frames, s.perception_ms_median, s.render_ms_median);
  if (s.nonfinite_commands > 0 || s.implausible_commands > 0)
    std::fprintf(stderr,
                 "error: the controller asked for a non-finite force in %ld cycles and an implausibly large one in %ld "
                 "(zeroed)\n",
                 s.nonfinite_commands, s.implausible_commands);
  std::printf("outputs: %s/log.csv, fixtures.csv, summary.json; plots in %s/plots/\n", out.c_str(), out.c_str());
}

int run_trials(const Options& o) {
  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  const std::string table_path = (fs::path(o.out) / "trials.csv").string();
  // Rewritten whole after every trial: a reader (or a crash) never sees half a row.
  std::ostringstream table;
  table.precision(9);
  table << "seed,fixtures,success,target_bolt,grasp_time_s,place_time_s,duration_s,path_length_m,closest_other_bolt_m,"
           "roles_free_ok,roles_holding_ok,max_F_vf_holding_N,median_F_ext_holding_N,vf_to_ext_ratio,tank_master_min_J,"
           "tank_slave_min_J,max_net_to_operator_J,initial_tanks_J,passive,overruns\n";
  struct Totals {
    int n = 0, success = 0, roles = 0, passive = 0;
    double time = 0, path = 0, closest = 0, max_ratio = 0, tank_min = 1e9;
  } with, without;
  std::printf("%5s %4s %7s %6s %7s %7s %8s %6s %6s %7s %8s\n", "seed", "vf", "success", "bolt", "place_s", "path_m",
              "closest", "roles", "ratio", "tank_J", "passive");
  for (int i = 0; i < o.trials; ++i) {
    const unsigned seed = o.seed + static_cast<unsigned>(i);
    for (const bool fixtures : {true, false}) {
      const std::string dir =
          (fs::path(o.out) / ("seed" + std::to_string(seed) + (fixtures ? "_vf" : "_novf"))).string();
      const sim::TrialSummary s = sim::run_trial(experiment(o, seed, fixtures, dir));
      Totals& t = fixtures ? with : without;
      ++t.n;
      t.success += s.success;
      t.roles += s.roles_free_ok && s.roles_holding_ok;
      t.passive += s.passive;
      t.time += s.place_time_s;
      t.path += s.path_length_m;
      t.closest += s.closest_other_bolt_m;
      t.max_ratio = std::max(t.max_ratio, s.vf_ext_ratio);
      t.tank_min = std::min({t.tank_min, s.tank_master_min_J, s.tank_slave_min_J});
      std::printf("%5u %4s %7s %6d %7.2f %7.3f %8.4f %6s %6.3f %7.3f %8s\n", seed, fixtures ? "yes" : "no",
                  s.success ? "yes" : "NO", s.target_bolt, s.place_time_s, s.path_length_m, s.closest_other_bolt_m,
                  !fixtures                                 ? "-"
                  : (s.roles_free_ok && s.roles_holding_ok) ? "ok"
                                                            : "WRONG",
                  s.vf_ext_ratio, std::min(s.tank_master_min_J, s.tank_slave_min_J), s.passive ? "yes" : "NO");
      std::fflush(stdout);
      table << seed << "," << fixtures << "," << s.success << "," << s.target_bolt << "," << s.grasp_time_s << ","
            << s.place_time_s << "," << s.duration_s << "," << s.path_length_m << "," << s.closest_other_bolt_m << ","
            << s.roles_free_ok << "," << s.roles_holding_ok << "," << s.max_F_vf_holding_N << ","
            << s.median_F_ext_holding_N << "," << s.vf_ext_ratio << "," << s.tank_master_min_J << ","
            << s.tank_slave_min_J << "," << s.max_net_to_operator_J << "," << s.initial_tanks_J << "," << s.passive
            << "," << s.overruns << "\n";
      core::write_file_whole(table_path, table.str());
    }
  }
  for (const auto* t : {&with, &without}) {
    const double n = std::max(1, t->n);
    std::printf(
        "%s fixtures: success %d/%d (%.0f %%), mean place time %.2f s, mean path %.3f m, mean closest approach "
        "%.4f m, passive %d/%d, lowest tank %.3f J\n",
        t == &with ? "with" : "without", t->success, t->n, 100.0 * t->success / n, t->time / n, t->path / n,
        t->closest / n, t->passive, t->n, t->tank_min);
  }
  std::printf("with fixtures: roles right in %d/%d trials; largest max|F_vf| / median|F_ext| while holding %.3f\n",
              with.roles, with.n, with.max_ratio);
  std::printf("table: %s\n", table_path.c_str());
  return with.success == with.n && without.passive == without.n && with.passive == with.n ? 0 : 2;
}

}  // namespace

std::function<int()> add_teleop_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("teleop", "Run a teleoperation session (--sim: the simulated pick-and-place)");
  cmd->footer(
      "The simulated session: a seeded MuJoCo table scene, the slave tool under Cartesian impedance, a\n"
      "scripted operator on a simulated Omega 7 who picks a random bolt and puts it into the fixture's hole;\n"
      "perception runs on the rendered eye-in-hand images and the fixtures follow on-line. Writes DIR/log.csv\n"
      "(1 kHz), DIR/fixtures.csv, DIR/summary.json and DIR/plots/*.png. With --trials N: N seeds from --seed,\n"
      "each with and without fixtures, one folder per trial, a table on stdout and DIR/trials.csv; exit status\n"
      "2 when a trial with fixtures failed or a trial was not passive.");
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
  cmd->add_option("--task", o->task, "Task file")->capture_default_str()->check(CLI::ExistingFile);
  cmd->add_option("--operator-trajectory", o->operator_trajectory,
                  "CSV t,x,y,z,gripper replacing the scripted operator")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scheme", o->scheme, "Bilateral scheme")
      ->capture_default_str()
      ->check(CLI::IsMember({"position-force", "position-position"}));
  cmd->add_option("--transfer", o->transfer,
                  "Tank energy transfer: threshold (beta of the level above 0.5 J, both ways), level-aware, or "
                  "request (a side asks for what it lacks below H_desired)")
      ->capture_default_str()
      ->check(CLI::IsMember({"threshold", "level-aware", "request"}));
  cmd->add_option("--low-tank-damping", o->low_tank_damping_Ns_m,
                  "A handle damper [Ns/m] blended in as the master tank falls below H_desired (0: off)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 200.0));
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
    if (o->trials > 0) return run_trials(*o);
    std::fprintf(stderr, "teleop: seed %u, %s%s, %s, delay %.0f ms, loss %.2f\n", o->seed,
                 o->lockstep ? "lock-stepped" : "real time", o->no_fixtures ? ", no fixtures" : "", o->scheme.c_str(),
                 o->delay_ms, o->loss);
    sim::ExperimentConfig c = experiment(*o, o->seed, !o->no_fixtures, o->out);
    c.progress = [](const std::string& m) { std::fprintf(stderr, "teleop: %s\n", m.c_str()); };
    const sim::TrialSummary s = sim::run_trial(c);
    print_summary(s, o->out);
    return 0;
  };
}

}  // namespace vfix::tools
