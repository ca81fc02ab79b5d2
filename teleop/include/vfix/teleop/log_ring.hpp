#pragma once
// Logging out of the 1 kHz loop: the loop pushes fixed-size records into a single-producer,
// single-consumer ring (wait-free, no allocation; a full ring drops the record and counts it), and
// a logger thread drains it to a CSV file.

#include <array>
#include <atomic>
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

namespace vfix::teleop {

/// One cycle of the session log, SI units (the columns of DIR/log.csv).
struct LogRecord {
  double t = 0;
  static constexpr int kFree = -1;
  int held_part = kFree;  ///< kFree: phase free; TaskState::kUnseenPart: holding:unseen; otherwise holding:<id>
  double x_m[3] = {0, 0, 0}, v_m[3] = {0, 0, 0}, x_s[3] = {0, 0, 0};
  double f_vf[3] = {0, 0, 0}, f_fb[3] = {0, 0, 0}, f_cmd[3] = {0, 0, 0}, f_ext[3] = {0, 0, 0};
  double tank_master = 0, tank_slave = 0, gripper = 0;
};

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

/// Drains a ring of LogRecords into a CSV file on a thread of its own.
class CsvLogger {
 public:
  static constexpr std::size_t kCapacity = 1 << 14;  ///< 16 s at 1 kHz before records drop
  using Ring = SpscRing<LogRecord, kCapacity>;

  /// Opens the file and writes the header; throws std::runtime_error naming the file.
  explicit CsvLogger(const std::string& path);
  ~CsvLogger();  ///< Drains what is left and closes.
  CsvLogger(const CsvLogger&) = delete;
  CsvLogger& operator=(const CsvLogger&) = delete;

  /// The loop's side: wait-free.
  bool log(const LogRecord& r) noexcept { return ring_->push(r); }
  std::uint64_t dropped() const noexcept { return ring_->dropped(); }
  std::uint64_t written() const noexcept { return written_.load(); }

 private:
  void drain();
  std::unique_ptr<Ring> ring_;  // ~3 MB: on the heap, allocated before the loop starts
  std::ofstream out_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> written_{0};
  std::thread thread_;
};

}  // namespace vfix::teleop
