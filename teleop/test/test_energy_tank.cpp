#include <gtest/gtest.h>

#include <random>

#include <algorithm>

#include <cmath>
#include <limits>

#include "vfix/teleop/delayed_channel.hpp"
#include "vfix/teleop/energy_tank.hpp"

namespace vfix::teleop {
namespace {

using Eigen::Vector3d;
constexpr double kDt = 0.001;

// The operator's hand moving in a circle (2 cm radius, 1 Hz) under a force field that pushes it
// along its motion: a non-conservative field that delivers energy every cycle, the worst case of a
// virtual fixture switched on and off on line.
struct Circle {
  Vector3d at(int k) const {
    const double a = 2 * M_PI * k * kDt;
    return {0.02 * std::cos(a), 0.02 * std::sin(a), 0.0};
  }
  Vector3d pushing_along(int k, double magnitude) const {
    const double a = 2 * M_PI * k * kDt;
    return magnitude * Vector3d(-std::sin(a), std::cos(a), 0.0);
  }
};

// Energy delivered to the operator computed from the applied forces and the positions, as the
// issue asks: sum F(k-1) . (x(k) - x(k-1)), independent of the tank's own bookkeeping.
struct Ledger {
  Vector3d last_x = Vector3d::Zero(), last_F = Vector3d::Zero();
  bool started = false;
  double net = 0;
  void step(const Vector3d& x, const Vector3d& F_applied) {
    if (started) net += last_F.dot(x - last_x);
    last_x = x;
    last_F = F_applied;
    started = true;
  }
};

TEST(TankConfig, RejectsBadParameters) {
  TankConfig c;
  c.min_J = 2.0;
  EXPECT_THROW(EnergyTank{c}, std::invalid_argument);
  c = TankConfig{};
  c.beta = 1.5;
  EXPECT_THROW(EnergyTank{c}, std::invalid_argument);
  c = TankConfig{};
  c.initial_J = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(EnergyTank{c}, std::invalid_argument);
  EXPECT_NO_THROW(EnergyTank{TankConfig{}});
}

TEST(EnergyTank, AnActiveFieldCannotDeliverMoreThanTheTankHolds) {
  const TankConfig config;  // 1.5 J, H_min 0.05 J
  EnergyTank tank(config);
  Circle hand;
  Ledger ledger, unlimited;
  double lowest = config.initial_J;
  for (int k = 0; k < 10000; ++k) {  // 10 revolutions: ~6 J without a tank
    const Vector3d x = hand.at(k);
    tank.exchange(x);
    const Vector3d desired = hand.pushing_along(k, 5.0);
    const Vector3d applied = tank.limit(desired);
    ledger.step(x, applied);
    unlimited.step(x, desired);
    lowest = std::min(lowest, tank.level_J());
  }
  EXPECT_GT(unlimited.net, 5.0) << "the field is active: it would pump energy without the tank";
  EXPECT_LE(ledger.net, config.initial_J - config.min_J + 1e-12);
  EXPECT_GE(lowest, config.min_J - 1e-12) << "exact while the hand keeps to the acceleration bound";
  EXPECT_EQ(tank.overdrawn_cycles(), 1) << "only the first cycle, from rest to 0.13 m/s at once";
  EXPECT_NEAR(ledger.net, tank.delivered_J() - tank.absorbed_J(), 1e-9) << "the tank's books agree with the log";
  EXPECT_GT(tank.limited_cycles(), 0);
}

TEST(EnergyTank, WorkDoneAgainstTheForceFillsTheTankUpToItsMaximum) {
  const TankConfig config;
  EnergyTank tank(config);
  Ledger ledger;
  // A damper the operator keeps pushing through: F = -b v always opposes the motion, so every
  // cycle the operator puts energy into the tank (about 8 J in 20 s), and the tank-level
  // controller must dissipate what would rise above H_max.
  Circle hand;
  double peak = 0;
  Vector3d last = hand.at(0);
  for (int k = 0; k < 20000; ++k) {
    const Vector3d x = hand.at(k);
    tank.exchange(x);
    const Vector3d applied = tank.limit(-100.0 * (x - last) / kDt);
    ledger.step(x, applied);
    last = x;
    peak = std::max(peak, tank.level_J());
  }
  EXPECT_LT(ledger.net, -5.0) << "the operator did the work";
  EXPECT_LE(peak, config.max_J + 1e-12);
  EXPECT_NEAR(tank.level_J(), config.max_J, 0.01) << "full";
  EXPECT_GT(tank.dissipated_J(), 3.0) << "the excess went to the tank-level controller";
  EXPECT_NEAR(tank.absorbed_J() - tank.delivered_J(), -ledger.net, 1e-9);
}

TEST(EnergyTank, SaturatesAndRejectsNonFiniteInput) {
  EnergyTank tank(TankConfig{});
  tank.exchange(Vector3d::Zero());
  EXPECT_NEAR(tank.limit(Vector3d(100, 0, 0)).norm(), 12.0, 1e-12);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(tank.limit(Vector3d(nan, 0, 0)).norm(), 0.0);
  tank.exchange(Vector3d(nan, 0, 0));
  EXPECT_TRUE(std::isfinite(tank.level_J()));
}

TEST(DelayedChannel, DelaysAndLoses) {
  DelayedChannel<int> channel(3, 0.0);
  std::vector<int> got;
  for (int k = 0; k < 10; ++k) {
    if (auto m = channel.cycle(k)) got.push_back(*m);
  }
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.front(), 0);
  EXPECT_EQ(got.size(), 7u) << "sent at cycle k, arrives at k + 3";
  DelayedChannel<int> lossy(0, 0.1, 5);
  int arrived = 0;
  for (int k = 0; k < 10000; ++k) arrived += lossy.cycle(k).has_value();
  EXPECT_NEAR(arrived, 9000, 300);
}

// Both sides with active fields, tanks exchanging energy over 100 ms of delay and 10 % loss:
// the energy delivered at both ports together never exceeds what the tanks held at the start.
TEST(EnergyTank, TheLoopStaysPassiveUnderDelayAndLoss) {
  const TankConfig config;
  EnergyTank master(config), slave(config);
  DelayedChannel<double> to_slave(100, 0.1, 1), to_master(100, 0.1, 2);
  Circle hand;
  Ledger master_ledger, slave_ledger;
  double sent = 0, received = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vector3d xm = hand.at(k), xs = 1.5 * hand.at(k + 37);
    master.exchange(xm);
    slave.exchange(xs);
    const double m_out = master.send(), s_out = slave.send();
    sent += m_out + s_out;
    if (auto e = to_slave.cycle(m_out)) {
      slave.receive(*e);
      received += *e;
    }
    if (auto e = to_master.cycle(s_out)) {
      master.receive(*e);
      received += *e;
    }
    master_ledger.step(xm, master.limit(hand.pushing_along(k, 4.0)));
    slave_ledger.step(xs, slave.limit(hand.pushing_along(k + 37, 6.0)));
  }
  EXPECT_LE(received, sent + 1e-12) << "the channel only loses energy";
  EXPECT_LE(master_ledger.net + slave_ledger.net, 2 * config.initial_J - 2 * config.min_J + 1e-12);
  EXPECT_GE(master.level_J(), config.min_J - 1e-12);
  EXPECT_GE(slave.level_J(), config.min_J - 1e-12);
}

TEST(EnergyTank, ADeviceThatJumpsFasterThanTheBoundIsCountedAsOverdrawn) {
  TankConfig config;
  config.initial_J = config.min_J + 1e-3;  // 1 mJ above H_min
  EnergyTank tank(config);
  tank.exchange(Vector3d::Zero());
  const Vector3d F = tank.limit(Vector3d(12, 0, 0));  // at rest: 12 N x 0.1 mm = 1.2 mJ worst case
  EXPECT_NEAR(F.x(), 1e-3 / 1e-4, 1e-9) << "cut to what the budget covers";
  tank.exchange(Vector3d(5e-5, 0, 0));  // within the bound: fine
  EXPECT_GE(tank.level_J(), config.min_J - 1e-12);
  EXPECT_EQ(tank.overdrawn_cycles(), 0);
  tank.limit(Vector3d(12, 0, 0));
  tank.exchange(Vector3d(5e-5 + 1e-3, 0, 0));  // 1 mm in 1 ms after 0.05: 950 m/s^2
  EXPECT_EQ(tank.overdrawn_cycles(), 1);
}

TEST(EnergyTank, TheDamperIsCutOnlyWhereAReversalCouldOverdrawTheBudget) {
  TankConfig config;
  config.initial_J = config.min_J;  // empty
  EnergyTank tank(config);
  tank.exchange(Vector3d::Zero());
  tank.exchange(Vector3d(2e-4, 0, 0));  // 0.2 m/s: faster than a reversal within a cycle allows
  tank.limit(Vector3d::Zero(), Vector3d(-1.0, 0, 0));
  EXPECT_NEAR(tank.applied_force().x(), -1.0, 1e-12);
  tank.exchange(Vector3d(2e-4 + 2e-5, 0, 0));  // slowed to 0.02 m/s: a reversal could deliver
  EXPECT_GT(tank.level_J(), config.min_J);     // the damper harvested 0.02 mJ first
  tank.limit(Vector3d::Zero(), Vector3d(-10.0, 0, 0));
  EXPECT_LT(std::abs(tank.applied_force().x()), 10.0);
  EXPECT_GT(std::abs(tank.applied_force().x()), 0.0);
}

// The discarding damper (the session's low-tank damper) takes the operator's energy without
// filling the tank: on random motion next to H_min with an active force and a harvested damper
// beside it, the level moves by exactly what the other two exchanged, less whatever the discarding
// damper delivered on a reversal; what it absorbed is counted in damped_J(); and the level keeps
// to H_min (the motion keeps to the acceleration bound). Without a display reserve.
TEST(EnergyTank, ADiscardingDamperNeverFillsTheTankAndKeepsHmin) {
  TankConfig c;
  c.initial_J = 0.06;
  c.display_reserve_J = 0;
  EnergyTank tank(c);
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  Vector3d x = Vector3d::Zero(), v = Vector3d::Zero(), F_other = Vector3d::Zero(), F_discarding = Vector3d::Zero();
  double absorbed_by_discarding = 0;
  for (int k = 0; k < 20000; ++k) {
    const double before = tank.level_J();
    const Vector3d dx = v * c.cycle_s;
    x += dx;
    tank.exchange(x);
    if (k > 0) {
      const double expected = before - F_other.dot(dx) - std::max(0.0, F_discarding.dot(dx));
      ASSERT_NEAR(tank.level_J(), std::min(expected, c.max_J), 1e-12) << "cycle " << k;
      absorbed_by_discarding += std::max(0.0, -F_discarding.dot(dx));
    }
    ASSERT_GE(tank.level_J(), c.min_J - 1e-12) << "cycle " << k;
    Vector3d a = 40.0 * Vector3d(n(rng), n(rng), n(rng));
    if (a.norm() > 90.0) a *= 90.0 / a.norm();  // within the 100 m/s^2 bound
    v += c.cycle_s * a;
    v *= 0.999;
    const Vector3d active = 5.0 * Vector3d(n(rng), n(rng), n(rng));
    tank.limit(active, -5.0 * v, -40.0 * v);
    F_discarding = tank.discarding_force();
    F_other = tank.applied_force() - F_discarding;
  }
  EXPECT_EQ(tank.overdrawn_cycles(), 0);
  EXPECT_GT(tank.damped_J(), 0.01);
  EXPECT_NEAR(tank.damped_J(), absorbed_by_discarding, 1e-3);
}

// A tank at H_min shows no force, even to a handle at rest; the discarding damper's take refills it
// up to H_min + display_reserve_J and no further, and from there a stop's 10 N reaches a handle at
// rest in full. Without the reserve the tank stays at H_min and shows nothing. (At H_min the
// damper acts only on a motion faster than max_acceleration * cycle, 0.1 m/s, which no reversal
// within a cycle can turn into a delivery.)
TEST(EnergyTank, TheDisplayReserveLetsATankAtHminShowAForceAgain) {
  for (const double reserve : {0.0, 0.02}) {
    TankConfig c;
    c.initial_J = c.min_J;
    c.display_reserve_J = reserve;
    EnergyTank tank(c);
    const Vector3d v(0, 0, -0.15);  // the hand moves down at 15 cm/s
    Vector3d x = Vector3d::Zero();
    tank.exchange(x);
    for (int k = 0; k < 2000; ++k) {  // 2 s: 20 Ns/m at 15 cm/s takes 0.45 J a second
      tank.limit(Vector3d::Zero(), Vector3d::Zero(), -20.0 * v);
      x += v * c.cycle_s;
      tank.exchange(x);
      ASSERT_LE(tank.level_J(), c.min_J + reserve + 1e-12) << "cycle " << k;
    }
    EXPECT_NEAR(tank.level_J(), c.min_J + reserve, 1e-9);
    EXPECT_NEAR(tank.damped_J(), 20.0 * 0.15 * 0.15 * 2.0 - reserve, 1e-3) << "the rest is discarded";
    // The hand stops against the stop: one cycle at rest, then the stop's force is asked for.
    tank.limit(Vector3d::Zero());
    tank.exchange(x);
    const Vector3d shown = tank.limit(Vector3d(0, 0, 10.0));
    if (reserve == 0)
      EXPECT_EQ(shown.norm(), 0.0);
    else
      EXPECT_NEAR(shown.z(), 10.0, 1e-9) << "1 mJ of worst case fits in the reserve";
  }
}

}  // namespace
}  // namespace vfix::teleop
