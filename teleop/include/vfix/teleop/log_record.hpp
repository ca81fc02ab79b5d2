#pragma once
// One cycle of the session log, and the figures a session's summary takes from its log.

#include <vector>

namespace vfix::teleop {

/// One cycle of the session log, SI units (the columns of DIR/log.csv).
struct LogRecord {
  double t_s = 0;
  static constexpr int kFree = -1;
  int held_part = kFree;  ///< kFree: phase free; TaskState::kUnseenPart: holding:unseen; otherwise holding:<id>
  double master_p_m[3] = {0, 0, 0};      ///< Handle position, master frame.
  double master_v_m_s[3] = {0, 0, 0};    ///< Handle velocity, master frame.
  double slave_p_base_m[3] = {0, 0, 0};  ///< Tool position, base frame.
  double F_vf_master_N[3] = {0, 0, 0}, F_fb_master_N[3] = {0, 0, 0}, F_cmd_master_N[3] = {0, 0, 0};
  double F_ext_base_N[3] = {0, 0, 0};  ///< The wrist's (untared) force, base frame.
  double master_tank_J = 0, slave_tank_J = 0, gripper_closure = 0;
  double slave_age_s = 0;      ///< Since the slave's state last changed.
  bool slave_fresh = false;    ///< Valid, following and younger than the slave timeout.
  bool master_valid = false;   ///< The master's state was valid.
  double guidance_weight = 0;  ///< 1 with fresh fixtures, fading to 0 when perception stops.
  double fixtures_age_s = 0;   ///< Since the last new FixtureSet.
};

/// The figures a session's summary takes from its log, computed from the logged forces and
/// positions (not from the tanks' own books): the energy delivered to the operator,
/// sum F_cmd(k-1) . (p_master(k) - p_master(k-1)), its largest running net, and the forces while holding.
struct LogFigures {
  double delivered_J = 0;         ///< Sum of the positive per-cycle works.
  double absorbed_J = 0;          ///< Minus the sum of the negative ones.
  double max_net_J = 0;           ///< Largest running sum: passive if it never exceeds the initial tanks.
  double max_F_vf_holding_N = 0;  ///< While the phase is holding.
  double median_F_ext_holding_N = 0;
  double tank_master_min_J = 0, tank_slave_min_J = 0;  ///< Over the log (0 for an empty log).
  double duration_s = 0;                               ///< Time of the last record.
};

/// LogFigures over records added one at a time (in log order), in memory that grows only with
/// the holding phase's samples (for the median).
class LogFiguresAccumulator {
 public:
  void add(const LogRecord& record);
  LogFigures figures() const;

 private:
  LogFigures f_;
  LogRecord previous_;
  bool any_ = false;
  double running_J_ = 0;
  std::vector<double> ext_holding_N_;
};

/// The median of a sample (0 for none).
double median(std::vector<double> values);

}  // namespace vfix::teleop
