#pragma once
// The first-order low-pass that the wrist force goes through (the sensor's driver, the simulated
// sensor, and what is taken off the force again must agree on it). Real-time safe.

#include <cmath>

namespace vfix::core {

/// First-order low-pass, y += a (x - y) with a = T / (T + 1 / (2 pi f_c)): cut-off f_c [Hz],
/// sample period T [s].
struct LowPass {
  LowPass(double cutoff_hz, double sample_period_s) noexcept
      : alpha(sample_period_s / (sample_period_s + 1.0 / (2.0 * M_PI * cutoff_hz))) {}
  double alpha;
};

}  // namespace vfix::core
