#include "vfix/teleop/log_record.hpp"

#include <Eigen/Core>
#include <algorithm>

namespace vfix::teleop {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void LogFiguresAccumulator::add(const LogRecord& b) {
  if (!any_) {
    f_.tank_master_min_J = b.master_tank_J;
    f_.tank_slave_min_J = b.slave_tank_J;
  }
  f_.tank_master_min_J = std::min(f_.tank_master_min_J, b.master_tank_J);
  f_.tank_slave_min_J = std::min(f_.tank_slave_min_J, b.slave_tank_J);
  f_.duration_s = b.t_s;
  if (any_) {
    const LogRecord& a = previous_;
    double work = 0;
    for (int i = 0; i < 3; ++i) work += a.F_cmd_master_N[i] * (b.master_p_m[i] - a.master_p_m[i]);
    if (work > 0)
      f_.delivered_J += work;
    else
      f_.absorbed_J -= work;
    running_J_ += work;
    f_.max_net_J = std::max(f_.max_net_J, running_J_);
    if (b.held_part != LogRecord::kFree) {
      f_.max_F_vf_holding_N =
          std::max(f_.max_F_vf_holding_N, Eigen::Map<const Eigen::Vector3d>(b.F_vf_master_N).norm());
      ext_holding_N_.push_back(Eigen::Map<const Eigen::Vector3d>(b.F_ext_base_N).norm());
    }
  }
  previous_ = b;
  any_ = true;
}

LogFigures LogFiguresAccumulator::figures() const {
  LogFigures f = f_;
  f.median_F_ext_holding_N = median(ext_holding_N_);
  return f;
}

}  // namespace vfix::teleop
