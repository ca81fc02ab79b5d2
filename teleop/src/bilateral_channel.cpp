#include "vfix/teleop/bilateral_channel.hpp"

namespace vfix::teleop {

SlaveSide::SlaveSide(devices::SlaveRobot& arm, const SlaveSideConfig& config)
    : arm_(arm), config_(config), tank_(config.tank), master_level_J_(config.tank.initial_J) {
  config_.tank.validate();
}

SlaveStateMessage SlaveSide::cycle(const SlaveCommandMessage* arrived) noexcept {
  SlaveStateMessage out;
  out.state = arm_.read();
  const Eigen::Vector3d x = out.state.T_base_tool.translation();
  if (out.state.valid) tank_.exchange(x);
  if (arrived) {
    tank_.receive(arrived->energy_J);
    master_level_J_ = arrived->level_J;
    if (arrived->has_command && arrived->T_base_tool_desired.matrix().allFinite()) {
      desired_ = arrived->T_base_tool_desired;
      has_desired_ = true;
    }
  }
  if (out.state.valid && has_desired_) {
    const Eigen::Vector3d v = has_last_ ? Eigen::Vector3d((x - last_x_) / config_.dt_s) : Eigen::Vector3d::Zero();
    const double K = config_.stiffness_N_m, D = config_.damping_Ns_m;
    // The spring is paid from the tank; the damper's dissipation fills it. The arm's own damper
    // always acts, so the set-point offsets whatever of it the tank did not allow: the arm then
    // applies K (x_cmd - x) - D v = the tank's applied force.
    const Eigen::Vector3d arm_damper = -D * v;
    tank_.limit(K * (desired_.translation() - x), arm_damper);
    Eigen::Isometry3d command = desired_;
    command.translation() = x + (tank_.applied_force() - arm_damper) / K;
    arm_.command(command);
  }
  if (out.state.valid) {
    last_x_ = x;
    has_last_ = true;
  }
  out.energy_J = tank_.send_to(master_level_J_);
  out.level_J = tank_.level_J();
  return out;
}

InProcessChannel::InProcessChannel(SlaveSide& slave, int delay_cycles, double loss, std::uint32_t seed)
    : slave_(slave),
      to_slave_(delay_cycles, loss, seed),
      to_master_(delay_cycles, loss, seed + 7919),
      slave_level_J_(slave.tank().level_J()) {
  outgoing_.level_J = slave_level_J_;  // until the session reports the master's (both start alike)
}

void InProcessChannel::cycle() noexcept {
  // Every message repeats the latest command (as FRI's command packets do) and carries the
  // energy sent since the last one.
  const std::optional<SlaveCommandMessage> at_slave = to_slave_.cycle(outgoing_);
  sent_J_ += outgoing_.energy_J;
  outgoing_.energy_J = 0;
  if (at_slave) received_J_ += at_slave->energy_J;
  const SlaveStateMessage reply = slave_.cycle(at_slave ? &*at_slave : nullptr);
  sent_J_ += reply.energy_J;
  const std::optional<SlaveStateMessage> at_master = to_master_.cycle(reply);
  if (at_master) {
    latest_state_ = at_master->state;
    slave_level_J_ = at_master->level_J;
    arrived_energy_J_ += at_master->energy_J;
    received_J_ += at_master->energy_J;
  }
}

}  // namespace vfix::teleop
