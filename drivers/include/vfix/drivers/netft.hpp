#pragma once
// The wrist force-torque sensor: an ATI Net F/T over UDP (its RDT protocol, port 49152).
//
// RDT, big-endian: the request is 8 bytes (u16 header 0x1234, u16 command, u32 sample count,
// 0 = endless); the sensor answers a start with a stream of 36-byte records (u32 rdt_sequence,
// u32 ft_sequence, u32 status, i32 Fx Fy Fz Tx Ty Tz in counts: divide by counts per force /
// torque). Commands: 0 stop, 2 start real-time streaming, 0x42 set the software bias (tare).
//
// A receive thread low-passes every record (first order, 100 Hz at the sensor's 1 kHz, as in the
// paper) and hands the latest wrench over through a wait-free mailbox; read() never blocks.
// Frame: the sensor's own; SI units.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

#include "vfix/core/low_pass.hpp"
#include "vfix/devices/slave_robot.hpp"

namespace vfix::drivers {

namespace rdt {
constexpr std::uint16_t kHeader = 0x1234;
constexpr std::uint16_t kDefaultPort = 49152;
enum Command : std::uint16_t { kStop = 0x0000, kStartRealtime = 0x0002, kSetBias = 0x0042 };
constexpr std::size_t kRequestSize = 8, kRecordSize = 36;

struct Request {
  std::uint16_t command = kStop;
  std::uint32_t sample_count = 0;
};
struct Record {
  std::uint32_t rdt_sequence = 0, ft_sequence = 0, status = 0;
  std::int32_t counts[6] = {0, 0, 0, 0, 0, 0};  ///< Fx Fy Fz Tx Ty Tz
};
void encode(const Request& r, unsigned char (&out)[kRequestSize]) noexcept;
bool decode(const unsigned char* bytes, std::size_t size,
            Request* out) noexcept;  ///< False unless 8 bytes with the header.
void encode(const Record& r, unsigned char (&out)[kRecordSize]) noexcept;
bool decode(const unsigned char* bytes, std::size_t size, Record* out) noexcept;  ///< False unless 36 bytes.
}  // namespace rdt

using core::LowPass;

struct NetFtConfig {
  std::string host = "192.168.1.1";  ///< The sensor's IPv4 address.
  std::uint16_t port = rdt::kDefaultPort;
  double counts_per_force = 1e6;  ///< From the sensor's calibration page (netftapi2.xml).
  double counts_per_torque = 1e6;
  double sample_rate_hz = 1000.0;  ///< The RDT output rate configured on the sensor.
  double cutoff_hz = 100.0;        ///< The paper's low-pass.
  /// No record for this long: read() is invalid (and the master force zero within 10 ms of a
  /// silent sensor: eight records at 1 kHz).
  double timeout_s = 0.008;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct Wrench {
  double stamp_s = 0;
  Eigen::Vector3d force_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque_Nm = Eigen::Vector3d::Zero();
  std::uint32_t status = 0;  ///< The sensor's status word (0: healthy).
  bool valid = false;
};

struct NetFtFigures {
  std::uint64_t records = 0;
  std::uint64_t lost = 0;        ///< By rdt_sequence gaps.
  std::uint64_t rejected = 0;    ///< Datagrams of the wrong size.
  std::uint64_t bad_status = 0;  ///< Records with a non-zero status word.
};

class NetFtSensor {
 public:
  /// Opens a UDP socket, asks the sensor to stream and starts the receive thread. Throws
  /// std::runtime_error naming the sensor's address when the socket cannot be opened.
  explicit NetFtSensor(const NetFtConfig& config);
  /// Asks the sensor to stop streaming.
  ~NetFtSensor();

  /// The latest filtered wrench, sensor frame. Real-time safe. Invalid while no record arrived
  /// within timeout_s, or while the sensor reports a non-zero status.
  Wrench read() noexcept;
  /// Asks the sensor to take its current reading as zero (RDT set-bias). The live session keeps
  /// the wrist untared (the operator feels the gripper's weight, as in the paper); this is for
  /// calibration and for a session that tares at its start.
  void tare();
  NetFtFigures figures() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The arm with the wrist sensor's force: the arm's state with F_ext_base_N replaced by the
/// sensor's force, rotated from the sensor frame into the base frame through the tool. Invalid
/// when either is.
class ArmWithWristSensor final : public devices::SlaveRobot {
 public:
  ArmWithWristSensor(devices::SlaveRobot& arm, NetFtSensor& sensor, const Eigen::Matrix3d& R_tool_sensor)
      : arm_(arm), sensor_(sensor), R_tool_sensor_(R_tool_sensor) {}
  devices::SlaveState read() noexcept override;
  void command(const Eigen::Isometry3d& T_base_tool_desired) noexcept override { arm_.command(T_base_tool_desired); }

 private:
  devices::SlaveRobot& arm_;
  NetFtSensor& sensor_;
  Eigen::Matrix3d R_tool_sensor_;
};

}  // namespace vfix::drivers
