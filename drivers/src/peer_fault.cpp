#include "vfix/drivers/peer_fault.hpp"

#include <stdexcept>

namespace vfix::drivers {

PeerFault parse_peer_fault(const std::string& word) {
  for (PeerFault f : {PeerFault::kNone, PeerFault::kSilent, PeerFault::kGarbage, PeerFault::kClosed})
    if (word == to_string(f)) return f;
  throw std::invalid_argument("a peer fault is none, silent, garbage or closed, not '" + word + "'");
}

const char* to_string(PeerFault fault) noexcept {
  switch (fault) {
    case PeerFault::kNone: return "none";
    case PeerFault::kSilent: return "silent";
    case PeerFault::kGarbage: return "garbage";
    case PeerFault::kClosed: return "closed";
  }
  return "none";
}

}  // namespace vfix::drivers
