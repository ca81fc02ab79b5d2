// The ATI Net F/T driver: RDT encoding, the filter, and the driver against the simulated sensor.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "vfix/drivers/netft.hpp"
#include "vfix/drivers/sim_netft.hpp"

namespace vfix::drivers {
namespace {

using Eigen::Vector3d;

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

TEST(Rdt, RequestsAndRecordsAreBigEndian) {
  unsigned char req[rdt::kRequestSize];
  rdt::encode(rdt::Request{rdt::kStartRealtime, 0}, req);
  const unsigned char expected[] = {0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0};
  EXPECT_EQ(std::memcmp(req, expected, sizeof expected), 0);
  rdt::Request back;
  ASSERT_TRUE(rdt::decode(req, sizeof req, &back));
  EXPECT_EQ(back.command, rdt::kStartRealtime);
  req[0] = 0x00;
  EXPECT_FALSE(rdt::decode(req, sizeof req, &back)) << "wrong header";

  rdt::Record r;
  r.rdt_sequence = 0x01020304;
  r.counts[2] = -9810000;  // Fz = -9.81 N at 1e6 counts per newton
  unsigned char rec[rdt::kRecordSize];
  rdt::encode(r, rec);
  EXPECT_EQ(rec[0], 0x01);
  EXPECT_EQ(rec[3], 0x04);
  rdt::Record out;
  ASSERT_TRUE(rdt::decode(rec, sizeof rec, &out));
  EXPECT_EQ(out.counts[2], -9810000);
  EXPECT_FALSE(rdt::decode(rec, sizeof rec - 1, &out));
}

TEST(LowPass, HasTheTimeConstantOfItsCutOff) {
  const LowPass f(100.0, 0.001);
  double y = 0;
  int k = 0;
  while (y < 1.0 - std::exp(-1.0)) {
    y += f.alpha * (1.0 - y);
    ++k;
  }
  // tau = 1 / (2 pi 100 Hz) = 1.6 ms: 63 % within the third 1 ms sample (the discrete filter
  // lags its continuous model by about half a sample).
  EXPECT_EQ(k, 3);
  for (; k < 8; ++k) y += f.alpha * (1.0 - y);
  EXPECT_GT(y, 0.95) << "within 5 tau";
  EXPECT_NEAR(f.alpha, 0.001 / (0.001 + 1.0 / (2 * M_PI * 100)), 1e-15);
}

struct Rig {
  Rig() {
    NetFtConfig c;
    c.host = "127.0.0.1";
    c.port = peer.port();
    sensor = std::make_unique<NetFtSensor>(c);
  }
  Wrench settled() {
    sleep_s(0.1);
    return sensor->read();
  }
  SimNetFt peer;
  std::unique_ptr<NetFtSensor> sensor;
};

TEST(NetFtSensor, StreamsAtTheSensorsRateAndReadsTheWrench) {
  Rig rig;
  rig.peer.set_wrench(Vector3d(1.0, -2.0, -9.0), Vector3d(0.1, 0.0, -0.05));
  sleep_s(0.6);
  const Wrench w = rig.sensor->read();
  ASSERT_TRUE(w.valid);
  EXPECT_TRUE(rig.peer.streaming());
  EXPECT_NEAR((w.force_N - Vector3d(1.0, -2.0, -9.0)).norm(), 0.0, 1e-5);
  EXPECT_NEAR((w.torque_Nm - Vector3d(0.1, 0.0, -0.05)).norm(), 0.0, 1e-5);
  const NetFtFigures f = rig.sensor->figures();
  EXPECT_GT(f.records, 450u) << "about 1 kHz";
  EXPECT_LT(f.records, 700u);
  EXPECT_EQ(f.lost, 0u);
}

TEST(NetFtSensor, TareZeroesTheCurrentReading) {
  Rig rig;
  rig.peer.set_wrench(Vector3d(0, 0, -9.0), Vector3d::Zero());
  EXPECT_NEAR(rig.settled().force_N.z(), -9.0, 1e-4);
  rig.sensor->tare();
  EXPECT_NEAR(rig.settled().force_N.z(), 0.0, 1e-4);
  rig.peer.set_wrench(Vector3d(0, 0, -11.0), Vector3d::Zero());
  EXPECT_NEAR(rig.settled().force_N.z(), -2.0, 1e-4);
}

TEST(NetFtSensor, CountsLostRecordsAndGoesInvalidWhenSilentOrFaulty) {
  Rig rig;
  sleep_s(0.2);
  rig.peer.set_drop_probability(0.1);
  sleep_s(0.5);
  const NetFtFigures f = rig.sensor->figures();
  EXPECT_GT(f.lost, 15u);
  EXPECT_LT(f.lost, 100u);
  EXPECT_TRUE(rig.sensor->read().valid);
  rig.peer.set_status(0x80000000u);
  sleep_s(0.02);
  EXPECT_FALSE(rig.sensor->read().valid) << "the sensor reports a fault";
  rig.peer.set_status(0);
  sleep_s(0.02);
  EXPECT_TRUE(rig.sensor->read().valid);
  rig.peer.set_silent(true);
  sleep_s(0.1);
  EXPECT_FALSE(rig.sensor->read().valid);
}

TEST(NetFtSensor, StopsTheStreamWhenClosed) {
  SimNetFt peer;
  {
    NetFtConfig c;
    c.host = "127.0.0.1";
    c.port = peer.port();
    NetFtSensor sensor(c);
    sleep_s(0.1);
    EXPECT_TRUE(peer.streaming());
  }
  sleep_s(0.05);
  EXPECT_FALSE(peer.streaming());
}

// An arm that stands still with its tool turned 90 degrees about z.
struct TurnedArm final : devices::SlaveRobot {
  devices::SlaveState read() noexcept override {
    devices::SlaveState s;
    s.valid = true;
    s.T_base_tool.linear() = Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitZ()).toRotationMatrix();
    return s;
  }
  void command(const Eigen::Isometry3d&) noexcept override {}
};

TEST(ArmWithWristSensor, RotatesTheSensorsForceIntoTheBaseFrame) {
  Rig rig;
  rig.peer.set_wrench(Vector3d(2.0, 0, 0), Vector3d::Zero());
  sleep_s(0.1);
  TurnedArm arm;
  ArmWithWristSensor wrist(arm, *rig.sensor, Eigen::Matrix3d::Identity());
  const devices::SlaveState s = wrist.read();
  ASSERT_TRUE(s.valid);
  EXPECT_NEAR((s.F_ext_base_N - Vector3d(0, 2.0, 0)).norm(), 0.0, 1e-4);
  rig.peer.set_silent(true);
  sleep_s(0.1);
  EXPECT_FALSE(wrist.read().valid);
}

TEST(NetFtSensor, RejectsBadConfiguration) {
  NetFtConfig c;
  c.cutoff_hz = 600;  // above Nyquist at 1 kHz
  EXPECT_THROW(NetFtSensor{c}, std::invalid_argument);
  c = NetFtConfig{};
  c.host = "sensor.local";
  EXPECT_THROW(NetFtSensor{c}, std::invalid_argument);
}

}  // namespace
}  // namespace vfix::drivers
