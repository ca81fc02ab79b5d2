#pragma once
// The 1 kHz clock of the bilateral loop, in the spirit of libfranka's robot.control(callback):
// the loop owns timing (absolute deadlines on CLOCK_MONOTONIC), real-time priority and locked
// memory when the system allows them, and the statistics; the body is one function called every
// period with the cycle number and returns whether to go on.
//
// The body must not allocate, lock or do I/O. A late wake-up never makes the body integrate a
// longer step: missed periods are skipped and counted as overruns, and the body always sees the
// nominal period.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vfix/core/log_histogram.hpp"

namespace vfix::teleop {

struct LoopConfig {
  double period_s = 0.001;
  bool lockstep = false;          ///< Run as fast as possible, no sleeping (tests, CI).
  bool realtime_priority = true;  ///< Try SCHED_FIFO and mlockall; warn when refused.
  int priority = 80;              ///< SCHED_FIFO priority when granted.
};

struct LoopStats {
  std::int64_t cycles = 0;
  std::int64_t overruns = 0;      ///< Periods skipped because a wake-up came after the next deadline.
  bool realtime_granted = false;  ///< SCHED_FIFO and locked memory were both granted.
  std::string warning;            ///< Why not, when not.
  /// Wake-up lateness against the deadline and the body's compute time [s] over the whole run:
  /// p50, p99, p99.9 (each within 1 %, core::LogHistogram), max.
  double lateness_p50_s = 0, lateness_p99_s = 0, lateness_p999_s = 0, lateness_max_s = 0;
  double body_p50_s = 0, body_p99_s = 0, body_p999_s = 0, body_max_s = 0;
};

class RealtimeLoop {
 public:
  /// Called with the cycle number (0, 1, ...) and the nominal period [s]; returns false to stop.
  using Body = std::function<bool(std::int64_t cycle, double dt_s)>;

  explicit RealtimeLoop(const LoopConfig& config);

  /// Runs on a thread of its own until the body returns false or stop() is called, then returns
  /// the statistics. Throws std::invalid_argument for a non-positive period.
  LoopStats run(const Body& body);
  /// From any thread: the loop ends after its current cycle.
  void stop() noexcept { stop_.store(true, std::memory_order_relaxed); }

 private:
  LoopConfig config_;
  std::atomic<bool> stop_{false};
  core::LogHistogram lateness_, body_;
};

}  // namespace vfix::teleop
