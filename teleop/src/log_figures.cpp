#include "vfix/teleop/log_figures.hpp"

#include <Eigen/Core>
#include <algorithm>

namespace vfix::teleop {

LogRecord log_record(const LoopState& s, const Eigen::Vector3d& F_cmd, const TransparencyLayer& transparency,
                     double tank_master_J, double tank_slave_J) noexcept {
  LogRecord r;
  r.t_s = s.t_s;
  r.held_part = s.phase.phase == constraints::TaskState::Phase::kHolding ? s.phase.held_track_id : LogRecord::kFree;
  const Eigen::Vector3d x_s = s.slave.T_base_tool.translation();
  for (int k = 0; k < 3; ++k) {
    r.master_p_m[k] = s.master.p_master_handle_m[k];
    r.master_v_m_s[k] = s.master.v_master_handle_m_s[k];
    r.slave_p_base_m[k] = x_s[k];
    r.F_vf_master_N[k] = transparency.guidance_master_N()[k];
    r.F_fb_master_N[k] = transparency.feedback_master_N()[k];
    r.F_cmd_master_N[k] = F_cmd[k];
    r.F_ext_base_N[k] = s.slave.F_ext_base_N[k];
  }
  r.master_tank_J = tank_master_J;
  r.slave_tank_J = tank_slave_J;
  r.gripper_closure = s.master.gripper_closure;
  r.slave_age_s = std::min(s.slave_age_s, 1e9);
  r.slave_fresh = s.slave_fresh;
  r.master_valid = s.master.valid;
  r.guidance_weight = s.guidance_weight;
  r.fixtures_age_s = std::min(s.fixtures_age_s, 1e9);
  return r;
}

LogFigures log_figures(const std::vector<LogRecord>& records) {
  LogFiguresAccumulator accumulator;
  for (const LogRecord& r : records) accumulator.add(r);
  return accumulator.figures();
}

}  // namespace vfix::teleop
