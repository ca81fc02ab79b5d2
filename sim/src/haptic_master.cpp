#include "vfix/sim/haptic_master.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vfix::sim {

Eigen::Vector3d MinimumJerkReach::position(double t) const noexcept {
  const double s = std::clamp((t - t0_s) / duration_s, 0.0, 1.0);
  return from + (to - from) * (s * s * s * (10.0 - 15.0 * s + 6.0 * s * s));
}

Eigen::Vector3d MinimumJerkReach::velocity(double t) const noexcept {
  const double s = (t - t0_s) / duration_s;
  if (s <= 0.0 || s >= 1.0) return Eigen::Vector3d::Zero();
  return (to - from) * (30.0 * s * s * (1.0 - s) * (1.0 - s) / duration_s);
}

SimHapticMaster::SimHapticMaster(const SimMasterConfig& config) : config_(config), rng_(config.seed), noise_(0.0, 1.0) {
  if (!(config.handle_mass_kg > 0 && config.max_force_N > 0 && config.workspace_radius_m > 0 &&
        config.hand_stiffness_N_m >= 0 && config.hand_damping_Ns_m >= 0 && config.hand_integral_N_per_m_s >= 0)) {
    throw std::invalid_argument("SimHapticMaster: mass, force limit and workspace must be > 0, hand gains >= 0");
  }
}

devices::HapticState SimHapticMaster::read() noexcept {
  devices::HapticState s;
  s.stamp_s = t_;
  s.p_master_handle_m = p_;
  s.v_master_handle_m_s = v_;
  s.gripper_closure = gripper_;
  s.valid = true;
  return s;
}

void SimHapticMaster::command_force(const Eigen::Vector3d& F) noexcept {
  commanded_ = F.allFinite() ? F : Eigen::Vector3d::Zero();
  const double n = commanded_.norm();
  if (n > config_.max_force_N) commanded_ *= config_.max_force_N / n;
}

void SimHapticMaster::step(double dt) noexcept {
  if (!(dt > 0) || !std::isfinite(dt)) return;
  const double w = 2.0 * M_PI * config_.tremor_hz * t_;
  const Eigen::Vector3d tremor =
      config_.tremor_amplitude_m * Eigen::Vector3d(std::sin(w), std::sin(1.3 * w + 1.0), std::sin(0.7 * w + 2.0));
  const Eigen::Vector3d aim = reach_.position(t_) + yield_ + tremor +
                              config_.noise_m * Eigen::Vector3d(noise_(rng_), noise_(rng_), noise_(rng_));
  hand_integral_ += dt * (aim - p_);
  // A person's sustained effort is bounded: the integral holds at most the device's force.
  if (config_.hand_integral_N_per_m_s > 0) {
    const double most = config_.max_force_N / config_.hand_integral_N_per_m_s, n = hand_integral_.norm();
    if (n > most) hand_integral_ *= most / n;
  }
  hand_ = config_.hand_stiffness_N_m * (aim - p_) + config_.hand_damping_Ns_m * (reach_.velocity(t_) - v_) +
          config_.hand_integral_N_per_m_s * hand_integral_;
  Eigen::Vector3d wall = Eigen::Vector3d::Zero();
  const double r = p_.norm();
  if (r > config_.workspace_radius_m) {
    const Eigen::Vector3d out = p_ / r;
    wall = -config_.wall_stiffness_N_m * (r - config_.workspace_radius_m) * out -
           2.0 * std::sqrt(config_.wall_stiffness_N_m * config_.handle_mass_kg) * std::max(0.0, v_.dot(out)) * out;
  }
  applied_ = commanded_;
  const Eigen::Vector3d a = (hand_ + applied_ + wall) / config_.handle_mass_kg;
  v_ += dt * a;
  p_ += dt * v_;
  t_ += dt;
}

}  // namespace vfix::sim
