#pragma once
// KUKA LWR4+ Fast Research Interface 1.0 datagrams, defined by this project from the documented
// layout (KUKA's friComm.h is proprietary and not used). UDP, little-endian, IEEE-754 float32,
// 4-byte packing; the static_asserts pin every size and block offset, so these structs are the
// wire format on a little-endian host and are copied to and from datagrams as they are.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>

namespace vfix::drivers::fri {

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "FRI datagrams are little-endian; this host is not"
#endif

constexpr std::uint16_t kMeasurementId = 0x2006;  ///< KRC -> PC.
constexpr std::uint16_t kCommandId = 0x1005;      ///< PC -> KRC.
constexpr std::uint16_t kDefaultPort = 49938;
constexpr int kJoints = 7;

/// Interface state (`InterfaceState::state`).
enum class Mode : std::uint16_t { kOff = 0, kMonitor = 1, kCommand = 2 };
/// Link quality over the last 100 packets (`InterfaceState::quality`).
enum class Quality : std::uint16_t { kUnacceptable = 0, kBad = 1, kOk = 2, kPerfect = 3 };
/// Robot controller mode (`RobotState::control`).
enum class Control : std::uint16_t { kOther = 0, kJointPosition = 1, kCartesianImpedance = 2, kJointImpedance = 3 };

/// Command flags (`RobotCommand::cmd_flags`): which command fields the KRC uses.
enum CommandFlag : std::uint32_t {
  kJointPosition = 0x0001,
  kJointTorque = 0x0004,
  kJointStiffness = 0x0010,
  kJointDamping = 0x0020,
  kCartesianPosition = 0x0100,
  kTcpForceTorque = 0x0400,
  kCartesianStiffness = 0x1000,
  kCartesianDamping = 0x2000,
};

struct Header {
  std::uint16_t send_seq;       ///< The sender's own counter, wrapping 65535 -> 0.
  std::uint16_t reflected_seq;  ///< In a command: the send_seq of the measurement it answers.
  std::uint16_t packet_size;    ///< Bytes, header included.
  std::uint16_t datagram_id;
};

/// Data exchanged with the KRL program (the $FRI_FRM_* / $FRI_TO_* variables).
struct KrlData {
  float real[16];
  std::int32_t integer[16];
  std::uint16_t bools;  ///< 16 flags, bit i = KRL's bool i+1.
  std::uint16_t padding;
};

struct InterfaceState {
  float timestamp_s;
  std::uint16_t state;    ///< Mode.
  std::uint16_t quality;  ///< Quality.
  float desired_msr_sample_time_s;
  float desired_cmd_sample_time_s;
  float safety_limits;
  // Statistics over the last 100 packets, as the KRC computes them.
  float answer_rate;  ///< Share of measurement packets answered in time, 0..1.
  float latency_s;
  float jitter_s;
  float miss_rate;  ///< Share of packets missed, 0..1.
  std::uint32_t miss_counter;
};

struct RobotState {
  std::uint16_t power;    ///< One bit per drive.
  std::uint16_t control;  ///< Control.
  std::uint16_t error;
  std::uint16_t warning;
  float temperature[kJoints];
};

/// A 3x4 homogeneous frame, row-major: [r00 r01 r02 x; r10 r11 r12 y; r20 r21 r22 z], metres.
using Frame = float[12];

struct RobotData {
  float msr_joint_pos[kJoints];  ///< rad
  Frame msr_cart_pos;            ///< Measured TCP in the robot base frame.
  float cmd_joint_pos[kJoints];
  float cmd_joint_pos_fri_offset[kJoints];
  Frame cmd_cart_pos;
  Frame cmd_cart_pos_fri_offset;
  float msr_joint_trq[kJoints];      ///< Nm
  float est_ext_joint_trq[kJoints];  ///< Nm
  float est_ext_tcp_ft[6];           ///< [Fx Fy Fz Tz Ty Tx] in the task (tool) frame, N and Nm.
  float jacobian[6 * kJoints];       ///< Row-major; rows x y z rz ry rx.
  float mass_matrix[kJoints * kJoints];
  float gravity[kJoints];
};

struct RobotCommand {
  std::uint32_t cmd_flags;  ///< CommandFlag bits.
  float joint_pos[kJoints];
  Frame cart_pos;  ///< Desired TCP in the robot base frame.
  float add_joint_trq[kJoints];
  float add_tcp_ft[6];  ///< [Fx Fy Fz Tz Ty Tx] in the task frame.
  float joint_stiffness[kJoints];
  float joint_damping[kJoints];
  float cart_stiffness[6];  ///< [x y z a(Rz) b(Ry) c(Rx)]: N/m and Nm/rad.
  float cart_damping[6];    ///< Normalised damping ratios.
};

struct MeasurementPacket {
  Header header;
  KrlData krl;
  InterfaceState interface;
  RobotState robot;
  RobotData data;
};

struct CommandPacket {
  Header header;
  KrlData krl;
  RobotCommand command;
};

static_assert(sizeof(Header) == 8);
static_assert(sizeof(KrlData) == 132);
static_assert(sizeof(InterfaceState) == 40);
static_assert(sizeof(RobotState) == 36);
static_assert(sizeof(RobotData) == 700);
static_assert(sizeof(RobotCommand) == 236);
static_assert(sizeof(MeasurementPacket) == 916);
static_assert(sizeof(CommandPacket) == 376);
static_assert(offsetof(MeasurementPacket, krl) == 8);
static_assert(offsetof(MeasurementPacket, interface) == 140);
static_assert(offsetof(MeasurementPacket, robot) == 180);
static_assert(offsetof(MeasurementPacket, data) == 216);
static_assert(offsetof(CommandPacket, command) == 140);
static_assert(offsetof(KrlData, bools) == 128);
static_assert(offsetof(InterfaceState, answer_rate) == 20);
static_assert(offsetof(InterfaceState, miss_counter) == 36);
static_assert(offsetof(RobotData, msr_cart_pos) == 28);
static_assert(offsetof(RobotData, est_ext_tcp_ft) == 4 * (7 + 12 + 7 + 7 + 12 + 12 + 7 + 7));
static_assert(offsetof(RobotData, gravity) == 700 - 28);
static_assert(offsetof(RobotCommand, cart_pos) == 4 + 28);
static_assert(offsetof(RobotCommand, cart_stiffness) == 236 - 48);

/// The packet in a datagram, or nothing when its size or datagram id is not that of Packet.
template <class Packet>
std::optional<Packet> decode(const void* bytes, std::size_t size, std::uint16_t datagram_id) noexcept {
  if (size != sizeof(Packet)) return std::nullopt;
  Packet p;
  std::memcpy(&p, bytes, sizeof(Packet));
  if (p.header.packet_size != sizeof(Packet) || p.header.datagram_id != datagram_id) return std::nullopt;
  return p;
}

inline std::optional<MeasurementPacket> decode_measurement(const void* bytes, std::size_t size) noexcept {
  return decode<MeasurementPacket>(bytes, size, kMeasurementId);
}
inline std::optional<CommandPacket> decode_command(const void* bytes, std::size_t size) noexcept {
  return decode<CommandPacket>(bytes, size, kCommandId);
}

/// Sequence counters wrap at 65535: true when b directly follows a.
constexpr bool follows(std::uint16_t a, std::uint16_t b) noexcept { return static_cast<std::uint16_t>(a + 1) == b; }

}  // namespace vfix::drivers::fri
