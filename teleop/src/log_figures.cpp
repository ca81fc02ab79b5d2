#include "vfix/teleop/log_figures.hpp"

#include <Eigen/Core>
#include <algorithm>

namespace vfix::teleop {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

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
  return r;
}

LogFigures log_figures(const std::vector<LogRecord>& records) {
  LogFigures f;
  if (records.empty()) return f;
  f.tank_master_min_J = records.front().master_tank_J;
  f.tank_slave_min_J = records.front().slave_tank_J;
  f.duration_s = records.back().t_s;
  std::vector<double> ext_holding;
  double running = 0;
  for (std::size_t k = 0; k < records.size(); ++k) {
    const LogRecord& b = records[k];
    f.tank_master_min_J = std::min(f.tank_master_min_J, b.master_tank_J);
    f.tank_slave_min_J = std::min(f.tank_slave_min_J, b.slave_tank_J);
    if (k == 0) continue;
    const LogRecord& a = records[k - 1];
    double work = 0;
    for (int i = 0; i < 3; ++i) work += a.F_cmd_master_N[i] * (b.master_p_m[i] - a.master_p_m[i]);
    if (work > 0)
      f.delivered_J += work;
    else
      f.absorbed_J -= work;
    running += work;
    f.max_net_J = std::max(f.max_net_J, running);
    if (b.held_part != LogRecord::kFree) {
      f.max_F_vf_holding_N = std::max(f.max_F_vf_holding_N, Eigen::Map<const Eigen::Vector3d>(b.F_vf_master_N).norm());
      ext_holding.push_back(Eigen::Map<const Eigen::Vector3d>(b.F_ext_base_N).norm());
    }
  }
  f.median_F_ext_holding_N = median(ext_holding);
  return f;
}

}  // namespace vfix::teleop
