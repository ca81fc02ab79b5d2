#pragma once
// A bounded single-producer, single-consumer ring: wait-free on both sides and allocation-free
// (the slots live in the object); a full ring drops the new value and counts it.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace vfix::core {

template <class T, std::size_t N>
class SpscRing {
  static_assert(N >= 2, "a ring needs room");

 public:
  /// Producer side (one thread). False, and counted, when the ring is full.
  bool push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == N) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[head % N] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// Consumer side (one thread). False when empty.
  bool pop(T* out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    *out = slots_[tail % N];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::array<T, N> slots_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace vfix::core
