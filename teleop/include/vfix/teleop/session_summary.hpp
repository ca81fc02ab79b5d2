#pragma once
// summary.json of a session, simulated or live: the figures of the loop and its passivity layer
// that both report in the same keys (energy, tanks, safety counters, loop timing), to which each
// session adds its own (the trial's outcome; the devices' link figures). Never called from the
// 1 kHz loop.

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "vfix/teleop/bilateral_channel.hpp"
#include "vfix/teleop/log_figures.hpp"
#include "vfix/teleop/log_ring.hpp"
#include "vfix/teleop/session.hpp"

namespace vfix::teleop {

/// What the loop's side of a finished session hands the summary.
struct SessionRecord {
  const SessionStats& stats;
  const LogFigures& log;
  const SlaveSide& slave;
  const InProcessChannel& channel;
  double initial_tanks_J = 0;         ///< Both tanks' initial levels together.
  double tank_H_min_J = 0;            ///< The tanks' lower bound.
  const CsvLogger* logger = nullptr;  ///< log.csv's writer, for its row counts (none: not reported).
};

/// True when the net energy delivered to the operator, from the log, never exceeded the initial
/// budget of both tanks.
bool passive(const SessionRecord& r) noexcept;

/// Adds the shared keys to `summary`: tank_master_min_J, tank_slave_min_J, tank_H_min_J,
/// tank_overdrawn_cycles, energy {initial_tanks_J, delivered_to_operator_J,
/// absorbed_from_operator_J, max_net_to_operator_J, passive, master_/slave_tank_*,
/// channel_sent_J, channel_received_J}, max_F_vf_holding_N, median_F_ext_holding_N,
/// deadline_overruns, nonfinite_commands, implausible_commands, stale_slave_cycles, loop {...},
/// log {rows_written, rows_dropped}.
void add_session_figures(nlohmann::ordered_json& summary, const SessionRecord& r);

/// Writes `summary` to `path` whole: to a temporary name beside it, then renamed. Throws
/// std::runtime_error naming the file when it cannot be written.
void write_summary_json(const nlohmann::ordered_json& summary, const std::string& path);

}  // namespace vfix::teleop
