#pragma once
// Energy packets that nothing can lose, over a channel that loses, reorders and repeats: each
// message carries the sender's cumulative total of energy sent so far with a sequence number, and
// the receiver credits the newest total minus what it has already credited. A lost message costs
// latency (the next one carries its energy), a late or repeated one credits nothing, and the
// energy credited never exceeds the energy sent. The sender's tank pays when it sends; what is in
// flight at the end of a session counts as lost.
//
// Real-time safe: no allocation, no lock, no I/O.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace vfix::teleop {

struct EnergyPacket {
  std::uint64_t sequence = 0;  ///< 1, 2, ... per sender; 0: no packet yet.
  double sent_total_J = 0;     ///< Energy the sender has sent so far, this one included [J].
  /// Energy the sender has asked the receiver for so far (EnergyTransfer::kRequest) [J]: a
  /// cumulative total too, so the receiver keeps the largest it has seen.
  double requested_total_J = 0;
  /// The sender's tank level when it sent [J] (not finite: not reported).
  double level_J = std::numeric_limits<double>::quiet_NaN();
  /// Energy the sender has credited from the receiver's packets so far [J]: a cumulative total.
  double credited_total_J = 0;
};

class EnergySender {
 public:
  /// Adds `energy_J` (negative or non-finite: nothing) to the total and stamps the next packet,
  /// with the sender's requests so far, its level and what it has credited from the receiver.
  EnergyPacket send(double energy_J, double requested_total_J = 0,
                    double level_J = std::numeric_limits<double>::quiet_NaN(), double credited_total_J = 0) noexcept {
    if (std::isfinite(energy_J) && energy_J > 0) total_J_ += energy_J;
    return {++sequence_, total_J_, std::isfinite(requested_total_J) ? requested_total_J : 0.0, level_J,
            std::isfinite(credited_total_J) ? credited_total_J : 0.0};
  }
  double sent_J() const noexcept { return total_J_; }

 private:
  std::uint64_t sequence_ = 0;
  double total_J_ = 0;
};

class EnergyReceiver {
 public:
  /// The energy this packet brings that no earlier one did [J]: 0 for a packet older than the
  /// newest seen (late, or a duplicate), or one whose total is not finite.
  double receive(const EnergyPacket& p) noexcept {
    if (std::isfinite(p.requested_total_J)) peer_requested_J_ = std::max(peer_requested_J_, p.requested_total_J);
    if (std::isfinite(p.credited_total_J)) peer_credited_J_ = std::max(peer_credited_J_, p.credited_total_J);
    if (p.sequence <= newest_sequence_ || !std::isfinite(p.sent_total_J)) return 0.0;
    newest_sequence_ = p.sequence;
    peer_level_J_ = p.level_J;
    const double credit = p.sent_total_J - credited_J_;
    if (!(credit > 0)) return 0.0;
    credited_J_ = p.sent_total_J;
    return credit;
  }
  double credited_J() const noexcept { return credited_J_; }
  /// The largest request total any packet carried [J].
  double peer_requested_J() const noexcept { return peer_requested_J_; }
  /// The level the newest packet reported (not finite: none did) [J].
  double peer_level_J() const noexcept { return peer_level_J_; }
  /// The largest total the peer reported crediting from this side [J].
  double peer_credited_J() const noexcept { return peer_credited_J_; }

 private:
  std::uint64_t newest_sequence_ = 0;
  double credited_J_ = 0, peer_requested_J_ = 0, peer_credited_J_ = 0;
  double peer_level_J_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace vfix::teleop
