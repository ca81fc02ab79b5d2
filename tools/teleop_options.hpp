#pragma once
// The options of `vfix teleop` and what they make of a simulated trial, shared by the single
// trial, the paired batch (--trials) and the delay curves (--delay-curve).

#include <map>
#include <string>
#include <vector>

#include "vfix/sim/experiment.hpp"
#include "vfix/sim/human_operator.hpp"

namespace vfix::tools {

struct TeleopOptions {
  bool sim = false, lockstep = false, no_fixtures = false, no_plots = false, quiet = false;
  std::string scenario = "pick-and-place", out, task = VFIX_SOURCE_DIR "/data/tasks/pick_and_place.yaml";
  std::string operator_trajectory, scheme = "position-force", config, transfer = "request";
  std::string operator_model = "human";
  bool ros = false;
  std::string master = "sim", master_library = "libdhd.so";  ///< --master, --library.
  bool view = false;                                         ///< --view (on with a real master).
  std::string perception = "own", parts_topic = sim::RosConfig{}.parts_topic, base_frame = sim::RosConfig{}.base_frame;
  double ros_wait_s = sim::RosConfig{}.wait_s;
  double trust = sim::HumanOperatorConfig{}.trust;
  double depth_bias_mm = 1e3 * sim::EyesConfig{}.depth_bias_sd_m;
  double duration_s = -1;
  unsigned seed = 1;
  int trials = 0;
  double low_tank_damping_Ns_m = sim::ExperimentConfig{}.low_tank_damping_Ns_m;
  double downhill_gap_J = sim::ExperimentConfig{}.downhill_gap_J;
  double display_reserve_J = sim::ExperimentConfig{}.display_reserve_J;
  std::string wrist = "auto";  ///< --wrist: auto, tared, untared or compensated (sim::WristTare).
  double delay_ms = 0, loss = 0, camera_hz = 30, max_duration_s = 40, force_scale = 1.0, position_scale = 4.5;
  std::vector<double> curve_delays_ms;            ///< --delay-curve: one-way delays [ms].
  std::vector<double> curve_losses = {0.0, 0.1};  ///< --losses: packet loss each way.
  bool curve_report_only = false;                 ///< --report-only: the trials that have run, none run.
  std::vector<double> sweep_depth_bias_mm;        ///< --sweep-depth-bias-mm: the human operator's depth error SDs.
  std::vector<double> sweep_trust;                ///< --sweep-trust: its trust in guidance.
  std::string without_from;                       ///< --without-from: a batch whose trials without fixtures to reuse.
  std::string against;                            ///< --against: a batch of another design to compare with.
};

inline sim::ExperimentConfig experiment(const TeleopOptions& o, unsigned seed, bool fixtures, const std::string& out) {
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
  c.downhill_gap_J = o.downhill_gap_J;
  c.display_reserve_J = o.display_reserve_J;
  c.wrist = sim::parse_wrist_tare(o.wrist);
  c.position_scale = o.position_scale;
  c.max_duration_s = o.max_duration_s;
  c.camera_hz = o.camera_hz;
  c.task_path = o.task;
  c.operator_trajectory = o.operator_trajectory;
  c.operator_model = o.operator_model;
  c.human.trust = o.trust;
  c.human.eyes.depth_bias_sd_m = o.depth_bias_mm / 1000.0;
  c.out_dir = out;
  c.write_plots = !o.no_plots;
  c.ros.enabled = o.ros;
  c.ros.parts_from_topic = o.perception == "ros";
  c.ros.parts_topic = o.parts_topic;
  c.ros.base_frame = o.base_frame;
  c.ros.wait_s = o.ros_wait_s;
  c.view = o.view;
  return c;
}

/// A row of a batch's DIR/trials.csv: column name to cell.
using TrialRow = std::map<std::string, std::string>;
/// trials.csv's columns, in order.
extern const std::vector<std::string> kTrialColumns;
/// The rows of DIR/trials.csv (none when the file does not exist). Throws std::runtime_error
/// naming the file and line when its header is not this version's or a row has the wrong count.
std::vector<TrialRow> read_finished_trials(const std::string& path);
/// The cell as a number; NaN when it is not one.
double number_in(const TrialRow& row, const std::string& column);

/// `--trials N`: the seeds with and without fixtures into o.out, resumable; prints the table and
/// the paired comparison. 0 when every trial with fixtures succeeded and every trial was passive, else 2.
int run_trials(const TeleopOptions& o);

/// What makes a batch's trials comparable: a resumed batch must have been started with the same.
std::string batch_description(const TeleopOptions& o);
/// Whether a folder's recorded description `was` fits this run's `now`: equal, or, for a
/// --report-only run (which only reads rows), equal but for the human model's revision (then a
/// note saying which revision the rows are from is printed).
bool batch_fits(const std::string& was, const std::string& now, bool report_only, const std::string& folder);

/// `--delay-curve`: the trials of --trials N seeds from --seed at each delay and loss; resumable.
int run_delay_curve(const TeleopOptions& o);

/// `--sweep-depth-bias-mm` / `--sweep-trust`: the paired batch (run_trials) in each cell of depth
/// error x trust, DIR/bias<B>mm_trust<T>/; DIR/sweep.csv and a table; resumable; --report-only runs nothing.
int run_operator_sweep(const TeleopOptions& o);

}  // namespace vfix::tools
