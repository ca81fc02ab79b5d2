#pragma once
// The KUKA LWR4+ over FRI 1.0: the remote (PC) side, as a devices::SlaveRobot in Cartesian impedance mode.
//
// A network thread owns the UDP socket. Each measurement packet from the KRC is answered at once
// with the latest set-point the control loop wrote (cartPos, cartStiffness, cartDamping,
// addTcpFT = 0), reflecting the packet's sequence counter; read() and command() only touch
// wait-free mailboxes, so the 1 kHz loop never waits for the network.
//
// Mode switching follows the KRL program shipped in drivers/fri/vfix_fri.src: the remote sets
// KRL bool 1 to ask for command mode; the KRL program calls friStart() once the link quality is
// PERFECT, and friStop() when the bool is cleared. In monitor mode the command mirrors the
// measured pose (the switch is bumpless).
//
// Safety: the commanded pose is kept within max_offset and max_rotation of the measured one (the
// spring's force and torque stay under stiffness times those); when the loop's set-point is older than command_timeout
// the arm holds the pose measured at that moment; read() is invalid once no measurement arrived
// for state_timeout.

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "vfix/core/latest_value.hpp"
#include "vfix/devices/slave_robot.hpp"
#include "vfix/drivers/fri/packets.hpp"

namespace vfix::drivers {

struct FriArmConfig {
  std::string bind_address = "0.0.0.0";
  std::uint16_t port = fri::kDefaultPort;  ///< 0: any free port (tests).
  /// Cartesian impedance [x y z Rz Ry Rx]: N/m and Nm/rad; the paper's values.
  std::array<double, 6> cart_stiffness{2500, 2500, 2500, 300, 300, 300};
  std::array<double, 6> cart_damping{0.7, 0.7, 0.7, 0.7, 0.7, 0.7};  ///< Damping ratios.
  double max_offset_m = 0.02;                                        ///< |commanded - measured| position bound [m].
  double max_rotation_rad = 0.1;     ///< ... and rotation bound [rad] (30 Nm at 300 Nm/rad).
  double command_timeout_s = 0.02;   ///< An older set-point is stale: hold.
  double state_timeout_s = 0.05;     ///< No measurement for this long: read() is invalid.
  bool request_command_mode = true;  ///< KRL bool 1.
  /// Throws std::invalid_argument naming the field (stiffness within the LWR's 0..5000 N/m and
  /// 0..300 Nm/rad, damping 0..1, positive timeouts and offset).
  void validate() const;
};

/// The link as the KRC reports it (the interface state of the last measurement, statistics over
/// its last 100 packets) and as this side counts it.
struct FriLink {
  fri::Mode mode = fri::Mode::kOff;
  fri::Quality quality = fri::Quality::kUnacceptable;
  double sample_time_s = 0;  ///< The KRC's cycle (desiredMsrSampleTime).
  double answer_rate = 0, latency_s = 0, jitter_s = 0, miss_rate = 0;
  std::uint32_t miss_counter = 0;
  std::uint64_t received = 0;        ///< Measurement packets accepted.
  std::uint64_t answered = 0;        ///< Command packets sent.
  std::uint64_t sequence_gaps = 0;   ///< Measurement packets that never arrived (by sequence counter).
  std::uint64_t rejected = 0;        ///< Datagrams of the wrong size or id.
  std::uint64_t stale_commands = 0;  ///< Answers that held the pose because the loop's set-point was stale.
  double answer_time_max_s = 0;      ///< Receive to send on this side, largest.
  bool realtime = false;             ///< The network thread got SCHED_FIFO (priority 70).
};

class FriArm final : public devices::SlaveRobot {
 public:
  /// Binds the UDP socket and starts the network thread. Throws std::runtime_error naming the
  /// address and port when the socket cannot be bound.
  explicit FriArm(const FriArmConfig& config);
  ~FriArm() override;

  std::uint16_t port() const noexcept;
  /// The latest measurement (tool pose from msrCartPos, the KRC's estimated external force
  /// rotated into the base frame). Real-time safe.
  devices::SlaveState read() noexcept override;
  /// The desired tool pose in the robot base frame. Real-time safe.
  void command(const Eigen::Isometry3d& T_base_tool_desired) noexcept override;

  /// A snapshot of the link's figures (any thread).
  FriLink link() const;
  /// Waits until the KRC reports `mode` (polling); false on timeout.
  bool wait_for_mode(fri::Mode mode, double timeout_s) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Conversions between a 3x4 row-major FRI frame and an isometry.
Eigen::Isometry3d from_fri_frame(const float (&frame)[12]) noexcept;
void to_fri_frame(const Eigen::Isometry3d& T, float (&frame)[12]) noexcept;

}  // namespace vfix::drivers
