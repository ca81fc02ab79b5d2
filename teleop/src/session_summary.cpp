#include "vfix/teleop/session_summary.hpp"

#include "vfix/core/write_file.hpp"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace vfix::teleop {

bool passive(const SessionRecord& r) noexcept { return r.log.max_net_J <= r.initial_tanks_J + 1e-9; }

void add_session_figures(nlohmann::ordered_json& j, const SessionRecord& r) {
  j["tank_master_min_J"] = r.log.tank_master_min_J;
  j["tank_slave_min_J"] = r.log.tank_slave_min_J;
  j["tank_H_min_J"] = r.tank_H_min_J;
  j["tank_overdrawn_cycles"] = {{"master", r.stats.tank_overdrawn_cycles}, {"slave", r.slave.overdrawn_cycles()}};
  j["energy"] = {{"initial_tanks_J", r.initial_tanks_J},
                 {"delivered_to_operator_J", r.log.delivered_J},
                 {"absorbed_from_operator_J", r.log.absorbed_J},
                 {"max_net_to_operator_J", r.log.max_net_J},
                 {"passive", passive(r)},
                 {"master_tank_delivered_J", r.stats.delivered_J},
                 {"master_tank_absorbed_J", r.stats.absorbed_J},
                 {"master_low_tank_damped_J", r.stats.damped_J},
                 {"slave_tank_delivered_J", r.slave.tank().delivered_J()},
                 {"slave_tank_absorbed_J", r.slave.tank().absorbed_J()},
                 {"slave_tank_dissipated_J", r.slave.tank().dissipated_J()},
                 {"channel_sent_J", r.channel.sent_energy_J()},
                 {"channel_received_J", r.channel.received_energy_J()}};
  j["max_F_vf_holding_N"] = r.log.max_F_vf_holding_N;
  j["median_F_ext_holding_N"] = r.log.median_F_ext_holding_N;
  j["deadline_overruns"] = r.stats.loop.overruns;
  j["nonfinite_commands"] = r.stats.nonfinite_commands;
  j["implausible_commands"] = r.stats.implausible_commands;
  j["stale_slave_cycles"] = r.stats.slave_stale_cycles;
  const LoopStats& l = r.stats.loop;
  j["loop"] = {{"realtime_granted", l.realtime_granted},
               {"warning", l.warning},
               {"cycles", l.cycles},
               {"overruns", l.overruns},
               {"lateness_p50_s", l.lateness_p50_s},
               {"lateness_p99_s", l.lateness_p99_s},
               {"lateness_p999_s", l.lateness_p999_s},
               {"lateness_max_s", l.lateness_max_s},
               {"body_p50_s", l.body_p50_s},
               {"body_p99_s", l.body_p99_s},
               {"body_p999_s", l.body_p999_s},
               {"body_max_s", l.body_max_s}};
  if (r.logger) j["log"] = {{"rows_written", r.logger->written()}, {"rows_dropped", r.logger->dropped()}};
}

void write_summary_json(const nlohmann::ordered_json& summary, const std::string& path) {
  core::write_file_whole(path, summary.dump(2) + "\n");
}

}  // namespace vfix::teleop
