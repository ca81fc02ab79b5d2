#pragma once
// The exponential force profile of the virtual fixtures, as a function of a distance d [m].
//
// The paper's point potential is P(x) = sum_i exp(-|x - x0_i|) with F = K dP/dx: a force of
// magnitude K exp(-d) along the line to the point. vfix keeps that shape with three changes, each
// documented in docs/constraints.md:
//  - a length scale lambda [m]: magnitude K exp(-d / lambda), so parts a few centimetres apart can
//    be told apart (lambda = 1 m is the paper's unitless form);
//  - a smooth core: inside core_radius the magnitude is a linear spring k_core * d whose value
//    matches the exponential at core_radius, so the force is continuous and vanishes at the
//    centre instead of flipping direction with magnitude K (which makes a device chatter);
//  - a finite range: over the outer half of [0, range] the magnitude is multiplied by a cubic
//    smoothstep that reaches 0 (with zero slope) at range, so a fixture ends without a step.
// The magnitude f(d) is continuous everywhere and C1 except at core_radius.
// The potential energy of an attractive fixture is V(d) = -energy(d), of a repulsive one +energy(d),
// with energy(d) = integral_d^range f(s) ds [J], so F = -grad V exactly (closed form, no quadrature).

namespace vfix::constraints {

struct ExponentialProfile {
  double gain_N = 3.0;           ///< K: the magnitude at d = 0 without a core [N], >= 0.
  double length_m = 0.02;        ///< lambda: the decay length [m], > 0.
  double core_radius_m = 0.004;  ///< Radius of the linear core [m], 0 <= core < range / 2.
  double range_m = 0.08;         ///< Beyond this distance the force is exactly zero [m], > 0.

  /// Throws std::invalid_argument naming `what` and the bad field when a value is out of range
  /// or not finite.
  void validate(const char* what) const;

  /// Force magnitude at distance d [m] (d < 0 is treated as 0). Non-negative, finite.
  double magnitude(double d_m) const noexcept;

  /// integral_d^range magnitude(s) ds [J]; d < 0 is treated as 0.
  double energy(double d_m) const noexcept;

  /// Where the smoothstep taper starts [m].
  double taper_start_m() const noexcept { return 0.5 * range_m; }
  /// Stiffness of the core spring [N/m]: magnitude(core_radius) / core_radius.
  double core_stiffness_N_per_m() const noexcept;
};

}  // namespace vfix::constraints
