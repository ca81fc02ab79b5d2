#include "vfix/teleop/realtime_loop.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace vfix::teleop {
namespace {

std::int64_t to_ns(const timespec& t) { return static_cast<std::int64_t>(t.tv_sec) * 1000000000LL + t.tv_nsec; }
timespec from_ns(std::int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1000000000LL), static_cast<long>(ns % 1000000000LL)};
}
std::int64_t now_ns() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return to_ns(t);
}

void percentiles(const core::LogHistogram& h, double* p50, double* p99, double* p999, double* max) {
  *p50 = h.quantile(0.5);
  *p99 = h.quantile(0.99);
  *p999 = h.quantile(0.999);
  *max = h.max();
}

}  // namespace

RealtimeLoop::RealtimeLoop(const LoopConfig& config) : config_(config) {
  if (!(config.period_s > 0) || !std::isfinite(config.period_s))
    throw std::invalid_argument("RealtimeLoop: period must be > 0");
}

LoopStats RealtimeLoop::run(const Body& body) {
  LoopStats stats;
  stop_.store(false);
  lateness_.clear();
  body_.clear();
  std::thread worker([&] {
#if defined(__SSE__)
    // Denormals flushed to zero: a filter decaying towards zero would otherwise run into them and
    // make the body many times slower (and print as 1e-320 in the log).
    _mm_setcsr(_mm_getcsr() | 0x8040);  // FTZ | DAZ
#endif
    if (config_.realtime_priority && !config_.lockstep) {
      sched_param param{};
      param.sched_priority = config_.priority;
      const int sched = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
      const int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno;
      stats.realtime_granted = sched == 0 && locked == 0;
      if (sched != 0) stats.warning += std::string("SCHED_FIFO refused (") + std::strerror(sched) + "); ";
      if (locked != 0) stats.warning += std::string("mlockall refused (") + std::strerror(locked) + "); ";
    }
    const std::int64_t period = static_cast<std::int64_t>(std::llround(config_.period_s * 1e9));
    std::int64_t deadline = now_ns();
    for (std::int64_t cycle = 0; !stop_.load(std::memory_order_relaxed); ++cycle) {
      if (!config_.lockstep) {
        deadline += period;
        const timespec wake = from_ns(deadline);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr) == EINTR) {
        }
      }
      const std::int64_t woke = now_ns();
      const bool keep_going = body(cycle, config_.period_s);
      const std::int64_t done = now_ns();
      lateness_.add(config_.lockstep ? 0.0 : static_cast<double>(woke - deadline) * 1e-9);
      body_.add(static_cast<double>(done - woke) * 1e-9);
      ++stats.cycles;
      if (!config_.lockstep && done > deadline + period) {
        // Late: skip the periods already gone rather than running them back to back.
        const std::int64_t missed = (done - deadline) / period;
        stats.overruns += missed;
        deadline += missed * period;
      }
      if (!keep_going) break;
    }
    if (stats.realtime_granted) munlockall();
  });
  worker.join();
  percentiles(lateness_, &stats.lateness_p50_s, &stats.lateness_p99_s, &stats.lateness_p999_s, &stats.lateness_max_s);
  percentiles(body_, &stats.body_p50_s, &stats.body_p99_s, &stats.body_p999_s, &stats.body_max_s);
  return stats;
}

}  // namespace vfix::teleop
