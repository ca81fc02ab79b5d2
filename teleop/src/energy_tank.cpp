#include "vfix/teleop/energy_tank.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vfix::teleop {

void TankConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("energy tank: " + m); };
  for (const double v : {initial_J, min_J, desired_J, max_J, beta, max_force_N, transfer_threshold_J, level_aware_rate}) {
    if (!std::isfinite(v)) fail("every parameter must be finite");
  }
  if (!(min_J >= 0 && min_J < desired_J && desired_J <= max_J)) fail("need 0 <= min_J < desired_J <= max_J");
  if (!(initial_J >= min_J && initial_J <= max_J)) fail("need min_J <= initial_J <= max_J");
  if (!(beta >= 0 && beta <= 1)) fail("beta must be in [0, 1]");
  if (!(transfer_threshold_J >= min_J && transfer_threshold_J <= max_J)) fail("need min_J <= transfer_threshold_J <= max_J");
  if (!(level_aware_rate >= 0 && level_aware_rate <= 1)) fail("level_aware_rate must be in [0, 1]");
  if (!(max_force_N > 0)) fail("max_force_N must be > 0");
}

EnergyTank::EnergyTank(const TankConfig& config) : config_(config), level_(config.initial_J) { config_.validate(); }

void EnergyTank::clamp_top() noexcept {
  if (level_ > config_.max_J) {
    dissipated_ += level_ - config_.max_J;
    level_ = config_.max_J;
  }
}

void EnergyTank::exchange(const Eigen::Vector3d& x) noexcept {
  if (!x.allFinite()) {  // a broken position reading: book nothing, apply nothing
    applied_.setZero();
    return;
  }
  if (has_position_) {
    const Eigen::Vector3d dx = x - last_x_;
    const double to_operator = applied_.dot(dx);  // exact under zero-order hold
    level_ -= to_operator;
    if (to_operator > 0) delivered_ += to_operator;
    else absorbed_ -= to_operator;
    last_dx_ = dx;
    clamp_top();
  }
  last_x_ = x;
  has_position_ = true;
}

Eigen::Vector3d EnergyTank::limit(const Eigen::Vector3d& F_desired) noexcept {
  return limit(F_desired, Eigen::Vector3d::Zero());
}

Eigen::Vector3d EnergyTank::limit(const Eigen::Vector3d& F_active, const Eigen::Vector3d& F_dissipative) noexcept {
  const Eigen::Vector3d D = F_dissipative.allFinite() ? F_dissipative : Eigen::Vector3d::Zero();
  Eigen::Vector3d F = F_active.allFinite() ? F_active : Eigen::Vector3d::Zero();
  const double n = F.norm();
  if (n > config_.max_force_N) F *= config_.max_force_N / n;
  // The most this force can deliver next cycle if the device moves about as far as it just did, in
  // any direction: 50 % and 5 micrometres of room for the change of motion between cycles. A
  // damper's force is applied a cycle late under zero-order hold, so if the motion turns it too
  // can deliver a little: the payment covers both, and only the active part is cut back; an empty
  // tank applies no active force (even one the operator pushed against could deliver if the
  // motion turns).
  const double reach = 1.5 * last_dx_.norm() + 5e-6;
  const double budget = level_ - config_.min_J;
  const double room = budget / reach - D.norm();  // force magnitude the budget leaves for F
  if (budget <= 0 || room <= 0) {
    if (n > 0) ++limited_;
    F.setZero();
  } else if (F.norm() > room) {
    F *= room / F.norm();
    ++limited_;
  }
  applied_ = F + D;
  const double total = applied_.norm();
  if (total > config_.max_force_N) applied_ *= config_.max_force_N / total;
  return F;
}

double EnergyTank::send() noexcept {
  const double surplus = level_ - config_.transfer_threshold_J;
  if (surplus <= 0) return 0.0;
  const double packet = config_.beta * surplus;
  level_ -= packet;
  return packet;
}

double EnergyTank::send_to(double peer_level_J) noexcept {
  if (!config_.level_aware_transfer) return send();
  if (!std::isfinite(peer_level_J)) return 0.0;
  const double wanted = config_.level_aware_rate * 0.5 * (level_ - peer_level_J);
  const double packet = std::min(wanted, level_ - config_.transfer_threshold_J);
  if (!(packet > 0)) return 0.0;
  level_ -= packet;
  return packet;
}

void EnergyTank::receive(double energy_J) noexcept {
  if (!(energy_J > 0) || !std::isfinite(energy_J)) return;
  level_ += energy_J;
  clamp_top();
}

}  // namespace vfix::teleop
