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
    tank_.receive(from_master_.receive(arrived->energy));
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
  out.energy =
      to_master_.send(tank_.send_to(master_level_J_, from_master_.peer_requested_J()), tank_.requested_total_J());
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
  // master tank's energy sent so far.
  outgoing_.energy = master_sender_.send(pending_energy_J_, master_requested_J_);
  pending_energy_J_ = 0;
  const std::optional<SlaveCommandMessage> at_slave = to_slave_.cycle(outgoing_);
  const double credited_at_slave_before = slave_.credited_energy_J();
  const SlaveStateMessage reply = slave_.cycle(at_slave ? &*at_slave : nullptr);
  received_J_ += slave_.credited_energy_J() - credited_at_slave_before;
  const std::optional<SlaveStateMessage> at_master = to_master_.cycle(reply);
  if (at_master) {
    latest_state_ = at_master->state;
    slave_level_J_ = at_master->level_J;
    const double credit = from_slave_.receive(at_master->energy);
    arrived_energy_J_ += credit;
    received_J_ += credit;
  }
}

}  // namespace vfix::teleop
