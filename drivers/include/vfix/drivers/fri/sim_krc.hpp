#pragma once
// A simulated KRC: the robot side of FRI 1.0 on a UDP socket, for tests and dry runs without the
// arm. Every cycle it advances a simulated arm, sends a measurement packet to the remote, and
// waits until the end of the cycle for the answer; it keeps FRI's statistics over the last 100
// packets and switches modes as the shipped KRL program (drivers/fri/vfix_fri.src) does.
//
// The arm: the TCP as a point mass under the KRC's Cartesian impedance law,
//   m a = K (x_FRI - x) + F_FRI + F_ext - D v,  D = 2 zeta sqrt(K m)   (per axis),
// integrated in 1 ms steps; the orientation turns towards the commanded one with a 50 ms time
// constant (the rotational impedance, not modelled further); in monitor mode the KRC's position
// controller holds the arm still.
//
// Quality (this simulator's rule, from the answer rate over the last 100 packets): PERFECT at
// >= 99 % once 100 packets were sent, OK at >= 90 %, BAD at >= 50 %, UNACCEPTABLE below.
// Latency is the mean time from sending a measurement to its answer, jitter its standard
// deviation. Monitor -> command when the remote sets KRL bool 1 and quality is PERFECT; command
// -> monitor when the remote clears it or quality falls below OK.

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>

#include "vfix/drivers/fri/packets.hpp"
#include "vfix/drivers/peer_fault.hpp"

namespace vfix::drivers {

struct SimKrcConfig {
  std::string remote_host = "127.0.0.1";
  std::uint16_t remote_port = fri::kDefaultPort;
  double cycle_s = 0.005;  ///< friOpen(ms): 1..20 ms; the paper ran 5 ms.
  std::uint16_t first_seq = 0;
  Eigen::Isometry3d T_base_tool_start = Eigen::Isometry3d::Identity();
  double mass_kg = 3.0;  ///< The arm's apparent Cartesian mass at the TCP.
  unsigned seed = 1;
};

struct SimKrcCounters {
  std::uint64_t sent = 0;              ///< Measurement packets sent.
  std::uint64_t dropped = 0;           ///< ... not sent, on demand.
  std::uint64_t answered_in_time = 0;  ///< Answers that reflected the cycle's packet within the cycle.
  std::uint64_t late_answers = 0;      ///< Answers to an earlier packet.
  std::uint64_t bad_datagrams = 0;     ///< Wrong size or id.
  std::uint64_t command_cycles = 0;    ///< Cycles in command mode.
  double latency_max_s = 0;
};

class SimKrc {
 public:
  /// Binds 127.0.0.1 on any free port and starts sending. Throws std::runtime_error naming the
  /// socket on failure, std::invalid_argument for a cycle outside 1..20 ms or a bad host.
  explicit SimKrc(const SimKrcConfig& config);
  ~SimKrc();

  /// Measurement packets not sent with this probability (the answer is then missing).
  void set_drop_probability(double p);
  /// Each measurement leaves this much after its cycle starts (a slow network or remote).
  void set_send_delay(double delay_s);
  /// A silent KRC sends nothing at all (cable pulled).
  void set_silent(bool silent);
  /// A silent or garbling KRC counts its cycles as unanswered (the quality falls, command mode
  /// ends once it is below OK); a closed one comes back on a new source port.
  void set_fault(PeerFault fault);
  /// A force on the tool from the environment [N], base frame: moves the arm and is reported as
  /// the estimated external TCP force.
  void set_external_force(const Eigen::Vector3d& F_base_N);

  fri::Mode mode() const;
  fri::Quality quality() const;
  double answer_rate() const;
  Eigen::Isometry3d T_base_tool() const;
  /// The last command packet's Cartesian stiffness [x y z Rz Ry Rx].
  Eigen::Matrix<double, 6, 1> commanded_stiffness() const;
  /// The last command packet's cartPos, and the measured pose it answered.
  Eigen::Isometry3d commanded_pose() const;
  Eigen::Isometry3d pose_when_commanded() const;
  SimKrcCounters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::drivers
