#pragma once
// The in-process master-slave channel: each message arrives a fixed number of cycles later, or is
// lost with a given probability. Storage is reserved at construction; push/pop allocate nothing.

#include <algorithm>
#include <cstdint>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

namespace vfix::teleop {

template <class Message>
class DelayedChannel {
 public:
  /// delay_cycles >= 0; 0 <= loss < 1; seed makes the losses repeatable.
  DelayedChannel(int delay_cycles, double loss, std::uint32_t seed = 1)
      : delay_(delay_cycles), loss_(loss), rng_(seed), ring_(static_cast<std::size_t>(std::max(1, delay_cycles))) {
    if (delay_cycles < 0 || !(loss >= 0 && loss < 1)) {
      throw std::invalid_argument("DelayedChannel: need delay_cycles >= 0 and 0 <= loss < 1");
    }
  }

  /// One cycle: sends `message` (maybe lost) and returns what arrives this cycle, if anything.
  std::optional<Message> cycle(const Message& message) noexcept {
    Slot& slot = ring_[head_];
    std::optional<Message> arriving;
    if (slot.full) arriving.emplace(slot.message);
    const bool lost = std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < loss_;
    slot.full = !lost;
    if (!lost) slot.message = message;
    head_ = (head_ + 1) % ring_.size();
    if (delay_ == 0) return lost ? std::nullopt : std::optional<Message>(message);
    return arriving;
  }

  int delay_cycles() const noexcept { return delay_; }

 private:
  struct Slot {
    bool full = false;
    Message message{};
  };
  int delay_;
  double loss_;
  std::mt19937 rng_;
  std::vector<Slot> ring_;
  std::size_t head_ = 0;
};

}  // namespace vfix::teleop
