#include "vfix/teleop/session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace vfix::teleop {
namespace {
double monotonic_s() noexcept {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

Session::Session(devices::HapticDevice& master, devices::SlaveRobot& slave,
                 core::SnapshotChannel<constraints::FixtureSet>& fixtures, const SessionConfig& config,
                 EnergyLink* energy)
    : master_(master),
      slave_(slave),
      fixtures_(fixtures.subscribe()),
      config_(config),
      loop_(config.loop),
      energy_(energy) {
  config_.master_tank.validate();
  if (!(config_.low_tank_damping_Ns_m >= 0) || !std::isfinite(config_.low_tank_damping_Ns_m))
    throw std::invalid_argument("session: low_tank_damping_Ns_m must be finite and >= 0");
  if (!(config_.implausible_force_N > config_.master_tank.max_force_N))
    throw std::invalid_argument("session: implausible_force_N must exceed the master tank's max_force_N");
}

SessionStats Session::run(const Controller& controller, const World& world) {
  SessionStats stats;
  EnergyTank tank(config_.master_tank);
  constraints::TaskPhaseTracker phase(config_.capture_radius_m, config_.blend_time_s, config_.goal_attracts_held_end);
  stats.tank_min_J = tank_level_J_ = tank.level_J();
  double last_slave_stamp = -1, slave_changed_at = -1e9;
  std::uint64_t last_version = 0;
  double fixtures_changed_at = -1e9, previous_t_s = 0;
  stats.loop = loop_.run([&](std::int64_t cycle, double dt) {
    if (world && !world(cycle, dt)) return false;
    LoopState& s = state_;
    // Real time is measured, not counted: after an overrun the periods skipped still count
    // towards every timeout.
    if (config_.loop.lockstep) {
      s.t_s = static_cast<double>(cycle) * dt;
    } else {
      const double now = monotonic_s();
      if (cycle == 0) start_monotonic_s_ = now;
      s.t_s = now - start_monotonic_s_;
    }
    s.master = master_.read();
    s.slave = slave_.read();
    if (s.slave.valid && s.slave.stamp_s != last_slave_stamp) {
      last_slave_stamp = s.slave.stamp_s;
      slave_changed_at = s.t_s;
    }
    s.slave_age_s = s.t_s - slave_changed_at;
    s.slave_fresh = s.slave.valid && s.slave.following && s.slave_age_s <= config_.slave_timeout_s + 1e-9;

    const constraints::FixtureSet* fixtures = fixtures_->latest();
    if (fixtures && fixtures->version() != last_version) {
      last_version = fixtures->version();
      fixtures_changed_at = s.t_s;
    }
    const double age = s.t_s - fixtures_changed_at;
    s.fixtures_age_s = fixtures ? age : 1e9;
    const double weight =
        fixtures ? std::clamp(1.0 - (age - config_.fixture_timeout_s) / config_.fixture_fade_s, 0.0, 1.0) : 0.0;
    // Down as fast as the fade says, up no faster than the ramp: fixtures that come back after a
    // gap (perception restarted, a network link restored) do not step the force.
    // Measured time, as the fade's: cycles that catch up after an overrun come close together.
    const double elapsed_s = cycle == 0 ? dt : std::max(0.0, s.t_s - previous_t_s);
    previous_t_s = s.t_s;
    s.guidance_weight = weight < s.guidance_weight
                            ? weight
                            : std::min(weight, s.guidance_weight + elapsed_s / config_.fixture_ramp_in_s);
    const Eigen::Vector3d p_tool = s.slave.T_base_tool.translation();
    if (fixtures && s.slave_fresh) {
      phase.update(dt, s.master.gripper_closure >= config_.gripper_closed_above, s.slave.gripper_holds_object, p_tool,
                   *fixtures);
      s.F_vf_base_N = s.guidance_weight * phase.force(p_tool, *fixtures);
    } else {
      s.F_vf_base_N.setZero();
    }
    s.phase = phase.state();

    const LoopCommand cmd = controller(s, dt);
    Eigen::Vector3d F = cmd.F_master_N, F_damping = cmd.F_master_damping_N;
    if (!F.allFinite() || !F_damping.allFinite()) {
      F.setZero();
      F_damping.setZero();
      ++stats.nonfinite_commands;
    } else if (F.norm() > config_.implausible_force_N || F_damping.norm() > config_.implausible_force_N) {
      F.setZero();
      F_damping.setZero();
      ++stats.implausible_commands;
    }
    Eigen::Vector3d F_low_tank_damping = Eigen::Vector3d::Zero();  // dissipates, does not refill
    if (config_.low_tank_damping_Ns_m > 0) {
      const TankConfig& t = config_.master_tank;
      const double blend = std::clamp((t.request_below_J - tank.level_J()) / (t.request_below_J - t.min_J), 0.0, 1.0);
      F_low_tank_damping = -config_.low_tank_damping_Ns_m * blend * s.master.v_master_handle_m_s;
    }
    if (!s.slave_fresh || !s.master.valid) {
      F.setZero();
      F_damping.setZero();
      F_low_tank_damping.setZero();
      ++stats.slave_stale_cycles;
    }
    // No force step at start: the operator's hand has not yet taken up the load.
    if (config_.force_ramp_s > 0 && s.t_s < config_.force_ramp_s) F *= s.t_s / config_.force_ramp_s;
    tank.exchange(s.master.p_master_handle_m);
    if (energy_) {
      tank.receive(energy_->receive_energy());
      energy_->send_energy(
          tank.send_to(energy_->peer_requested_J(), energy_->peer_level_J(), energy_->peer_credited_J()));
      energy_->report(tank.requested_total_J(), tank.level_J(), tank.credited_total_J());
    }
    tank.limit(F, F_damping, F_low_tank_damping);
    last_force_ = tank.applied_force();
    tank_level_J_ = tank.level_J();
    master_.command_force(last_force_);
    if (s.slave_fresh && cmd.T_base_tool_desired.matrix().allFinite()) slave_.command(cmd.T_base_tool_desired);
    stats.tank_min_J = std::min(stats.tank_min_J, tank.level_J());
    return true;
  });
  stats.delivered_J = tank.delivered_J();
  stats.absorbed_J = tank.absorbed_J();
  stats.damped_J = tank.damped_J();
  stats.tank_overdrawn_cycles = tank.overdrawn_cycles();
  return stats;
}

}  // namespace vfix::teleop
