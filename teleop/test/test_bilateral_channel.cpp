// The master-slave channel and the slave side's passivity layer.
#include <gtest/gtest.h>

#include <algorithm>

#include <vector>

#include <random>

#include <limits>

#include "vfix/teleop/bilateral_channel.hpp"

namespace vfix::teleop {
namespace {

using Eigen::Vector3d;

// An arm that stays where it is told to be placed and records the set-points it receives.
struct RecordingArm final : devices::SlaveRobot {
  devices::SlaveState state;
  Eigen::Isometry3d last_command = Eigen::Isometry3d::Identity();
  int commands = 0;
  RecordingArm() { state.valid = true; }
  devices::SlaveState read() noexcept override { return state; }
  void command(const Eigen::Isometry3d& T) noexcept override {
    last_command = T;
    ++commands;
  }
};

SlaveCommandMessage go_to(const Vector3d& p) {
  SlaveCommandMessage m;
  m.T_base_tool_desired.translation() = p;
  m.has_command = true;
  return m;
}

SlaveSideConfig empty_tank() {
  SlaveSideConfig config;
  config.tank.initial_J = config.tank.min_J;
  return config;
}

TEST(SlaveSide, PassesASetPointItsTankCanPayFor) {
  RecordingArm arm;
  SlaveSide slave(arm, SlaveSideConfig{});
  const SlaveCommandMessage m = go_to(Vector3d(0.01, 0, 0));
  slave.cycle(&m);
  EXPECT_NEAR((arm.last_command.translation() - Vector3d(0.01, 0, 0)).norm(), 0.0, 1e-12);
}

TEST(SlaveSide, AnEmptyTankHoldsTheSetPointAtTheArm) {
  RecordingArm arm;
  const SlaveSideConfig config = empty_tank();
  SlaveSide slave(arm, config);
  const SlaveCommandMessage m = go_to(Vector3d(0.01, 0, 0));
  for (int k = 0; k < 5; ++k) {
    slave.cycle(k == 0 ? &m : nullptr);
    EXPECT_NEAR(arm.last_command.translation().norm(), 0.0, 1e-12);  // the arm at rest stays at rest
  }
  EXPECT_GT(slave.limited_cycles(), 0);
  EXPECT_NEAR(slave.tank().level_J(), config.tank.min_J, 1e-12);
}

TEST(SlaveSide, TheDamperRefillsTheTankAndNeverGoesBelowHmin) {
  RecordingArm arm;
  const SlaveSideConfig config = empty_tank();
  SlaveSide slave(arm, config);
  const SlaveCommandMessage m = go_to(Vector3d(0.0, 0, 0));
  // Pushed away from its set-point at 0.2 m/s: the spring would deliver nothing, the damper takes
  // D v^2 dt = 5.5 mJ per cycle.
  for (int k = 0; k <= 20; ++k) {
    arm.state.T_base_tool.translation().x() = -0.0002 * k;
    slave.cycle(k == 0 ? &m : nullptr);
    EXPECT_GE(slave.tank().level_J(), config.tank.min_J - 1e-12);
  }
  // At least the damper's share (the spring, once paid, absorbs energy too: the arm moves against it).
  EXPECT_GE(slave.tank().level_J() - config.tank.min_J, 19 * 138.0 * 0.2 * 0.0002 - 1e-9);
}

TEST(SlaveSide, TheArmAppliesExactlyWhatTheTankBooked) {
  RecordingArm arm;
  const SlaveSideConfig config = empty_tank();
  SlaveSide slave(arm, config);
  const SlaveCommandMessage m = go_to(Vector3d(0.0, 0, 0));
  // Drifting slowly away from the set-point next to an empty tank: the arm's own damper is partly
  // cancelled by the set-point so that the force it applies is the one the tank could afford.
  for (int k = 0; k <= 3; ++k) {
    arm.state.T_base_tool.translation().x() = 0.00002 * k;
    slave.cycle(k == 0 ? &m : nullptr);
  }
  const double K = config.stiffness_N_m, D = config.damping_Ns_m;
  const double x = arm.state.T_base_tool.translation().x(), v = 0.00002 / config.dt_s;
  const double arm_force = K * (arm.last_command.translation().x() - x) - D * v;
  EXPECT_NEAR(arm_force, slave.tank().applied_force().x(), 1e-9);
  EXPECT_GT(arm_force, -D * v) << "the damper was cut back";
}

TEST(InProcessChannel, DelaysCommandsAndStatesByTheSameCyclesEachWay) {
  RecordingArm arm;
  SlaveSide slave(arm, SlaveSideConfig{});
  InProcessChannel channel(slave, 5, 0.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Vector3d(0.001, 0, 0);
  channel.command(T);
  int arrived_at = -1;
  for (int k = 0; k < 20 && arrived_at < 0; ++k) {
    arm.state.stamp_s = k;
    channel.cycle();
    if (arm.commands > 0) arrived_at = k;
  }
  EXPECT_EQ(arrived_at, 5);
  // A state sampled at cycle k reaches the master 5 cycles later.
  arm.state.stamp_s = 100;
  for (int k = 0; k < 5; ++k) {
    channel.cycle();
    arm.state.stamp_s = 200;
    EXPECT_LT(channel.read().stamp_s, 100);
  }
  channel.cycle();
  EXPECT_EQ(channel.read().stamp_s, 100);
}

TEST(InProcessChannel, LossDelaysEnergyButLosesNone) {
  for (const double loss : {0.0, 0.3, 0.5}) {
    RecordingArm arm;
    SlaveSide slave(arm, SlaveSideConfig{});
    InProcessChannel channel(slave, 3, loss, 9);
    double received_at_master = 0, slave_sent_by_k100 = 0;
    for (int k = 0; k < 400; ++k) {
      if (k < 100) channel.send_energy(0.01);
      channel.cycle();
      received_at_master += channel.receive_energy();
      if (k == 99) slave_sent_by_k100 = slave.sent_energy_J();
      // Nothing is ever credited that was not sent.
      ASSERT_LE(channel.received_energy_J(), channel.sent_energy_J() + 1e-12) << "loss " << loss << " cycle " << k;
    }
    EXPECT_NEAR(slave.credited_energy_J(), 1.0, 1e-9) << "the master's 1 J all reached the slave, loss " << loss;
    // What reached the master is what the slave sent, less at most what it sent in the last few
    // cycles (still in flight, or in a packet whose successors were all lost).
    const double sent_by_slave = slave.sent_energy_J();
    EXPECT_LE(received_at_master, sent_by_slave + 1e-9);
    EXPECT_GE(received_at_master, slave_sent_by_k100 - 1e-9) << "loss " << loss;
    EXPECT_LE(slave.tank().level_J(), SlaveSideConfig{}.tank.max_J + 1e-12);
  }
}

// The receiver's side of the transfer over a channel that loses, repeats and reorders packets.
TEST(EnergyTransfer, CreditsEachJouleOnceWhateverTheChannelDoes) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  EnergySender sender;
  EnergyReceiver receiver;
  std::vector<EnergyPacket> in_flight;
  double credited = 0;
  for (int k = 0; k < 20000; ++k) {
    in_flight.push_back(sender.send(0.001 * u(rng)));
    if (k % 500 < 100) in_flight.clear();             // a burst of 100 lost packets every 500
    if (u(rng) < 0.5 || in_flight.empty()) continue;  // 50 % loss
    // Deliver one packet of those in flight at random (reordering), and sometimes twice.
    const std::size_t i = static_cast<std::size_t>(u(rng) * in_flight.size()) % in_flight.size();
    credited += receiver.receive(in_flight[i]);
    if (u(rng) < 0.2) credited += receiver.receive(in_flight[i]);
    ASSERT_LE(credited, sender.sent_J() + 1e-12) << "cycle " << k;
    in_flight.erase(in_flight.begin(), in_flight.begin() + static_cast<std::ptrdiff_t>(i) + 1);
  }
  EXPECT_NEAR(credited, receiver.credited_J(), 1e-12);
  // The next packet that arrives settles everything sent before it.
  credited += receiver.receive(sender.send(0.0));
  EXPECT_NEAR(credited, sender.sent_J(), 1e-9);
}

TEST(EnergyTransfer, StalePacketsAndBrokenTotalsCreditNothing) {
  EnergySender sender;
  EnergyReceiver receiver;
  const EnergyPacket a = sender.send(0.5), b = sender.send(0.25);
  EXPECT_DOUBLE_EQ(receiver.receive(b), 0.75);
  EXPECT_DOUBLE_EQ(receiver.receive(a), 0.0) << "older than the newest";
  EXPECT_DOUBLE_EQ(receiver.receive(b), 0.0) << "a duplicate";
  EnergyPacket broken = sender.send(0.1);
  broken.sent_total_J = std::numeric_limits<double>::quiet_NaN();
  EXPECT_DOUBLE_EQ(receiver.receive(broken), 0.0);
  EXPECT_DOUBLE_EQ(sender.send(-5.0).sent_total_J, 0.85) << "a negative send adds nothing";
  EXPECT_NEAR(receiver.receive(sender.send(0.0)), 0.1, 1e-12);
}

// The master side of the energy exchange as Session runs it, for `cycles` cycles.
void run_master_side(InProcessChannel& channel, EnergyTank& master, int cycles) {
  for (int k = 0; k < cycles; ++k) {
    channel.cycle();
    master.receive(channel.receive_energy());
    channel.send_energy(master.send_to(channel.peer_level_J(), channel.peer_requested_J()));
    channel.report_level(master.level_J());
    channel.report_request(master.requested_total_J());
  }
}

TEST(EnergyTank, LevelAwareTransferSendsFromTheFullerSideOnly) {
  TankConfig c;
  c.transfer = EnergyTransfer::kLevelAware;
  c.initial_J = 2.0;
  EnergyTank full(c);
  c.initial_J = 1.0;
  EnergyTank empty(c);
  EXPECT_NEAR(full.send_to(1.0), 0.01 * 0.5 * (2.0 - 1.0), 1e-12);
  EXPECT_NEAR(full.level_J(), 2.0 - 0.005, 1e-12);
  EXPECT_EQ(empty.send_to(2.0), 0.0);
  EXPECT_EQ(empty.level_J(), 1.0);
  // Never from below the transfer threshold (0.5 J), whatever the peer says.
  c.initial_J = 0.5;
  EnergyTank low(c);
  EXPECT_EQ(low.send_to(0.05), 0.0);
  // Without the option, send_to is the threshold rule.
  TankConfig t;
  t.initial_J = 2.0;
  EnergyTank threshold(t);
  EXPECT_NEAR(threshold.send_to(3.0), 0.2 * (2.0 - 0.5), 1e-12);
}

TEST(InProcessChannel, LevelAwareTanksEqualizeWithoutSloshing) {
  RecordingArm arm;
  SlaveSideConfig config;
  config.tank.transfer = EnergyTransfer::kLevelAware;
  config.tank.initial_J = 0.6;
  SlaveSide slave(arm, config);
  InProcessChannel channel(slave, 5, 0.0);
  TankConfig master_config;
  master_config.transfer = EnergyTransfer::kLevelAware;
  master_config.initial_J = 2.4;
  EnergyTank master(master_config);
  run_master_side(channel, master, 3000);
  EXPECT_NEAR(master.level_J(), slave.tank().level_J(), 0.05);
  EXPECT_NEAR(master.level_J() + slave.tank().level_J(), 3.0, 0.02);  // a little still in flight
  EXPECT_LT(channel.sent_energy_J(), 1.2) << "about the 0.9 J that had to move, not kilojoules";
}

TEST(EnergyTank, RequestTransferAsksOnceForWhatItLacksAndSendsOnlyWhatWasAsked) {
  TankConfig c;
  c.transfer = EnergyTransfer::kRequest;  // desired 1.5 J, asks below 1 J, threshold 0.5 J
  c.initial_J = 1.2;
  EnergyTank fair(c);
  fair.send_to(1.5, 0.0);
  EXPECT_EQ(fair.requested_total_J(), 0.0) << "above request_below: asks for nothing";
  c.initial_J = 1.0 - 1e-9;
  EnergyTank low(c);
  EXPECT_EQ(low.send_to(1.5, 0.0), 0.0) << "the peer asked for nothing";
  EXPECT_NEAR(low.requested_total_J(), 0.5, 1e-6) << "lacks 0.5 J below H_desired";
  EXPECT_EQ(low.send_to(1.5, 0.0), 0.0);
  EXPECT_NEAR(low.requested_total_J(), 0.5, 1e-6) << "not asked again while it is on its way";
  low.receive(0.2);
  low.send_to(1.5, 0.0);
  EXPECT_NEAR(low.requested_total_J(), 0.5, 1e-6) << "0.3 J still outstanding covers the lack";

  c.initial_J = 2.0;
  EnergyTank full(c);
  EXPECT_NEAR(full.send_to(1.0, 0.3), 0.3, 1e-12) << "sends what was asked";
  EXPECT_EQ(full.send_to(1.0, 0.3), 0.0) << "once";
  EXPECT_NEAR(full.send_to(1.0, 5.0), 2.0 - 0.3 - 0.5, 1e-12) << "never from below the threshold";
  EXPECT_NEAR(full.level_J(), 0.5, 1e-12);
  EXPECT_EQ(full.send_to(1.0, std::numeric_limits<double>::quiet_NaN()), 0.0);
}

TEST(InProcessChannel, RequestTanksAtTheirDesiredLevelSendNothing) {
  RecordingArm arm;
  SlaveSideConfig config;
  config.tank.transfer = EnergyTransfer::kRequest;
  SlaveSide slave(arm, config);
  InProcessChannel channel(slave, 100, 0.1);  // 100 ms each way, 10 % loss
  TankConfig master_config;
  master_config.transfer = EnergyTransfer::kRequest;
  EnergyTank master(master_config);
  run_master_side(channel, master, 3000);
  EXPECT_EQ(channel.sent_energy_J(), 0.0) << "no sloshing: the budget stays in the tanks";
  EXPECT_EQ(master.level_J(), 1.5);
  EXPECT_EQ(slave.tank().level_J(), 1.5);
}

TEST(InProcessChannel, RequestTransferRefillsTheEmptierTankUnderDelayAndLossWithNothingLost) {
  for (const double loss : {0.0, 0.5}) {
    RecordingArm arm;
    SlaveSideConfig config;
    config.tank.transfer = EnergyTransfer::kRequest;
    config.tank.initial_J = 2.4;
    SlaveSide slave(arm, config);
    InProcessChannel channel(slave, 100, loss);
    TankConfig master_config;
    master_config.transfer = EnergyTransfer::kRequest;
    master_config.initial_J = 0.6;
    EnergyTank master(master_config);
    run_master_side(channel, master, 4000);
    EXPECT_NEAR(master.level_J(), 1.5, 1e-9) << "loss " << loss;
    EXPECT_NEAR(slave.tank().level_J(), 1.5, 1e-9) << "loss " << loss;
    EXPECT_NEAR(channel.sent_energy_J(), 0.9, 1e-9) << "exactly what was lacking, once";
    EXPECT_NEAR(channel.received_energy_J(), channel.sent_energy_J(), 1e-9) << "none lost, loss " << loss;
  }
}

// Requests and grants through a channel that loses half the messages, in bursts, and delivers the
// rest late, out of order and twice: the energy credited never exceeds the energy sent, nothing is
// credited twice, and once the channel is kind again every request is met exactly.
TEST(EnergyTransfer, RequestsAndGrantsSurviveLossBurstsReorderingAndDuplication) {
  TankConfig c;
  c.transfer = EnergyTransfer::kRequest;
  c.initial_J = 0.6;
  EnergyTank a(c);
  c.initial_J = 2.9;
  EnergyTank b(c);
  EnergySender a_out, b_out;
  EnergyReceiver a_in, b_in;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<EnergyPacket> to_a, to_b;  // in flight, in no particular order
  bool burst = false;
  const auto deliver = [&](std::vector<EnergyPacket>& flight, EnergyReceiver& in, EnergyTank& tank, bool kind) {
    std::shuffle(flight.begin(), flight.end(), rng);
    std::vector<EnergyPacket> kept;
    for (const EnergyPacket& p : flight) {
      if (kind || u(rng) < 0.3) {
        tank.receive(in.receive(p));
        if (!kind && u(rng) < 0.3) kept.push_back(p);  // delivered again later
      } else {
        kept.push_back(p);
      }
    }
    flight = kept;
  };
  for (int k = 0; k < 6000; ++k) {
    const bool kind = k >= 5000;
    if (k % 200 == 0) burst = u(rng) < 0.3;
    // Each grants what the other's packets asked for (its own receiver knows the largest request).
    const EnergyPacket pa = a_out.send(a.send_to(b.level_J(), a_in.peer_requested_J()), a.requested_total_J());
    const EnergyPacket pb = b_out.send(b.send_to(a.level_J(), b_in.peer_requested_J()), b.requested_total_J());
    if (kind || (!burst && u(rng) >= 0.5)) to_b.push_back(pa);
    if (kind || (!burst && u(rng) >= 0.5)) to_a.push_back(pb);
    deliver(to_a, a_in, a, kind);
    deliver(to_b, b_in, b, kind);
    ASSERT_LE(a_in.credited_J(), b_out.sent_J() + 1e-12);
    ASSERT_LE(b_in.credited_J(), a_out.sent_J() + 1e-12);
    ASSERT_NEAR(a.level_J() + b.level_J() + (b_out.sent_J() - a_in.credited_J()) + (a_out.sent_J() - b_in.credited_J()),
                3.5, 1e-9)
        << "energy is in a tank or in flight, never made or lost";
  }
  EXPECT_NEAR(a.level_J(), 1.5, 1e-9);
  EXPECT_NEAR(b.level_J(), 2.0, 1e-9) << "gave what was asked, kept the rest";
  EXPECT_NEAR(b_out.sent_J(), 0.9, 1e-9) << "sent once, whatever the channel did";
  EXPECT_EQ(a_out.sent_J(), 0.0);
}

}  // namespace
}  // namespace vfix::teleop
