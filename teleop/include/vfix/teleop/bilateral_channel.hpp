#pragma once
// The master-slave channel and the slave side's passivity layer.
//
// The master side (Session) sees the slave through the channel as a devices::SlaveRobot: the
// latest slave state that arrived, and a command that leaves with the next message. Energy packets
// of the two tanks travel in the same messages as cumulative, sequence-numbered totals
// (energy_transfer.hpp): subtracted at the sender, credited at the receiver once; loss delays
// energy, it does not destroy it, and nothing is credited twice.
//
// The slave side wraps the arm's Cartesian impedance controller, F = K (x_d - x) - D v, sampled
// every cycle T, and books its tank at the port the set-point moves (Franken, Misra, Stramigioli
// 2012): moving the held set-point from x_d to x_d + dx_d while the arm is at x changes the
// spring's energy V by K (x_d - x) . dx_d + K |dx_d|^2 / 2, which the tank pays before the arm
// sees the new set-point (a move it cannot pay for in full goes as far as it can; a move that
// relaxes the spring pays the tank back). After each cycle it books what the sampled controller
// did beyond that: its spring, held at the cycle's first position, did K |dx|^2 / 2 more work than
// V fell, and its damper took D v_last . dx (credited: the damper's dissipation fills the tank).
// So tank + spring is the storage, and the energy the arm delivered to its environment is what the
// tank paid less what it holds and V. The level stays at or above H_min while the arm keeps to
// the tank's acceleration bound (a reserve for the next cycle's motion is kept; docs/teleop.md,
// "The slave's booking"). Position only: the orientation set-point passes through (the rotational
// impedance holds a fixed orientation).
//
// Real-time safe: no allocation (storage is reserved at construction), no lock, no I/O.

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>

#include "vfix/devices/slave_robot.hpp"
#include "vfix/teleop/delayed_channel.hpp"
#include "vfix/teleop/energy_tank.hpp"
#include "vfix/teleop/energy_transfer.hpp"

namespace vfix::teleop {

/// The energy packets of the passivity layer as the master's Session sees them.
class EnergyLink {
 public:
  virtual ~EnergyLink() = default;
  virtual void send_energy(double energy_J) noexcept = 0;
  /// Energy that arrived since the last call [J].
  virtual double receive_energy() noexcept = 0;
  /// This side's requests so far (EnergyTransfer::kRequest), its level and what it has credited
  /// from the peer, sent with the next message [J].
  virtual void report(double requested_total_J, double level_J, double credited_total_J) noexcept = 0;
  /// What the peer's packets reported: its largest request total, its newest level (not finite:
  /// none yet), the largest total it credited from this side [J].
  virtual double peer_requested_J() const noexcept = 0;
  virtual double peer_level_J() const noexcept = 0;
  virtual double peer_credited_J() const noexcept = 0;
};

struct SlaveCommandMessage {
  Eigen::Isometry3d T_base_tool_desired = Eigen::Isometry3d::Identity();
  bool has_command = false;
  EnergyPacket energy;  ///< The master tank's energy sent so far.
};

struct SlaveStateMessage {
  devices::SlaveState state;
  EnergyPacket energy;  ///< The slave tank's energy sent so far.
};

struct SlaveSideConfig {
  TankConfig tank = [] {
    TankConfig t;
    t.max_force_N = 200.0;  // the arm's, not the haptic device's
    return t;
  }();
  double stiffness_N_m = 2500.0;  ///< The arm's Cartesian stiffness (must match the controller's).
  /// The damping the tank books: the arm controller's (on the LWR4+ it follows the mass matrix,
  /// so the least it applies in the workspace; here 2 * 0.7 * sqrt(2500 N/m * 3.9 kg)).
  double credited_damping_Ns_m = 138.0;
  double dt_s = 0.001;
  /// The mass below the wrist sensor (the gripper; Robotiq 2F-85: 0.9 kg) whose inertia is taken
  /// off the wrist force before it is sent: F_ext + m a, with a the tool's acceleration from the
  /// measured poses, low-passed as the sensor's force is (`wrist_filter_hz`), so that a tared wrist
  /// reports contact forces in motion too. Without it a brisk move reads as a contact (0.9 kg at
  /// 10 m/s^2: 9 N), which a delayed loop feeds back a round trip late. 0: off.
  double wrist_load_mass_kg = 0;
  /// The wrist force's low-pass, first order [Hz] (the sensor's or its driver's filter).
  double wrist_filter_hz = 100.0;
  /// Throws std::invalid_argument naming the field unless stiffness > 0, credited damping >= 0,
  /// dt > 0, wrist load mass >= 0 and wrist filter > 0, all finite (and the tank's own validate()).
  void validate() const;
};

class SlaveSide {
 public:
  SlaveSide(devices::SlaveRobot& arm, const SlaveSideConfig& config);

  /// One slave cycle: books what the controller did over the last cycle, takes the command and
  /// energy that arrived (if any), moves the set-point as far towards the command as its tank can
  /// pay for, and returns the message for the master (state, its wrist force less the gripper's
  /// inertia when wrist_load_mass_kg is set, and an energy packet).
  SlaveStateMessage cycle(const SlaveCommandMessage* arrived) noexcept;

  const EnergyTank& tank() const noexcept { return tank_; }
  /// Energy the slave tank put into packets, and energy it was credited from the master's [J].
  double sent_energy_J() const noexcept { return to_master_.sent_J(); }
  double credited_energy_J() const noexcept { return from_master_.credited_J(); }
  /// Cycles whose motion cost more than the tank had reserved for it (the arm broke the tank's
  /// acceleration bound): the only way the level can fall below H_min.
  long overdrawn_cycles() const noexcept { return overdrawn_cycles_; }
  /// Cycles in which the tank held the set-point back.
  long limited_cycles() const noexcept { return limited_cycles_; }
  /// The spring's energy at the last command, K |x_d - x|^2 / 2 [J]: the tank's storage besides its level.
  double spring_energy_J() const noexcept { return spring_J_; }

 private:
  devices::SlaveRobot& arm_;
  SlaveSideConfig config_;
  EnergyTank tank_;
  Eigen::Isometry3d desired_ = Eigen::Isometry3d::Identity();
  bool has_desired_ = false;
  bool has_setpoint_ = false;
  Eigen::Vector3d setpoint_ = Eigen::Vector3d::Zero();
  double spring_J_ = 0;
  long limited_cycles_ = 0;
  bool has_last_ = false;
  Eigen::Vector3d last_x_ = Eigen::Vector3d::Zero();
  double last_stamp_s_ = 0;
  bool has_velocity_ = false;
  Eigen::Vector3d v_last_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_filtered_ = Eigen::Vector3d::Zero();  ///< The tool's acceleration, low-passed as the wrist force.
  double reserved_J_ = 0;
  long overdrawn_cycles_ = 0;
  EnergySender to_master_;
  EnergyReceiver from_master_;
};

/// The in-process channel: a fixed delay (cycles) and random loss each way, and the slave side
/// run at the same rate. cycle() once per control cycle, before the master reads.
class InProcessChannel final : public devices::SlaveRobot, public EnergyLink {
 public:
  InProcessChannel(SlaveSide& slave, int delay_cycles, double loss, std::uint32_t seed = 1);

  /// Moves one cycle's messages both ways and runs the slave side.
  void cycle() noexcept;

  // The master's side.
  devices::SlaveState read() noexcept override { return latest_state_; }
  void command(const Eigen::Isometry3d& T_base_tool_desired) noexcept override {
    outgoing_.T_base_tool_desired = T_base_tool_desired;
    outgoing_.has_command = true;
  }
  void send_energy(double energy_J) noexcept override { pending_energy_J_ += energy_J; }
  double receive_energy() noexcept override {
    const double e = arrived_energy_J_;
    arrived_energy_J_ = 0;
    return e;
  }
  void report(double requested_total_J, double level_J, double credited_total_J) noexcept override {
    master_requested_J_ = requested_total_J;
    master_level_J_ = level_J;
    master_credited_J_ = credited_total_J;
  }
  double peer_requested_J() const noexcept override { return from_slave_.peer_requested_J(); }
  double peer_level_J() const noexcept override { return from_slave_.peer_level_J(); }
  double peer_credited_J() const noexcept override { return from_slave_.peer_credited_J(); }

  /// Energy put into packets and energy credited, both ways [J]; the difference is in flight.
  double sent_energy_J() const noexcept { return master_sender_.sent_J() + slave_.sent_energy_J(); }
  double received_energy_J() const noexcept { return received_J_; }

 private:
  SlaveSide& slave_;
  DelayedChannel<SlaveCommandMessage> to_slave_;
  DelayedChannel<SlaveStateMessage> to_master_;
  SlaveCommandMessage outgoing_;
  devices::SlaveState latest_state_;
  double arrived_energy_J_ = 0, pending_energy_J_ = 0, master_requested_J_ = 0, master_credited_J_ = 0;
  double master_level_J_ = std::numeric_limits<double>::quiet_NaN();
  EnergySender master_sender_;
  EnergyReceiver from_slave_;
  double received_J_ = 0;
};

}  // namespace vfix::teleop
