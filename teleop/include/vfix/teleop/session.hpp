#pragma once
// A teleoperation session: the 1 kHz loop around a controller callback, in the spirit of
// libfranka's robot.control(callback). Every cycle the session reads both devices and the latest
// FixtureSet, decides the task phase, computes the guidance force at the slave tool, calls the
// controller (the transparency layer: mapping and feedback), then passes the master force through
// the master's energy tank and writes both commands. The controller is pure computation.
//
// Safety, whatever the controller returns: a non-finite or implausibly large force becomes zero
// (and is counted); the
// master force is zero while the slave's state is older than slave_timeout; guidance fades out
// linearly once perception has not published for fixture_timeout (gone fixture_fade later).

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/task_phase.hpp"
#include "vfix/core/snapshot_channel.hpp"
#include "vfix/devices/haptic_device.hpp"
#include "vfix/devices/slave_robot.hpp"
#include "vfix/teleop/bilateral_channel.hpp"
#include "vfix/teleop/energy_tank.hpp"
#include "vfix/teleop/realtime_loop.hpp"

namespace vfix::teleop {

struct SessionConfig {
  LoopConfig loop;
  TankConfig master_tank;
  double slave_timeout_s = 0.008;  ///< Master force to zero when the slave's state is older (issue: within 10 ms).
  double fixture_timeout_s = 0.1;  ///< No new FixtureSet for this long: guidance starts to fade...
  double fixture_fade_s = 0.4;     ///< ...and is gone this much later (0.5 s in all).
  double fixture_ramp_in_s = 0.4;  ///< Guidance that appears, or comes back after a fade, rises over this time.
  double gripper_closed_above = 0.5;
  double capture_radius_m = 0.02;       ///< Task phase (see constraints::TaskPhaseTracker).
  bool goal_attracts_held_end = false;  ///< constraints::TaskConfig::goal_attracts_held_end.
  double blend_time_s = 0.2;
  double force_ramp_s = 1.0;  ///< The master force is ramped in from zero over this time at start.
  /// A desired master force above this is a fault (a broken sensor reading, a bad gain), not a
  /// strong wish: zeroed and counted. Forces between the tank's max_force and this are saturated.
  double implausible_force_N = 100.0;
  /// A damper on the master handle blended in as the master tank falls below the level at which
  /// it asks for energy (TankConfig::request_below_J; full at H_min), -B (H_r - H) / (H_r - H_min) v
  /// (after Heck et al. 2018). What it absorbs leaves the system: a damper that refilled the tank
  /// would hand its take to the force that pumps the motion (a delayed force feedback near its
  /// resonance), and the level would settle where the two balance, the motion undamped. 0: off.
  double low_tank_damping_Ns_m = 20.0;
};

/// What the controller sees each cycle.
struct LoopState {
  double t_s = 0;          ///< Since the first cycle: the loop's clock in lockstep, CLOCK_MONOTONIC in real time.
  double slave_age_s = 0;  ///< Since the slave's state last changed (1e9 before it first arrives).
  devices::HapticState master;
  devices::SlaveState slave;
  bool slave_fresh = false;
  constraints::TaskState phase;
  Eigen::Vector3d F_vf_base_N = Eigen::Vector3d::Zero();  ///< Guidance at the slave tool, base frame.
  double guidance_weight = 0;                             ///< 1 with fresh fixtures, 0 after the fade (or before any).
  double fixtures_age_s = 1e9;                            ///< Since the last new FixtureSet (1e9 before the first).
};

/// What the controller returns.
struct LoopCommand {
  Eigen::Isometry3d T_base_tool_desired = Eigen::Isometry3d::Identity();
  Eigen::Vector3d F_master_N = Eigen::Vector3d::Zero();  ///< Desired master force, before the passivity layer.
  /// A master force that only takes energy from the operator (a damper, -B v_master): applied in full
  /// besides F_master_N, and the energy it dissipates fills the master tank.
  Eigen::Vector3d F_master_damping_N = Eigen::Vector3d::Zero();
};

struct SessionStats {
  LoopStats loop;
  std::int64_t nonfinite_commands = 0;     ///< Cycles whose controller force was not finite (zeroed).
  std::int64_t implausible_commands = 0;   ///< Cycles whose controller force exceeded implausible_force (zeroed).
  std::int64_t tank_overdrawn_cycles = 0;  ///< Master tank: cycles the handle broke the acceleration bound.
  std::int64_t slave_stale_cycles = 0;     ///< Cycles with the master force held at zero.
  double tank_min_J = 0;
  double delivered_J = 0, absorbed_J = 0;  ///< Master port, from the tank's books.
  double damped_J = 0;                     ///< Absorbed by the low-tank damper and not kept.
};

class Session {
 public:
  using Controller = std::function<LoopCommand(const LoopState&, double dt_s)>;
  /// Called first every cycle: advances a simulated world (lockstep); returns false to end.
  using World = std::function<bool(std::int64_t cycle, double dt_s)>;

  /// Subscribes to `fixtures` (not real-time safe: construct before running). With `energy`, the
  /// master tank exchanges energy packets with the slave side's tank every cycle (usually the
  /// same object as `slave`, an InProcessChannel); without it, the master tank stands alone.
  Session(devices::HapticDevice& master, devices::SlaveRobot& slave,
          core::SnapshotChannel<constraints::FixtureSet>& fixtures, const SessionConfig& config,
          EnergyLink* energy = nullptr);

  /// Runs until the world or stop() ends it. After the controller, each cycle: the applied
  /// master force is available as last_master_force() (for logging from the world callback).
  SessionStats run(const Controller& controller, const World& world = {});
  void stop() noexcept { loop_.stop(); }
  const Eigen::Vector3d& last_master_force() const noexcept { return last_force_; }
  const LoopState& last_state() const noexcept { return state_; }
  /// The master tank's level after the last cycle [J].
  double master_tank_J() const noexcept { return tank_level_J_; }
  /// CLOCK_MONOTONIC [s] at the first cycle of a real-time run (LoopState::t_s = 0 there), so that
  /// a log can be lined up with what other processes saw; 0 before the run and in lockstep.
  double start_monotonic_s() const noexcept { return start_monotonic_s_; }

 private:
  devices::HapticDevice& master_;
  devices::SlaveRobot& slave_;
  std::shared_ptr<core::SnapshotChannel<constraints::FixtureSet>::Reader> fixtures_;
  SessionConfig config_;
  RealtimeLoop loop_;
  LoopState state_;
  Eigen::Vector3d last_force_ = Eigen::Vector3d::Zero();
  EnergyLink* energy_ = nullptr;
  double tank_level_J_ = 0;
  double start_monotonic_s_ = 0;
};

}  // namespace vfix::teleop
