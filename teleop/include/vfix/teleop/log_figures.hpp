#pragma once
// The figures a session's summary takes from its log, computed from the logged forces and
// positions (not from the tanks' own books): the energy delivered to the operator,
// sum F_cmd(k-1) . (p_master(k) - p_master(k-1)), its largest running net, and the forces while holding.

#include <vector>

#include "vfix/teleop/log_ring.hpp"
#include "vfix/teleop/session.hpp"
#include "vfix/teleop/transparency.hpp"

namespace vfix::teleop {

struct LogFigures {
  double delivered_J = 0;         ///< Sum of the positive per-cycle works.
  double absorbed_J = 0;          ///< Minus the sum of the negative ones.
  double max_net_J = 0;           ///< Largest running sum: passive if it never exceeds the initial tanks.
  double max_F_vf_holding_N = 0;  ///< While the phase is holding.
  double median_F_ext_holding_N = 0;
  double tank_master_min_J = 0, tank_slave_min_J = 0;  ///< Over the log (0 for an empty log).
  double duration_s = 0;                               ///< Time of the last record.
};

LogFigures log_figures(const std::vector<LogRecord>& records);

/// The log record of a cycle as the loop saw and commanded it: its state, the force applied to
/// the master, the transparency layer's terms and both tanks. Real-time safe.
LogRecord log_record(const LoopState& state, const Eigen::Vector3d& F_cmd_N, const TransparencyLayer& transparency,
                     double tank_master_J, double tank_slave_J) noexcept;

/// The median of a sample (0 for none).
double median(std::vector<double> values);

}  // namespace vfix::teleop
