#pragma once
// The passivity layer of the two-layer approach (Franken et al., IEEE T-RO 2011): each side of the
// bilateral loop keeps an energy tank; every force sent to a device is paid from that side's tank,
// and the tanks exchange energy in packets over the master-slave channel.
//
// Units: J, N, m, s. Real-time safe: no allocation, no lock, no I/O.

#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <string>

namespace vfix::teleop {

/// How the two tanks share energy (each message carries one packet; see EnergyTank::send_to).
enum class EnergyTransfer {
  kThreshold,  ///< Each side sends beta of its level above transfer_threshold every packet (both ways).
  kRequest,    ///< A side below request_below asks for what it lacks; the other sends what was asked.
};
/// "threshold" or "request"; throws std::invalid_argument naming the valid words.
EnergyTransfer parse_energy_transfer(const std::string& word);
const char* to_string(EnergyTransfer transfer) noexcept;

struct TankConfig {
  double initial_J = 1.5;  ///< Level at start.
  double min_J = 0.05;     ///< H_min: forces are cut back so the level stays above it.
  double desired_J = 1.5;  ///< H_desired: the transfer protocol shares what lies above it.
  double max_J = 3.0;      ///< H_max: the tank-level controller dissipates what exceeds it.
  double beta = 0.2;       ///< Share of the level above the transfer threshold sent per packet.
  /// The transfer protocol sends beta times the level above this; below H_desired, so that both
  /// sides keep sending and energy flows from the fuller tank to the emptier one.
  double transfer_threshold_J = 0.5;
  EnergyTransfer transfer = EnergyTransfer::kThreshold;
  /// kRequest: a side asks only once its level is below this, and then for what it lacks below
  /// H_desired. The gap keeps a grant from being asked back at once (which would keep energy
  /// circling between the tanks), so energy moves in a few large packets, not every cycle.
  double request_below_J = 1.0;
  /// kRequest: a side also grants what the peer asked for downhill, at most half the difference
  /// between its level and the peer's (the level the peer last reported, plus what is in flight to
  /// it), once that difference exceeds this [J]; +infinity: only from above request_below. Without
  /// it two tanks below request_below keep what they hold, and one at H_min, which cannot show a
  /// force, stays there while the other holds most of the budget; with it the grant leaves the
  /// granter no lower than the receiver, so the receiver has nothing to grant back.
  double downhill_gap_J = std::numeric_limits<double>::infinity();
  double max_force_N = 12.0;  ///< Absolute limit on the force to the device (Omega 7: 12 N).
  /// The bound that makes H_min hold exactly: the device's velocity changes by at most this much
  /// acceleration from one cycle to the next, so its next displacement lies within
  /// max_acceleration * cycle^2 (0.1 mm at 1 kHz) of its last one. 100 m/s^2 is twice what the
  /// Omega 7's 12 N does to its 0.22 kg handle and 20 times what the paper's impedance (2500 N/m)
  /// does to the arm at 0.1 m/s of error; a larger bound costs transparency only within
  /// |F| max_acceleration cycle^2 of H_min. overdrawn_cycles() counts the cycles that broke it.
  double max_acceleration_m_s2 = 100.0;
  double cycle_s = 0.001;  ///< The control period the tank is used at.
  /// What the discarding damper (limit's third force) absorbs is kept while the level is below
  /// H_min + this [J], and discarded above: a tank at H_min cannot show any force, not even to a
  /// handle at rest (a force F needs |F| max_acceleration cycle^2 of budget, 1.2 mJ for 12 N), so
  /// without a refill it would stay there. The refill is the operator's own work on the damper.
  double display_reserve_J = 0;
  /// Throws std::invalid_argument naming the field unless 0 <= min < desired <= max, min <= initial
  /// <= max, min <= transfer_threshold <= max, min <= request_below <= desired, 0 <= beta <= 1, max_force > 0,
  /// max_acceleration > 0, cycle > 0 and 0 <= display_reserve <= desired - min, all finite, and downhill_gap > 0
  /// (infinity allowed).
  void validate() const;
};

/// One side's tank. Per control cycle, in this order:
///   1. exchange(x): books the energy the device exchanged during the last cycle under zero-order
///      hold, dH = -F(k-1) . (x(k) - x(k-1)) (energy delivered to the operator leaves the tank);
///   2. receive(E) for each energy packet that arrived; send() for the one to send;
///   3. limit(F_desired): the force actually applied, scaled so that the most it can deliver
///      next cycle leaves the level at or above H_min; saturated at max_force, zero for
///      non-finite input and for an empty tank.
/// The most a force F can deliver next cycle is F . dx(k-1) + |F| e, with e = max_acceleration *
/// cycle^2 the most the displacement can change between cycles: exact as long as the device
/// respects that bound (counted by overdrawn_cycles()). Far from H_min the constraint is slack; it
/// binds only within |F| e (1.2 mJ for 12 N) of H_min.
class EnergyTank {
 public:
  explicit EnergyTank(const TankConfig& config);

  /// Books the work done on the device since the last call at position p_port_m [m]. The first call
  /// only records the position.
  void exchange(const Eigen::Vector3d& p_port_m) noexcept;

  /// The force to apply this cycle [N]: F_desired scaled down so that the most energy it could
  /// deliver over the next cycle leaves the tank at or above H_min; remembered as F(k) for the
  /// next exchange().
  Eigen::Vector3d limit(const Eigen::Vector3d& F_desired_N) noexcept;
  /// As limit(F_active), plus a damper's force (-D v, from the last cycle's velocity): it is
  /// applied in full unless only a reversal of the motion within one cycle could make it deliver
  /// more than the budget (slow motion next to H_min), and booked with the rest by the next
  /// exchange(), so the energy it dissipates fills the tank (Franken et al.: the controller's
  /// damping is harvested). Returns the active part as applied; applied_force() is the sum.
  /// Non-finite input counts as zero.
  Eigen::Vector3d limit(const Eigen::Vector3d& F_active_N, const Eigen::Vector3d& F_dissipative_N) noexcept;
  /// As limit(F_active, F_dissipative), plus a damper whose dissipation leaves the system instead
  /// of filling the tank (`F_discarding_N`, -B v from the last cycle's velocity): the budget
  /// counts only what it could deliver (a reversal within a cycle), never what it will absorb,
  /// and the next exchange() removes what it absorbed from the level (damped_J()), except what
  /// brings a level below H_min + display_reserve_J back up to it. A damper
  /// harvested into the tank that pays an active force that pumps the same motion settles where
  /// its harvest equals what that force delivers, so it cannot damp that motion out; this one can.
  Eigen::Vector3d limit(const Eigen::Vector3d& F_active_N, const Eigen::Vector3d& F_dissipative_N,
                        const Eigen::Vector3d& F_discarding_N) noexcept;
  /// For a side that computes its port's energy itself (SlaveSide): books `to_port_J` leaving the
  /// tank (negative: arriving). The caller keeps the level at or above H_min with available_J();
  /// non-finite input books nothing. A level above H_max is dissipated.
  void book(double to_port_J) noexcept;
  /// What the tank can pay without falling below H_min [J] (0 when it is there).
  double available_J() const noexcept { return std::max(0.0, level_ - config_.min_J); }

  /// The force applied this cycle (what the next exchange() books) [N].
  const Eigen::Vector3d& applied_force() const noexcept { return applied_; }
  /// The discarding damper's share of applied_force() [N].
  const Eigen::Vector3d& discarding_force() const noexcept { return discarding_; }

  /// Energy leaving in a packet to the other side: beta times the level above the transfer threshold.
  double send() noexcept;
  /// The packet for a peer whose requests so far total `peer_requested_total_J`, by the
  /// configured rule:
  ///  - kThreshold: send();
  ///  - kRequest: this side, when below request_below, first asks for what it lacks below
  ///    H_desired that it has not already asked for and not yet been credited (requested_total_J() grows by it; it
  ///    travels in every message as a cumulative total, so a lost or repeated message changes nothing), then sends what
  ///    the peer asked for and has not yet been sent, from what it holds above request_below (a
  ///    side that lacks energy itself grants nothing, so two low tanks do not trade it back and forth). Nothing moves
  ///    while both sides are at H_desired, and what is in flight is only what a side lacked.
  ///  - kRequest, downhill: also, from below request_below, what the peer asked for and a level
  ///    `peer_level_J` (not finite: unknown) lets it give: see downhill_gap_J; `peer_credited_total_J`
  ///    is what the peer reported it has credited from this side, so the rest of sent_total is in flight.
  double send_to(double peer_requested_total_J = 0, double peer_level_J = std::numeric_limits<double>::quiet_NaN(),
                 double peer_credited_total_J = 0) noexcept;
  /// Energy arriving in a packet (negative or non-finite quanta are ignored).
  void receive(double energy_J) noexcept;
  /// kRequest: everything this side asked its peer for so far [J].
  double requested_total_J() const noexcept { return requested_total_; }
  /// Energy this side has credited from its peer's packets so far [J] (receive()).
  double credited_total_J() const noexcept { return credited_total_; }

  double level_J() const noexcept { return level_; }
  /// Energy delivered to the device's operator so far (sum of positive F . dx) [J].
  double delivered_J() const noexcept { return delivered_; }
  /// Energy the operator put into the tank so far (sum of negative F . dx) [J].
  double absorbed_J() const noexcept { return absorbed_; }
  /// Energy dissipated by the tank-level controller above H_max [J].
  double dissipated_J() const noexcept { return dissipated_; }
  /// Energy the discarding damper (limit's third force) absorbed and the tank did not keep [J].
  double damped_J() const noexcept { return damped_; }
  /// Cycles in which the desired force was cut back to protect H_min.
  long limited_cycles() const noexcept { return limited_; }
  /// Cycles whose booked work exceeded what limit() allowed for (the device broke the
  /// max_acceleration bound): the only way the level can fall below H_min.
  long overdrawn_cycles() const noexcept { return overdrawn_; }

 private:
  void clamp_top() noexcept;

  TankConfig config_;
  double level_;
  double delivered_ = 0, absorbed_ = 0, dissipated_ = 0, damped_ = 0;
  double sent_total_ = 0, credited_total_ = 0, requested_total_ = 0;  // the transfer's books
  long limited_ = 0, overdrawn_ = 0;
  double allowed_J_ = 0;  ///< The most the force applied last cycle was allowed to deliver.
  bool has_position_ = false;
  Eigen::Vector3d last_x_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_dx_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d applied_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d discarding_ = Eigen::Vector3d::Zero();  ///< Its share of applied_.
};

}  // namespace vfix::teleop
