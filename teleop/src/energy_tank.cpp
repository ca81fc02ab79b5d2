#include "vfix/teleop/energy_tank.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vfix::teleop {

EnergyTransfer parse_energy_transfer(const std::string& word) {
  for (EnergyTransfer t : {EnergyTransfer::kThreshold, EnergyTransfer::kRequest})
    if (word == to_string(t)) return t;
  throw std::invalid_argument("the energy transfer is threshold or request, not '" + word + "'");
}

const char* to_string(EnergyTransfer transfer) noexcept {
  switch (transfer) {
    case EnergyTransfer::kThreshold: return "threshold";
    case EnergyTransfer::kRequest: return "request";
  }
  return "threshold";
}

void TankConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("energy tank: " + m); };
  for (const double v : {initial_J, min_J, desired_J, max_J, beta, max_force_N, transfer_threshold_J, request_below_J,
                         max_acceleration_m_s2, cycle_s, display_reserve_J}) {
    if (!std::isfinite(v)) fail("every parameter must be finite");
  }
  if (!(min_J >= 0 && min_J < desired_J && desired_J <= max_J)) fail("need 0 <= min_J < desired_J <= max_J");
  if (!(initial_J >= min_J && initial_J <= max_J)) fail("need min_J <= initial_J <= max_J");
  if (!(beta >= 0 && beta <= 1)) fail("beta must be in [0, 1]");
  if (!(transfer_threshold_J >= min_J && transfer_threshold_J <= max_J))
    fail("need min_J <= transfer_threshold_J <= max_J");
  if (!(request_below_J >= min_J && request_below_J <= desired_J)) fail("need min_J <= request_below_J <= desired_J");
  if (!(max_force_N > 0)) fail("max_force_N must be > 0");
  if (!(max_acceleration_m_s2 > 0)) fail("max_acceleration_m_s2 must be > 0");
  if (!(cycle_s > 0)) fail("cycle_s must be > 0");
  if (!(downhill_gap_J > 0)) fail("downhill_gap_J must be > 0 (inf: no downhill grants)");
  if (!(display_reserve_J >= 0 && display_reserve_J <= desired_J - min_J))
    fail("need 0 <= display_reserve_J <= desired_J - min_J");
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
    discarding_.setZero();
    return;
  }
  if (has_position_) {
    const Eigen::Vector3d dx = x - last_x_;
    const double to_operator = applied_.dot(dx);  // exact under zero-order hold
    level_ -= to_operator;
    if (to_operator > 0)
      delivered_ += to_operator;
    else
      absorbed_ -= to_operator;
    const double absorbed_by_damper = std::max(0.0, -discarding_.dot(dx));
    const double keep_up_to = config_.min_J + config_.display_reserve_J;
    const double discarded = std::min(absorbed_by_damper, std::max(0.0, level_ - keep_up_to));
    level_ -= discarded;
    damped_ += discarded;
    if (to_operator + absorbed_by_damper > allowed_J_ + 1e-12) ++overdrawn_;
    last_dx_ = dx;
    clamp_top();
  }
  last_x_ = x;
  has_position_ = true;
}

void EnergyTank::book(double to_port_J) noexcept {
  if (!std::isfinite(to_port_J)) return;
  level_ -= to_port_J;
  if (to_port_J > 0)
    delivered_ += to_port_J;
  else
    absorbed_ -= to_port_J;
  clamp_top();
}

Eigen::Vector3d EnergyTank::limit(const Eigen::Vector3d& F_desired) noexcept {
  return limit(F_desired, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
}

Eigen::Vector3d EnergyTank::limit(const Eigen::Vector3d& F_active, const Eigen::Vector3d& F_dissipative) noexcept {
  return limit(F_active, F_dissipative, Eigen::Vector3d::Zero());
}

Eigen::Vector3d EnergyTank::limit(const Eigen::Vector3d& F_active, const Eigen::Vector3d& F_dissipative,
                                  const Eigen::Vector3d& F_discarding) noexcept {
  Eigen::Vector3d D = F_dissipative.allFinite() ? F_dissipative : Eigen::Vector3d::Zero();
  Eigen::Vector3d F = F_active.allFinite() ? F_active : Eigen::Vector3d::Zero();
  Eigen::Vector3d B = F_discarding.allFinite() ? F_discarding : Eigen::Vector3d::Zero();
  const double n = F.norm();
  if (n > config_.max_force_N) F *= config_.max_force_N / n;
  // Worst case over the next cycle: the device moves as it just did, give or take e in any
  // direction. A damper's force is applied a cycle late under zero-order hold, so if the motion
  // reverses within e it too can deliver a little: it is kept in full while the budget covers
  // that, and cut back beyond (slow motion next to H_min); the active force goes first.
  const double e = config_.max_acceleration_m_s2 * config_.cycle_s * config_.cycle_s;
  // The discarding damper first: all it can cost is a delivery on a reversal, and it is cut back
  // only if even that does not fit (it never adds to the budget, as its absorption is not kept).
  double budget = level_ - config_.min_J;
  const double worst_B = B.dot(last_dx_) + B.norm() * e;
  if (worst_B > 0) {
    if (budget <= 0)
      B.setZero();
    else if (worst_B > budget)
      B *= budget / worst_B;
  }
  const double worst_B_spent = std::max(0.0, B.dot(last_dx_) + B.norm() * e);
  budget -= worst_B_spent;
  const double worst_F = F.dot(last_dx_) + F.norm() * e;
  const double worst_D = D.dot(last_dx_) + D.norm() * e;
  if (budget <= 0 || worst_D >= budget) {
    if (n > 0) ++limited_;
    F.setZero();
    if (worst_D > 0) D *= std::max(0.0, budget) / worst_D;
  } else if (worst_F > budget - worst_D) {
    F *= (budget - worst_D) / worst_F;
    ++limited_;
  }
  applied_ = F + D + B;
  discarding_ = B;
  const double total = applied_.norm();
  if (total > config_.max_force_N) {  // scales the worst case down with it
    const double s = config_.max_force_N / total;
    applied_ *= s;
    discarding_ *= s;
    F *= s;
  }
  allowed_J_ = std::max(0.0, (applied_ - discarding_).dot(last_dx_) + (applied_ - discarding_).norm() * e) +
               std::max(0.0, discarding_.dot(last_dx_) + discarding_.norm() * e);
  return F;
}

double EnergyTank::send() noexcept {
  const double surplus = level_ - config_.transfer_threshold_J;
  if (surplus <= 0) return 0.0;
  const double packet = config_.beta * surplus;
  level_ -= packet;
  sent_total_ += packet;
  return packet;
}

double EnergyTank::send_to(double peer_requested_total_J, double peer_level_J, double peer_credited_total_J) noexcept {
  double packet = 0;
  switch (config_.transfer) {
    case EnergyTransfer::kThreshold: return send();
    case EnergyTransfer::kRequest: {
      const double outstanding = requested_total_ - credited_total_;
      const double lacking = config_.desired_J - level_ - std::max(0.0, outstanding);
      if (level_ < config_.request_below_J && lacking > 0) requested_total_ += lacking;
      const double owed = std::isfinite(peer_requested_total_J) ? peer_requested_total_J - sent_total_ : 0.0;
      // Granted from above the level at which this side would ask itself: two tanks that both
      // lack energy keep what they hold, rather than trade it back and forth. Downhill grants
      // (off unless downhill_gap_J is finite) also give from below it, to a peer much lower.
      double can_give = level_ - config_.request_below_J;
      if (std::isfinite(peer_level_J) && std::isfinite(peer_credited_total_J)) {
        // The peer's level as it will be once what this side sent has arrived: what it reported
        // does not count what was still on its way then.
        const double peer_will_hold = peer_level_J + std::max(0.0, sent_total_ - peer_credited_total_J);
        const double gap = level_ - peer_will_hold;
        if (gap > config_.downhill_gap_J) can_give = std::max(can_give, 0.5 * gap);
      }
      packet = std::min(owed, can_give);
      break;
    }
  }
  if (!(packet > 0)) return 0.0;
  level_ -= packet;
  sent_total_ += packet;
  return packet;
}

void EnergyTank::receive(double energy_J) noexcept {
  if (!(energy_J > 0) || !std::isfinite(energy_J)) return;
  level_ += energy_J;
  credited_total_ += energy_J;
  clamp_top();
}

}  // namespace vfix::teleop
