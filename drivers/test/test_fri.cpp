// FRI 1.0: the packet layout, and the remote side against the simulated KRC over UDP on loopback.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "vfix/drivers/fri/fri_arm.hpp"
#include "vfix/drivers/fri/sim_krc.hpp"

namespace vfix::drivers {
namespace {

using Eigen::Vector3d;

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

template <class T>
T read_at(const void* bytes, std::size_t offset) {
  T v;
  std::memcpy(&v, static_cast<const unsigned char*>(bytes) + offset, sizeof v);
  return v;
}

TEST(FriPackets, FieldsSitAtTheDocumentedByteOffsets) {
  fri::MeasurementPacket m{};
  m.header = {7, 3, 916, fri::kMeasurementId};
  m.interface.quality = static_cast<std::uint16_t>(fri::Quality::kPerfect);
  m.interface.answer_rate = 0.5f;
  m.data.msr_cart_pos[3] = 0.25f;     // x of the measured TCP
  m.data.est_ext_tcp_ft[2] = -9.81f;  // Fz
  m.data.gravity[6] = 1.5f;
  EXPECT_EQ(read_at<std::uint16_t>(&m, 0), 7);
  EXPECT_EQ(read_at<std::uint16_t>(&m, 4), 916);
  EXPECT_EQ(read_at<std::uint16_t>(&m, 6), 0x2006);
  EXPECT_EQ(read_at<std::uint16_t>(&m, 146), 3) << "quality after timestamp and state";
  EXPECT_EQ(read_at<float>(&m, 160), 0.5f) << "answerRate opens the statistics";
  EXPECT_EQ(read_at<float>(&m, 216 + 28 + 12), 0.25f);
  EXPECT_EQ(read_at<float>(&m, 216 + 4 * 71 + 8), -9.81f);
  EXPECT_EQ(read_at<float>(&m, 912), 1.5f) << "gravity[6] closes the packet";

  fri::CommandPacket c{};
  c.command.cmd_flags = fri::kCartesianPosition | fri::kCartesianStiffness;
  c.command.cart_pos[11] = 0.4f;
  c.command.cart_damping[5] = 0.7f;
  EXPECT_EQ(read_at<std::uint32_t>(&c, 140), 0x1100u);
  EXPECT_EQ(read_at<float>(&c, 140 + 4 + 28 + 44), 0.4f);
  EXPECT_EQ(read_at<float>(&c, 372), 0.7f);
}

TEST(FriPackets, DecodeRejectsWrongSizesAndIds) {
  fri::MeasurementPacket m{};
  m.header = {1, 0, 916, fri::kMeasurementId};
  EXPECT_TRUE(fri::decode_measurement(&m, sizeof m));
  EXPECT_FALSE(fri::decode_measurement(&m, sizeof m - 4));
  EXPECT_FALSE(fri::decode_command(&m, sizeof m));
  m.header.datagram_id = fri::kCommandId;
  EXPECT_FALSE(fri::decode_measurement(&m, sizeof m));
  EXPECT_TRUE(fri::follows(65535, 0));
  EXPECT_FALSE(fri::follows(3, 5));
}

TEST(FriPackets, FramesRoundTrip) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Vector3d(0.2, 0.5, 1).normalized()).toRotationMatrix();
  T.translation() = Vector3d(0.5, -0.1, 0.3);
  float f[12];
  to_fri_frame(T, f);
  EXPECT_FLOAT_EQ(f[3], 0.5f);
  EXPECT_FLOAT_EQ(f[7], -0.1f);
  EXPECT_LT((from_fri_frame(f).matrix() - T.matrix()).norm(), 1e-6);
}

struct Link {
  explicit Link(double cycle_s = 0.005, std::uint16_t first_seq = 0) {
    FriArmConfig a;
    a.bind_address = "127.0.0.1";
    a.port = 0;
    arm = std::make_unique<FriArm>(a);
    SimKrcConfig k;
    k.remote_port = arm->port();
    k.cycle_s = cycle_s;
    k.first_seq = first_seq;
    k.T_base_tool_start.translation() = Vector3d(0.5, 0.0, 0.3);
    krc = std::make_unique<SimKrc>(k);
  }
  std::unique_ptr<FriArm> arm;
  std::unique_ptr<SimKrc> krc;
};

// Under ThreadSanitizer (5-15 times slower, and no real-time priority for its own threads) the
// answers' timeliness is not the real-time figure; the protocol's assertions hold either way.
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr double kInTimeShare = 0.80;
#else
constexpr double kInTimeShare = 0.97;
#endif

TEST(FriArm, AnswersEveryPacketInTimeReflectingTheSequenceAcrossItsWrap) {
  Link link(0.005, 65400);  // wraps after 136 packets
  sleep_s(1.2);
  const SimKrcCounters c = link.krc->counters();
  ASSERT_GT(c.sent, 200u);
  // Every packet is answered; on this loaded 2-core machine without real-time priority a few
  // answers can miss their 5 ms cycle, and then count as late.
  EXPECT_GE(c.answered_in_time + c.late_answers + 1, c.sent) << "the last one may still be in flight";
  EXPECT_GE(static_cast<double>(c.answered_in_time), kInTimeShare * static_cast<double>(c.sent));
  EXPECT_EQ(c.bad_datagrams, 0u);
  const FriLink l = link.arm->link();
  EXPECT_EQ(l.sequence_gaps, 0u) << "received " << l.received << " of " << c.sent;
  EXPECT_EQ(l.rejected, 0u);
  EXPECT_NEAR(l.sample_time_s, 0.005, 1e-6);
  if (kInTimeShare > 0.9) {
    EXPECT_GE(l.quality, fri::Quality::kOk) << "the KRC's quality follows its answer rate";
  }
  EXPECT_GT(l.answer_rate, kInTimeShare - 0.02);
  EXPECT_LT(l.latency_s, 0.005) << "the KRC's own latency figure";
  EXPECT_NEAR(link.krc->commanded_stiffness()[0], 2500.0, 1e-3);
  EXPECT_NEAR(link.krc->commanded_stiffness()[3], 300.0, 1e-3);
}

TEST(FriArm, AsksForCommandModeThenTheArmFollowsTheSetPointBumplessly) {
  Link link;
  const devices::SlaveState s0 = [&] {
    for (int i = 0; i < 200; ++i) {
      const devices::SlaveState s = link.arm->read();
      if (s.valid) return s;
      sleep_s(0.005);
    }
    return devices::SlaveState{};
  }();
  ASSERT_TRUE(s0.valid);
  EXPECT_NEAR((s0.T_base_tool.translation() - Vector3d(0.5, 0, 0.3)).norm(), 0.0, 1e-6);
  EXPECT_EQ(link.arm->link().mode, fri::Mode::kMonitor);
  ASSERT_TRUE(link.arm->wait_for_mode(fri::Mode::kCommand, 3.0)) << "after 100 perfect packets";
  EXPECT_LT((link.krc->T_base_tool().translation() - Vector3d(0.5, 0, 0.3)).norm(), 1e-4) << "no jump at the switch";

  Eigen::Isometry3d target = s0.T_base_tool;
  target.translation() += Vector3d(0.01, -0.005, 0.0);
  for (int i = 0; i < 800; ++i) {  // the 1 kHz loop writing its set-point
    link.arm->command(target);
    sleep_s(0.001);
  }
  EXPECT_LT((link.krc->T_base_tool().translation() - target.translation()).norm(), 5e-4);
  EXPECT_LT((link.arm->read().T_base_tool.translation() - target.translation()).norm(), 5e-4);
}

TEST(FriArm, ReportsTheExternalForceInTheBaseFrame) {
  Link link;
  ASSERT_TRUE(link.arm->wait_for_mode(fri::Mode::kCommand, 3.0));
  link.krc->set_external_force(Vector3d(0, 0, -5));
  const Eigen::Isometry3d T = link.arm->read().T_base_tool;
  for (int i = 0; i < 200; ++i) {
    link.arm->command(T);
    sleep_s(0.001);
  }
  EXPECT_NEAR(link.arm->read().F_ext_base_N.z(), -5.0, 1e-4);
  // 5 N against 2500 N/m: the arm gives 2 mm.
  EXPECT_NEAR(link.krc->T_base_tool().translation().z(), 0.3 - 0.002, 3e-4);
}

TEST(FriArm, AStaleSetPointHoldsTheArmAndAFarOneIsBounded) {
  Link link;
  ASSERT_TRUE(link.arm->wait_for_mode(fri::Mode::kCommand, 3.0));
  const double x_start = link.arm->read().T_base_tool.translation().x();
  Eigen::Isometry3d far = link.arm->read().T_base_tool;
  far.translation() += Vector3d(0.5, 0, 0);  // 1250 N of spring if passed on
  link.arm->command(far);
  sleep_s(0.015);
  // Within the bound the arm moved at most max_offset (2 cm) towards it; then the set-point went
  // stale (no new command) and the arm is commanded to hold where it is measured.
  EXPECT_GT(link.arm->link().stale_commands, 0u);
  sleep_s(0.3);
  EXPECT_LT(link.krc->T_base_tool().translation().x() - x_start, 0.02 + 1e-3) << "never beyond max_offset";
  EXPECT_LT((link.krc->commanded_pose().translation() - link.krc->T_base_tool().translation()).norm(), 1e-3)
      << "a stale set-point commands the measured pose, not the far one";
  const double settled = link.krc->T_base_tool().translation().x();
  sleep_s(0.2);
  EXPECT_NEAR(link.krc->T_base_tool().translation().x(), settled, 2e-4) << "holding still";
}

TEST(FriArm, AFarRotationIsBoundedToMaxRotation) {
  Link link;
  ASSERT_TRUE(link.arm->wait_for_mode(fri::Mode::kCommand, 3.0));
  const Eigen::Isometry3d start = link.arm->read().T_base_tool;
  Eigen::Isometry3d turned = start;
  turned.linear() =
      start.linear() * Eigen::AngleAxisd(1.0, Vector3d::UnitZ()).toRotationMatrix();  // 300 Nm if passed on
  for (int i = 0; i < 30; ++i) {
    link.arm->command(turned);
    sleep_s(0.001);
  }
  const Eigen::AngleAxisd offset(link.krc->pose_when_commanded().linear().transpose() *
                                 link.krc->commanded_pose().linear());
  EXPECT_NEAR(offset.angle(), 0.1, 1e-4) << "each answer turns at most 0.1 rad past the measured pose";
  const Eigen::AngleAxisd moved(start.linear().transpose() * link.krc->T_base_tool().linear());
  EXPECT_GT(moved.angle(), 0.01) << "and the arm does turn towards the target";
  EXPECT_LT(moved.angle(), 0.5);
}

TEST(FriArm, CountsDroppedPacketsAndTheKrcSeesTheMisses) {
  Link link;
  sleep_s(0.6);
  link.krc->set_drop_probability(0.2);
  sleep_s(1.0);
  const FriLink l = link.arm->link();
  const SimKrcCounters c = link.krc->counters();
  EXPECT_GT(c.dropped, 20u);
  EXPECT_NEAR(static_cast<double>(l.sequence_gaps), static_cast<double>(c.dropped), 2.0);
  EXPECT_GT(l.miss_rate, 0.05);
  EXPECT_LT(l.answer_rate, 0.95);
  EXPECT_EQ(link.krc->mode(), fri::Mode::kMonitor) << "never PERFECT: no command mode";
}

TEST(FriArm, DropsToMonitorModeWhenAnswersComeLate) {
  Link link;
  ASSERT_TRUE(link.arm->wait_for_mode(fri::Mode::kCommand, 3.0));
  link.krc->set_send_delay(0.0055);  // every answer misses the 5 ms cycle
  sleep_s(0.5);
  EXPECT_EQ(link.krc->mode(), fri::Mode::kMonitor);
  EXPECT_GT(link.krc->counters().late_answers, 10u);
}

TEST(FriArm, ASilentKrcMakesTheStateInvalid) {
  Link link;
  sleep_s(0.2);
  EXPECT_TRUE(link.arm->read().valid);
  link.krc->set_silent(true);
  sleep_s(0.1);
  EXPECT_FALSE(link.arm->read().valid);
}

TEST(FriArm, RejectsBadConfigurationAndABusyPort) {
  FriArmConfig c;
  c.cart_stiffness[0] = 6000;
  EXPECT_THROW(FriArm{c}, std::invalid_argument);
  c = FriArmConfig{};
  c.bind_address = "127.0.0.1";
  c.port = 0;
  FriArm first(c);
  c.port = first.port();
  try {
    FriArm second(c);
    FAIL() << "bound twice";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(first.port())), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vfix::drivers
