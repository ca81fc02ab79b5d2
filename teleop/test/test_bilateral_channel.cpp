// The master-slave channel and the slave side's passivity layer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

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

// The slave tank's level with what it sent to the master added back (the default transfer sends
// a share of the level every cycle).
double level_and_sent(const SlaveSide& slave) {
  return slave.tank().level_J() + slave.sent_energy_J() - slave.credited_energy_J();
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
  // The spring stretched by 1 cm stores K d^2 / 2, paid from the tank.
  const SlaveSideConfig c;
  EXPECT_NEAR(slave.spring_energy_J(), 0.5 * c.stiffness_N_m * 1e-4, 1e-12);
  EXPECT_NEAR(level_and_sent(slave), c.tank.initial_J - 0.5 * c.stiffness_N_m * 1e-4, 1e-12);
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
  EXPECT_EQ(slave.limited_cycles(), 5);
  EXPECT_NEAR(slave.tank().level_J(), config.tank.min_J, 1e-12);
}

TEST(SlaveSide, APartlyPaidMoveGoesAsFarAsTheBudgetAndARelaxingMovePaysBack) {
  RecordingArm arm;
  SlaveSideConfig config;
  config.tank.initial_J = config.tank.min_J + 0.02;  // 20 mJ to spend
  SlaveSide slave(arm, config);
  const double K = config.stiffness_N_m;
  SlaveCommandMessage m = go_to(Vector3d(0.01, 0, 0));  // 125 mJ in full
  slave.cycle(&m);
  // The stretch 20 mJ buys, less the reserve for the next cycle's motion (K e^2 / 2 from rest,
  // e = a_max T^2).
  const double e = config.tank.max_acceleration_m_s2 * config.dt_s * config.dt_s, reserve = 0.5 * K * e * e;
  const double d = std::sqrt(2 * (0.02 - reserve) / K);
  EXPECT_NEAR(arm.last_command.translation().x(), d, 1e-9);
  EXPECT_NEAR(slave.tank().level_J(), config.tank.min_J + reserve, 1e-12);
  // Back towards the arm: the spring gives its energy back to the tank.
  m = go_to(Vector3d(0, 0, 0));
  slave.cycle(&m);
  EXPECT_NEAR(arm.last_command.translation().x(), 0.0, 1e-12);
  EXPECT_NEAR(level_and_sent(slave), config.tank.initial_J, 1e-12);
  EXPECT_NEAR(slave.spring_energy_J(), 0.0, 1e-15);
}

TEST(SlaveSide, TheDamperRefillsTheTankWithWhatItDissipates) {
  RecordingArm arm;
  const SlaveSideConfig config = empty_tank();
  SlaveSide slave(arm, config);
  const double K = config.stiffness_N_m, D = config.credited_damping_Ns_m;
  const SlaveCommandMessage m = go_to(Vector3d(0.0, 0, 0));
  // Pushed away from its set-point at 0.2 m/s: the damper takes D v . dx = 5.5 mJ per cycle (from
  // the second, once the controller has a velocity), less the sampled spring's K dx^2 / 2.
  const double dx = 0.0002;
  for (int k = 0; k <= 20; ++k) {
    arm.state.T_base_tool.translation().x() = -dx * k;
    arm.state.stamp_s = 0.001 * k;
    slave.cycle(k == 0 ? &m : nullptr);
    if (k >= 2) {
      EXPECT_GE(slave.tank().level_J(), config.tank.min_J - 1e-12);
    }
  }
  // The set-point stays where it was paid for (the arm's start), so nothing else is booked.
  EXPECT_NEAR(level_and_sent(slave) - config.tank.min_J, 19 * D * 0.2 * dx - 20 * 0.5 * K * dx * dx, 1e-9);
  // A state that missed a cycle spans two: credited at the speed it had, not twice that.
  const double before = level_and_sent(slave);
  arm.state.T_base_tool.translation().x() -= 2 * dx;
  arm.state.stamp_s += 0.002;
  slave.cycle(nullptr);
  EXPECT_NEAR(level_and_sent(slave) - before, D * 0.2 * 2 * dx - 0.5 * K * 4 * dx * dx / 2, 1e-9);
}

TEST(SlaveSide, SteadyTrackingCostsNothing) {
  // An arm that follows at 0.1 m/s with the damper's steady lag D v / K: each set-point move pays
  // the spring's K lag v T, and the damper's D v^2 T comes back.
  RecordingArm arm;
  SlaveSideConfig config;
  SlaveSide slave(arm, config);
  const double K = config.stiffness_N_m, D = config.credited_damping_Ns_m, v = 0.1, T = config.dt_s;
  const double lag = D * v / K;
  for (int k = 0; k <= 1000; ++k) {
    arm.state.T_base_tool.translation().x() = v * T * k - lag;
    arm.state.stamp_s = T * k;
    const SlaveCommandMessage m = go_to(Vector3d(v * T * k, 0, 0));
    slave.cycle(&m);
  }
  const double spent = config.tank.initial_J - level_and_sent(slave);
  // What is spent is the lag's stretch K lag^2 / 2, held in the spring, and the damper's share of
  // the first cycle's motion (D v^2 T, not credited: the controller had no velocity yet).
  EXPECT_NEAR(spent - slave.spring_energy_J(), D * v * v * T, 1e-9);
  EXPECT_EQ(slave.limited_cycles(), 0);
}

// A wrist sensor reads the gripper's inertia as a force (-m a, low-passed as the sensor filters).
// With the gripper's mass given, the slave side takes it off again from the measured poses, so an
// 8 Hz shake of 5 mm (11 N of inertia) leaves the contact force alone; without it, the shake is sent.
TEST(SlaveSide, TheGrippersInertiaIsTakenOffTheWristForce) {
  const double m = 0.9, T = 0.001, cutoff_hz = 100, w = 2 * M_PI * 8, A = 0.005;
  const Vector3d contact(0, 0, -3.0);
  for (const bool compensated : {false, true}) {
    RecordingArm arm;
    SlaveSideConfig config;
    if (compensated) {
      config.wrist_load_mass_kg = m;
      config.wrist_filter_hz = cutoff_hz;
    }
    SlaveSide slave(arm, config);
    // Integrated as the simulator does (semi-implicit Euler): the position's second difference
    // is the step's acceleration.
    const double alpha = T / (T + 1.0 / (2 * M_PI * cutoff_hz));
    Vector3d x = Vector3d::Zero(), v = Vector3d(A * w, 0, 0), sensed = contact;
    double largest_error = 0, largest_sent = 0;
    for (int k = 0; k <= 1000; ++k) {
      const Vector3d a(-A * w * w * std::sin(w * k * T), 0, 0);
      v += a * T;
      x += v * T;
      sensed += alpha * ((contact - m * a) - sensed);
      arm.state.T_base_tool.translation() = x;
      arm.state.F_ext_base_N = sensed;
      arm.state.stamp_s = T * k;
      const SlaveStateMessage out = slave.cycle(nullptr);
      if (k < 50) continue;  // the filters settle
      largest_error = std::max(largest_error, (out.state.F_ext_base_N - contact).norm());
      largest_sent = std::max(largest_sent, out.state.F_ext_base_N.norm());
    }
    if (compensated) {
      EXPECT_LT(largest_error, 0.05);
    } else {
      EXPECT_GT(largest_error, 0.5 * m * A * w * w);
    }
    EXPECT_TRUE(std::isfinite(largest_sent));
  }
  // A state that does not answer restarts the estimate: no inertia left over from before.
  RecordingArm arm;
  SlaveSideConfig config;
  config.wrist_load_mass_kg = m;
  SlaveSide slave(arm, config);
  for (int k = 0; k < 10; ++k) {
    arm.state.T_base_tool.translation().x() = 0.5 * 20.0 * (k * T) * (k * T);  // 20 m/s^2
    arm.state.stamp_s = T * k;
    slave.cycle(nullptr);
  }
  arm.state.valid = false;
  slave.cycle(nullptr);
  arm.state.valid = true;
  arm.state.F_ext_base_N = contact;
  arm.state.stamp_s += T;
  EXPECT_NEAR((slave.cycle(nullptr).state.F_ext_base_N - contact).norm(), 0.0, 1e-12);
}

TEST(SlaveSideConfig, RefusesANegativeWristMassAndANonPositiveFilter) {
  SlaveSideConfig c;
  c.wrist_load_mass_kg = -0.1;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.wrist_load_mass_kg = 0.9;
  c.wrist_filter_hz = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.wrist_filter_hz = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

// The booking's claim, on arbitrary motion: with the arm driven by the sampled impedance
// F_k = K (x_d - x_k) - D v_k (held over the cycle, v_k the last cycle's velocity) plus an unknown
// outside force, the energy the controller delivered to the arm and its environment is exactly
// what the tank paid less the spring's energy; the level never falls below H_min while the arm
// keeps to the acceleration bound, and a cycle that breaks it is counted.
TEST(SlaveSide, TankAndSpringAccountForEveryJouleAndHminHolds) {
  for (const unsigned seed : {1u, 2u, 3u}) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    RecordingArm arm;
    SlaveSideConfig config;
    config.tank.initial_J = 0.3;
    SlaveSide slave(arm, config);
    const double K = config.stiffness_N_m, D = config.credited_damping_Ns_m, T = config.dt_s, m_arm = 3.9;
    const int substeps = 10;
    Vector3d x = Vector3d::Zero(), v = Vector3d::Zero(), x_last = x, wanted = Vector3d::Zero();
    double to_environment = 0;
    for (int k = 0; k < 5000; ++k) {
      if (k % 50 == 0) wanted = 0.03 * Vector3d(n(rng), n(rng), n(rng));  // jumps of centimetres
      arm.state.T_base_tool.translation() = x;
      arm.state.stamp_s = k * T;
      const SlaveCommandMessage msg = go_to(k == 4999 ? arm.last_command.translation() : wanted);
      slave.cycle(&msg);  // no energy arrives from the master in this test
      ASSERT_GE(slave.tank().level_J(), config.tank.min_J - 1e-12) << "seed " << seed << " cycle " << k;
      const Vector3d v_measured = k > 0 ? Vector3d((x - x_last) / T) : Vector3d::Zero();
      const Vector3d F = K * (arm.last_command.translation() - x) - D * v_measured;
      const Vector3d push = 20.0 * Vector3d(n(rng), n(rng), n(rng));
      x_last = x;
      for (int j = 0; j < substeps; ++j) {  // the arm's own motion under the held force
        v += (T / substeps) * (F + push) / m_arm;
        x += (T / substeps) * v;
      }
      to_environment += F.dot(x - x_last);
    }
    arm.state.T_base_tool.translation() = x;
    arm.state.stamp_s = 5000 * T;
    slave.cycle(nullptr);  // books the last cycle's motion
    const double V = 0.5 * K * (arm.last_command.translation() - x).squaredNorm();
    EXPECT_NEAR(to_environment, config.tank.initial_J - level_and_sent(slave) - V, 1e-9) << "seed " << seed;
    EXPECT_GT(slave.limited_cycles(), 100) << "the budget bound the motion";
    EXPECT_EQ(slave.overdrawn_cycles(), 0);
  }
}

TEST(SlaveSide, AKickBeyondTheAccelerationBoundIsCountedAsOverdrawn) {
  RecordingArm arm;
  SlaveSide slave(arm, empty_tank());
  const SlaveCommandMessage m = go_to(Vector3d(0.0, 0, 0));
  for (int k = 0; k < 3; ++k) {
    arm.state.stamp_s = 0.001 * k;
    slave.cycle(k == 0 ? &m : nullptr);
  }
  arm.state.T_base_tool.translation().x() = 0.002;  // 2 mm in a cycle from rest: 2000 m/s^2
  arm.state.stamp_s = 0.003;
  slave.cycle(nullptr);
  EXPECT_EQ(slave.overdrawn_cycles(), 1);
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
    channel.send_energy(master.send_to(channel.peer_requested_J(), channel.peer_level_J(), channel.peer_credited_J()));
    channel.report(master.requested_total_J(), master.level_J(), master.credited_total_J());
  }
}

TEST(EnergyTank, ThresholdTransferSendsBetaOfTheLevelAboveTheThresholdWhateverThePeerAsked) {
  TankConfig t;
  t.initial_J = 2.0;
  EnergyTank threshold(t);
  EXPECT_NEAR(threshold.send_to(5.0), 0.2 * (2.0 - 0.5), 1e-12);
  EXPECT_NEAR(threshold.level_J(), 2.0 - 0.3, 1e-12);
  t.initial_J = 0.5;
  EnergyTank at_threshold(t);
  EXPECT_EQ(at_threshold.send_to(1.0), 0.0) << "nothing from below the threshold";
}

TEST(EnergyTank, RequestTransferAsksOnceForWhatItLacksAndSendsOnlyWhatWasAsked) {
  TankConfig c;
  c.transfer = EnergyTransfer::kRequest;  // desired 1.5 J, asks below 1 J, threshold 0.5 J
  c.initial_J = 1.2;
  EnergyTank fair(c);
  fair.send_to(0.0);
  EXPECT_EQ(fair.requested_total_J(), 0.0) << "above request_below: asks for nothing";
  c.initial_J = 1.0 - 1e-9;
  EnergyTank low(c);
  EXPECT_EQ(low.send_to(0.0), 0.0) << "the peer asked for nothing";
  EXPECT_NEAR(low.requested_total_J(), 0.5, 1e-6) << "lacks 0.5 J below H_desired";
  EXPECT_EQ(low.send_to(0.0), 0.0);
  EXPECT_NEAR(low.requested_total_J(), 0.5, 1e-6) << "not asked again while it is on its way";
  low.receive(0.2);
  low.send_to(0.0);
  EXPECT_NEAR(low.requested_total_J(), 0.5, 1e-6) << "0.3 J still outstanding covers the lack";

  c.initial_J = 2.0;
  EnergyTank full(c);
  EXPECT_NEAR(full.send_to(0.3), 0.3, 1e-12) << "sends what was asked";
  EXPECT_EQ(full.send_to(0.3), 0.0) << "once";
  EXPECT_NEAR(full.send_to(5.0), 2.0 - 0.3 - 1.0, 1e-12) << "never from below request_below";
  EXPECT_NEAR(full.level_J(), 1.0, 1e-12);
  EXPECT_EQ(full.send_to(std::numeric_limits<double>::quiet_NaN()), 0.0);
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

// Two tanks below request_below, the master's at H_min where it can show no force: the slave,
// 0.9 J above it, grants downhill until the two levels are within the gap, once, through delay
// and loss, and the master grants nothing back. Without downhill grants both keep what they hold.
TEST(InProcessChannel, DownhillGrantsShareTheBudgetBetweenTwoLowTanksWithoutTradingItBack) {
  for (const bool downhill : {false, true}) {
    for (const double loss : {0.0, 0.5}) {
      RecordingArm arm;
      SlaveSideConfig config;
      config.tank.transfer = EnergyTransfer::kRequest;
      config.tank.initial_J = 0.95;
      config.tank.downhill_gap_J = downhill ? 0.1 : std::numeric_limits<double>::infinity();
      SlaveSide slave(arm, config);
      InProcessChannel channel(slave, 100, loss);
      TankConfig master_config;
      master_config.transfer = EnergyTransfer::kRequest;
      master_config.initial_J = master_config.min_J;
      master_config.downhill_gap_J = config.tank.downhill_gap_J;
      EnergyTank master(master_config);
      run_master_side(channel, master, 5000);
      const std::string where = std::string(downhill ? "downhill" : "no downhill") + ", loss " + std::to_string(loss);
      if (downhill) {
        EXPECT_NEAR(master.level_J() + slave.tank().level_J(), 1.0, 1e-9) << where;
        EXPECT_LE(std::abs(master.level_J() - slave.tank().level_J()), master_config.downhill_gap_J + 1e-9) << where;
        EXPECT_GT(master.level_J(), 0.4) << where;
        EXPECT_LT(channel.sent_energy_J(), 0.46) << "no more than half the gap moved: " << where;
      } else {
        EXPECT_EQ(master.level_J(), master_config.min_J) << where;
        EXPECT_EQ(channel.sent_energy_J(), 0.0) << where;
      }
      EXPECT_NEAR(channel.received_energy_J(), channel.sent_energy_J(), 1e-9) << "none lost: " << where;
    }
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
    const EnergyPacket pa = a_out.send(a.send_to(a_in.peer_requested_J(), a_in.peer_level_J(), a_in.peer_credited_J()),
                                       a.requested_total_J(), a.level_J(), a.credited_total_J());
    const EnergyPacket pb = b_out.send(b.send_to(b_in.peer_requested_J(), b_in.peer_level_J(), b_in.peer_credited_J()),
                                       b.requested_total_J(), b.level_J(), b.credited_total_J());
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
