#pragma once
// The Robotiq 2F-85 gripper over Modbus (TCP, or RTU on a serial line) with libmodbus.
//
// Register map (Robotiq's): the robot writes three holding registers from 0x03E8 (function 16):
// byte 0 action request (rACT bit 0, rGTO bit 3), bytes 1-2 reserved, byte 3 position request
// (0 open .. 255 closed), byte 4 speed, byte 5 force; it reads three from 0x07D0 (function 3):
// byte 0 gripper status (gACT bit 0, gGTO bit 3, gSTA bits 4-5: 3 = activated, gOBJ bits 6-7:
// 0 moving, 1 stopped by contact while opening, 2 stopped by contact while closing = an object,
// 3 at the requested position), byte 2 fault, byte 3 position request echo, byte 4 position,
// byte 5 current. Registers are big-endian byte pairs (byte 0 is register 0's high byte).
//
// A polling thread owns the Modbus connection: it writes a new position request when the loop's
// command changed and reads the status at poll_hz; command() and read() touch mailboxes only.

#include <cstdint>
#include <memory>
#include <string>

#include "vfix/devices/slave_robot.hpp"

namespace vfix::drivers {

namespace robotiq {
constexpr int kCommandRegister = 0x03E8, kStatusRegister = 0x07D0, kRegisters = 3;
constexpr int kDefaultSlaveId = 9;
/// The three command registers for activation flag, go flag, position, speed, force (0..255).
void encode_command(bool activate, bool go, int position, int speed, int force, std::uint16_t (&registers)[3]) noexcept;
struct Status {
  bool activated = false;   ///< gSTA == 3
  bool activating = false;  ///< gSTA == 1
  int object = 0;           ///< gOBJ
  int fault = 0;
  int position_request = 0, position = 0, current = 0;
};
Status decode_status(const std::uint16_t (&registers)[3]) noexcept;
}  // namespace robotiq

/// How the gripper is reached: Modbus TCP (through Robotiq's Ethernet adapter or a gateway) or
/// Modbus RTU over RS-485 (the 2F-85's own interface).
enum class ModbusTransport { kTcp, kRtu };
/// "tcp" or "rtu"; throws std::invalid_argument naming the valid words.
ModbusTransport parse_modbus_transport(const std::string& word);
const char* to_string(ModbusTransport transport) noexcept;

struct RobotiqConfig {
  ModbusTransport transport = ModbusTransport::kTcp;
  std::string host = "192.168.1.11";  ///< Modbus TCP.
  int port = 502;
  std::string device = "/dev/ttyUSB0";  ///< Modbus RTU: 115200 8N1, as Robotiq ship it.
  int baud = 115200;
  int slave_id = robotiq::kDefaultSlaveId;
  double speed = 1.0, force = 0.5;  ///< 0..1 of the gripper's range.
  double poll_hz = 50.0;
  double activation_timeout_s = 5.0;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct GripperState {
  double stamp_s = 0;
  double closure = 0;            ///< Measured finger position, 0 open .. 1 closed.
  double requested = 0;          ///< The position request the gripper echoes.
  bool object_detected = false;  ///< Stopped by contact while closing (gOBJ 2).
  bool moving = false;
  int fault = 0;
  bool valid = false;  ///< False once the gripper stopped answering (or reports a fault).
};

struct RobotiqFigures {
  std::uint64_t polls = 0, errors = 0, commands = 0;
  std::uint64_t reconnects = 0;  ///< Connections made again after three failed polls in a row.
};

class RobotiqGripper {
 public:
  /// Connects, activates (waiting for gSTA = 3 up to activation_timeout) and starts polling.
  /// Throws std::runtime_error naming the address or device and what failed.
  explicit RobotiqGripper(const RobotiqConfig& config);
  /// Stops polling and disconnects; the fingers stay where they are (they may hold a part).
  ~RobotiqGripper();

  /// 0 open .. 1 closed, at the configured speed and force. Real-time safe.
  void command(double closure) noexcept;
  /// Real-time safe.
  GripperState read() noexcept;
  RobotiqFigures figures() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The arm whose state reports the gripper's object detection (which drives the task phase).
class ArmWithGripper final : public devices::SlaveRobot {
 public:
  ArmWithGripper(devices::SlaveRobot& arm, RobotiqGripper& gripper) : arm_(arm), gripper_(gripper) {}
  devices::SlaveState read() noexcept override {
    devices::SlaveState s = arm_.read();
    const GripperState g = gripper_.read();
    s.gripper_holds_object = g.valid && g.object_detected;
    return s;
  }
  void command(const Eigen::Isometry3d& T_base_tool_desired) noexcept override { arm_.command(T_base_tool_desired); }

 private:
  devices::SlaveRobot& arm_;
  RobotiqGripper& gripper_;
};

}  // namespace vfix::drivers
