#include "vfix/teleop/bilateral_channel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vfix/core/low_pass.hpp"

namespace vfix::teleop {

void SlaveSideConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("slave side: " + m); };
  if (!std::isfinite(stiffness_N_m) || !(stiffness_N_m > 0)) fail("stiffness_N_m must be finite and > 0");
  if (!std::isfinite(credited_damping_Ns_m) || !(credited_damping_Ns_m >= 0))
    fail("credited_damping_Ns_m must be finite and >= 0");
  if (!std::isfinite(dt_s) || !(dt_s > 0)) fail("dt_s must be finite and > 0");
  if (!std::isfinite(wrist_load_mass_kg) || !(wrist_load_mass_kg >= 0))
    fail("wrist_load_mass_kg must be finite and >= 0 (0: no inertia taken off the wrist force)");
  if (!std::isfinite(wrist_filter_hz) || !(wrist_filter_hz > 0)) fail("wrist_filter_hz must be finite and > 0");
  tank.validate();
}

SlaveSide::SlaveSide(devices::SlaveRobot& arm, const SlaveSideConfig& config)
    : arm_(arm), config_(config), tank_(config.tank) {
  config_.validate();
}

namespace {

// The largest share s in [0, 1] of the set-point move whose cost a s + b s^2 (b >= 0) the budget
// covers; a move that relaxes the spring (a < 0) goes at least to where its cost is least.
double affordable_share(double a, double b, double budget) noexcept {
  if (a + b <= budget) return 1.0;
  if (b <= 0) return a > 0 ? std::clamp(budget / a, 0.0, 1.0) : 1.0;
  const double root = (-a + std::sqrt(std::max(0.0, a * a + 4 * b * budget))) / (2 * b);
  return std::clamp(std::max(root, -a / (2 * b)), 0.0, 1.0);
}

}  // namespace

SlaveStateMessage SlaveSide::cycle(const SlaveCommandMessage* arrived) noexcept {
  SlaveStateMessage out;
  out.state = arm_.read();
  const Eigen::Vector3d x = out.state.T_base_tool.translation();
  // Outside command mode (FRI monitor mode) the arm holds still under the robot's own controller:
  // nothing of it is booked, and the set-point starts again at the arm when it follows again.
  const bool valid = out.state.valid && out.state.following && x.allFinite();
  const double K = config_.stiffness_N_m, D = config_.credited_damping_Ns_m, T = config_.dt_s;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // over the cycle that just ended
  if (valid && has_last_) {
    // The arm samples on its own clock, so the time since the last state is a whole number of its
    // cycles (a state that missed one spans two).
    const Eigen::Vector3d dx = x - last_x_;
    const double elapsed = out.state.stamp_s - last_stamp_s_;
    const double cycles = elapsed > 0 ? std::max(1.0, std::round(elapsed / T)) : 1.0;
    v = dx / (cycles * T);
    // What the sampled controller did over the cycle beyond the spring's energy, which the
    // set-point moves already paid: its spring, held at the cycle's first position, did
    // K |dx|^2 / 2 more work than the spring's energy fell; its damper, on the velocity it had
    // measured, took D v_last . dx.
    const double to_arm = 0.5 * K * dx.squaredNorm() / cycles - (has_velocity_ ? D * v_last_.dot(dx) : 0.0);
    if (to_arm > reserved_J_ + 1e-12) ++overdrawn_cycles_;
    tank_.book(to_arm);
    if (has_velocity_) {
      const double span = cycles * T;
      a_filtered_ += core::LowPass(config_.wrist_filter_hz, span).alpha * ((v - v_last_) / span - a_filtered_);
    }
  } else {
    a_filtered_.setZero();
  }
  if (config_.wrist_load_mass_kg > 0) out.state.F_ext_base_N += config_.wrist_load_mass_kg * a_filtered_;
  if (arrived) {
    tank_.receive(from_master_.receive(arrived->energy));
    if (arrived->has_command && arrived->T_base_tool_desired.matrix().allFinite()) {
      desired_ = arrived->T_base_tool_desired;
      has_desired_ = true;
    }
  }
  if (!valid) has_setpoint_ = false;
  // The most the next cycle's motion can cost, if the arm's displacement changes by at most e.
  const double e = config_.tank.max_acceleration_m_s2 * T * T, d = (valid ? v.norm() : 0.0) * T;
  reserved_J_ = 0.5 * K * (d + e) * (d + e) + (valid && has_last_ ? std::max(0.0, D * d * (e - d) / T) : 0.0);
  if (valid && has_desired_) {
    // The arm holds its own position until the first command (and after a gap): the spring
    // starts relaxed, so no energy is stored in it that the tank did not pay.
    if (!has_setpoint_) {
      setpoint_ = x;
      has_setpoint_ = true;
    }
    const Eigen::Vector3d move = desired_.translation() - setpoint_;
    const double a = K * (setpoint_ - x).dot(move), b = 0.5 * K * move.squaredNorm();
    const double share = affordable_share(a, b, std::max(0.0, tank_.available_J() - reserved_J_));
    if (share < 1.0) ++limited_cycles_;
    tank_.book(a * share + b * share * share);
    setpoint_ += share * move;
    spring_J_ = 0.5 * K * (setpoint_ - x).squaredNorm();
    Eigen::Isometry3d command = desired_;
    command.translation() = setpoint_;
    arm_.command(command);
  }
  has_velocity_ = valid && has_last_;
  v_last_ = v;
  if (valid) {
    last_x_ = x;
    last_stamp_s_ = out.state.stamp_s;
  }
  has_last_ = valid;
  const double grant =
      tank_.send_to(from_master_.peer_requested_J(), from_master_.peer_level_J(), from_master_.peer_credited_J());
  out.energy = to_master_.send(grant, tank_.requested_total_J(), tank_.level_J(), tank_.credited_total_J());
  return out;
}

InProcessChannel::InProcessChannel(SlaveSide& slave, int delay_cycles, double loss, std::uint32_t seed)
    : slave_(slave), to_slave_(delay_cycles, loss, seed), to_master_(delay_cycles, loss, seed + 7919) {}

void InProcessChannel::cycle() noexcept {
  // Every message repeats the latest command (as FRI's command packets do) and carries the
  // master tank's energy sent so far.
  outgoing_.energy = master_sender_.send(pending_energy_J_, master_requested_J_, master_level_J_, master_credited_J_);
  pending_energy_J_ = 0;
  const std::optional<SlaveCommandMessage> at_slave = to_slave_.cycle(outgoing_);
  const double credited_at_slave_before = slave_.credited_energy_J();
  const SlaveStateMessage reply = slave_.cycle(at_slave ? &*at_slave : nullptr);
  received_J_ += slave_.credited_energy_J() - credited_at_slave_before;
  const std::optional<SlaveStateMessage> at_master = to_master_.cycle(reply);
  if (at_master) {
    latest_state_ = at_master->state;
    const double credit = from_slave_.receive(at_master->energy);
    arrived_energy_J_ += credit;
    received_J_ += credit;
  }
}

}  // namespace vfix::teleop
