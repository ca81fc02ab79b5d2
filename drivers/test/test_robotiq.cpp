// The Robotiq 2F-85 driver: register codec, and the driver against the simulated gripper's Modbus
// TCP server on loopback.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "vfix/drivers/robotiq.hpp"
#include "vfix/drivers/sim_robotiq.hpp"

namespace vfix::drivers {
namespace {

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

TEST(RobotiqRegisters, MatchTheDocumentedBytes) {
  std::uint16_t r[3];
  robotiq::encode_command(true, true, 255, 255, 255, r);  // "close at full speed and force"
  EXPECT_EQ(r[0], 0x0900);
  EXPECT_EQ(r[1], 0x00FF);
  EXPECT_EQ(r[2], 0xFFFF);
  const std::uint16_t closed_on_object[3] = {0xB900, 0x00FF, 0xBD00};
  const robotiq::Status s = robotiq::decode_status(closed_on_object);
  EXPECT_TRUE(s.activated);
  EXPECT_EQ(s.object, 2);
  EXPECT_EQ(s.position, 0xBD);
  EXPECT_EQ(s.position_request, 0xFF);
  const std::uint16_t activating[3] = {0x1100, 0, 0};
  EXPECT_FALSE(robotiq::decode_status(activating).activated);
  EXPECT_TRUE(robotiq::decode_status(activating).activating);
}

RobotiqConfig loopback(int port) {
  RobotiqConfig c;
  c.host = "127.0.0.1";
  c.port = port;
  return c;
}

GripperState wait_for(RobotiqGripper& g, const std::function<bool(const GripperState&)>& done, double timeout_s) {
  GripperState s;
  for (double t = 0; t < timeout_s; t += 0.01) {
    s = g.read();
    if (done(s)) break;
    sleep_s(0.01);
  }
  return s;
}

TEST(RobotiqGripper, ActivatesClosesOnAPartAndReportsIt) {
  SimRobotiq sim;
  RobotiqGripper gripper(loopback(sim.port()));
  EXPECT_TRUE(sim.activated());
  sim.place_object(0.6);
  gripper.command(1.0);
  GripperState s = wait_for(
      gripper, [](const GripperState& g) { return g.object_detected; }, 2.0);
  EXPECT_TRUE(s.valid);
  EXPECT_TRUE(s.object_detected);
  EXPECT_NEAR(s.closure, 0.6, 0.01);
  EXPECT_NEAR(s.requested, 1.0, 0.01);

  struct Still final : devices::SlaveRobot {
    devices::SlaveState read() noexcept override {
      devices::SlaveState st;
      st.valid = true;
      return st;
    }
    void command(const Eigen::Isometry3d&) noexcept override {}
  } arm;
  ArmWithGripper with_gripper(arm, gripper);
  EXPECT_TRUE(with_gripper.read().gripper_holds_object) << "drives the task phase";

  gripper.command(0.0);
  s = wait_for(
      gripper, [](const GripperState& g) { return g.closure < 0.01 && !g.moving; }, 2.0);
  EXPECT_FALSE(s.object_detected);
  EXPECT_FALSE(with_gripper.read().gripper_holds_object);
  EXPECT_GE(gripper.figures().commands, 2u);
}

TEST(RobotiqGripper, ClosingOnNothingReachesTheRequestWithoutAnObject) {
  SimRobotiq sim;
  RobotiqGripper gripper(loopback(sim.port()));
  gripper.command(1.0);
  const GripperState s = wait_for(
      gripper, [](const GripperState& g) { return g.closure > 0.99 && !g.moving; }, 2.0);
  EXPECT_NEAR(s.closure, 1.0, 0.01);
  EXPECT_FALSE(s.object_detected);
  EXPECT_NEAR(sim.closure(), 1.0, 0.01);
}

TEST(RobotiqGripper, AGripperThatStopsAnsweringTurnsInvalid) {
  SimRobotiq sim;
  RobotiqGripper gripper(loopback(sim.port()));
  EXPECT_TRUE(wait_for(
                  gripper, [](const GripperState& g) { return g.valid; }, 1.0)
                  .valid);
  sim.set_silent(true);
  EXPECT_FALSE(wait_for(
                   gripper, [](const GripperState& g) { return !g.valid; }, 2.0)
                   .valid);
  sleep_s(0.5);  // requests time out after 100 ms each
  EXPECT_GT(gripper.figures().errors, 2u);
  EXPECT_FALSE(gripper.read().valid);
}

TEST(RobotiqGripper, NamesTheAddressItCannotReach) {
  RobotiqConfig c = loopback(1);  // nothing listens on port 1
  try {
    RobotiqGripper g(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_modbus_transport("usb"), std::invalid_argument);
  EXPECT_EQ(parse_modbus_transport(to_string(ModbusTransport::kRtu)), ModbusTransport::kRtu);
  c.transport = ModbusTransport::kRtu;
  c.device.clear();
  EXPECT_THROW(RobotiqGripper{c}, std::invalid_argument);
}

}  // namespace
}  // namespace vfix::drivers
