#pragma once
// Faults a simulated protocol peer (SimKrc, SimNetFt, SimRobotiq) can be told to show, so that a
// dry run can be tried against what a real device's link does when it goes wrong.
#include <string>

namespace vfix::drivers {

enum class PeerFault {
  kNone,
  kSilent,   ///< Keeps its socket, sends nothing (a hung controller).
  kGarbage,  ///< Sends random bytes in place of every packet or reply (a broken device or a stray sender).
  kClosed,   ///< Closes its socket; reopens it when the fault ends, having forgotten its client (a reboot).
};

/// "none", "silent", "garbage" or "closed"; throws std::invalid_argument naming the valid words.
PeerFault parse_peer_fault(const std::string& word);
const char* to_string(PeerFault fault) noexcept;

}  // namespace vfix::drivers
