#pragma once
// A cycle's log record from the loop's state, and the log's figures (log_record.hpp) over a log
// held in memory.

#include <vector>

#include "vfix/teleop/log_record.hpp"
#include "vfix/teleop/session.hpp"
#include "vfix/teleop/transparency.hpp"

namespace vfix::teleop {

/// The figures of a whole log held in memory (LogFiguresAccumulator over every record).
LogFigures log_figures(const std::vector<LogRecord>& records);

/// The log record of a cycle as the loop saw and commanded it: its state, the force applied to
/// the master, the transparency layer's terms and both tanks. Real-time safe.
LogRecord log_record(const LoopState& state, const Eigen::Vector3d& F_cmd_N, const TransparencyLayer& transparency,
                     double tank_master_J, double tank_slave_J) noexcept;

}  // namespace vfix::teleop
