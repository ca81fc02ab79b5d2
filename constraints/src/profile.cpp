#include "vfix/constraints/profile.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace vfix::constraints {
namespace {

// Cubic smoothstep taper w(s) = 1 - 3t^2 + 2t^3 on t = (s - a) / L and its derivatives in s.
struct Taper {
  double a, L;
  double w(double s) const {
    const double t = (s - a) / L;
    return 1.0 - 3.0 * t * t + 2.0 * t * t * t;
  }
  double dw(double s) const {
    const double t = (s - a) / L;
    return (-6.0 * t + 6.0 * t * t) / L;
  }
  double d2w(double s) const { return (-6.0 + 12.0 * (s - a) / L) / (L * L); }
  double d3w() const { return 12.0 / (L * L * L); }
};

}  // namespace

void ExponentialProfile::validate(const char* what) const {
  auto fail = [&](const char* field, const std::string& expected) {
    throw std::invalid_argument(std::string(what) + ": " + field + " " + expected);
  };
  if (!std::isfinite(gain_N) || gain_N < 0.0) fail("gain_N", "must be finite and >= 0, got " + std::to_string(gain_N));
  if (!std::isfinite(length_m) || length_m <= 0.0)
    fail("length_m", "must be finite and > 0, got " + std::to_string(length_m));
  if (!std::isfinite(range_m) || range_m <= 0.0)
    fail("range_m", "must be finite and > 0, got " + std::to_string(range_m));
  if (!std::isfinite(core_radius_m) || core_radius_m < 0.0 || core_radius_m >= taper_start_m()) {
    fail("core_radius_m", "must be >= 0 and < range_m / 2 (" + std::to_string(taper_start_m()) + "), got " +
                              std::to_string(core_radius_m));
  }
}

double ExponentialProfile::core_stiffness_N_per_m() const noexcept {
  if (core_radius_m <= 0.0) return 0.0;
  return gain_N * std::exp(-core_radius_m / length_m) / core_radius_m;
}

double ExponentialProfile::magnitude(double d) const noexcept {
  if (!(d > 0.0)) d = 0.0;  // also maps NaN to the centre; callers reject NaN before this
  if (d >= range_m) return 0.0;
  if (d < core_radius_m) return core_stiffness_N_per_m() * d;
  const double e = gain_N * std::exp(-d / length_m);
  const double a = taper_start_m();
  if (d <= a) return e;
  return e * Taper{a, range_m - a}.w(d);
}

double ExponentialProfile::energy(double d) const noexcept {
  if (!(d > 0.0)) d = 0.0;
  if (d >= range_m) return 0.0;
  const double lam = length_m;
  const double a = taper_start_m();
  const Taper taper{a, range_m - a};
  // Antiderivative of K exp(-s/lam) w(s) for cubic w: -K lam exp(-s/lam) (w + lam w' + lam^2 w'' + lam^3 w''').
  auto taper_antiderivative = [&](double s) {
    return -gain_N * lam * std::exp(-s / lam) *
           (taper.w(s) + lam * taper.dw(s) + lam * lam * taper.d2w(s) + lam * lam * lam * taper.d3w());
  };
  auto exp_integral = [&](double lo, double hi) {  // integral of K exp(-s/lam) on [lo, hi]
    return gain_N * lam * (std::exp(-lo / lam) - std::exp(-hi / lam));
  };
  double sum = 0.0;
  if (d < core_radius_m) {
    sum += 0.5 * core_stiffness_N_per_m() * (core_radius_m * core_radius_m - d * d);
    d = core_radius_m;
  }
  if (d < a) {
    sum += exp_integral(d, a);
    d = a;
  }
  sum += taper_antiderivative(range_m) - taper_antiderivative(d);
  return sum;
}

}  // namespace vfix::constraints
